"""Fixed-order parametrisation, delayed closed loop, peak gains, CasADi bridge, synthetic tuning."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from asedesign.errors import InputError
from asedesign.lti import hinf_norm
from asedesign.solvers import SolverStatus, solve_casadi_nlp
from asedesign.tuning.casadi_bridge import IterationRecorder, numeric_function
from asedesign.tuning.delayed import delayed_freqresp, delayed_hinf, grid_gains
from asedesign.tuning.fixed_order import (
    DelayedPlant,
    ModalParametrization,
    closed_loop,
    make_scenarios,
)
from asedesign.tuning.synthetic import flutter_like_plant, starting_controller
from asedesign.tuning.tune import tune, verify_design


def tf(A, B, C, s):
    return C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B)


@settings(max_examples=20, deadline=None)
@given(r=st.integers(1, 5), ny=st.integers(1, 3), nu=st.integers(1, 3), seed=st.integers(0, 10_000))
def test_modal_parametrization_preserves_transfer_function(r, ny, nu, seed):
    rng = np.random.default_rng(seed)
    A, B, C = rng.standard_normal((r, r)), rng.standard_normal((r, ny)), rng.standard_normal((nu, r))
    par, p = ModalParametrization.from_controller(A, B, C)
    assert p.size == par.n_params == r + r * ny - r + nu * r  # one fixed B entry per state
    Ac, Bc, Cc, Dc = par.matrices(p)
    assert np.all(Dc == 0)
    for s in (0.3j, 1.0 + 2.0j, 7j):
        G0, G1 = tf(A, B, C, s), tf(Ac, Bc, Cc, s)
        assert np.max(np.abs(G0 - G1)) < 1e-8 * (1 + np.max(np.abs(G0)))
    # affine: p -> matrices
    q = rng.standard_normal(p.size)
    M = [np.concatenate([m.ravel() for m in par.matrices(x)]) for x in (p, p + q, p + 2 * q)]
    assert np.allclose(M[2] - M[1], M[1] - M[0])


def test_modal_parametrization_bad_input():
    with pytest.raises(InputError, match="Ac"):
        ModalParametrization.from_controller([[1.0, 1.0], [0.0, 1.0]], [[0.0], [1.0]], [[1.0, 0.0]])
    par, p = ModalParametrization.from_controller(np.diag([-1.0, -2.0]), [[1.0], [1.0]], [[1.0, 1.0]])
    with pytest.raises(InputError, match="p"):
        par.matrices(p[:-1])


def test_closed_loop_eq47_matches_undelayed_interconnection():
    P = flutter_like_plant(0.05)
    Ac, Bc, Cc, Dc = starting_controller(gain=2.0)
    Dc = np.array([[0.3]])
    cl = closed_loop(P, Ac, Bc, Cc, Dc, 0.0)
    Acl = cl.A[0] + cl.A[1]
    # standard feedback u = Cc xc + Dc y, y = Cy x
    ref = np.block([[P.A + P.Bu @ Dc @ P.Cy, P.Bu @ Cc], [Bc @ P.Cy, Ac]])
    assert np.allclose(Acl, ref)
    # exact delayed peak gain at tau = 0 equals the Hamiltonian H-infinity norm
    Bcl, Ccl, Dcl = cl.B[0] + cl.B[1], cl.C[0] + cl.C[1], cl.D[0] + cl.D[1]
    ref_norm = hinf_norm((Acl, Bcl, Ccl, Dcl)).value
    got = delayed_hinf(cl, roots=np.linalg.eigvals(Acl)).value
    assert abs(got - ref_norm) < 1e-7 * ref_norm


def test_grid_gains_gradient_vs_finite_differences():
    par, p0 = ModalParametrization.from_controller(*starting_controller(gain=2.0))
    sc = make_scenarios([flutter_like_plant(0.05)], [0.1], par)[0]
    w = np.linspace(0.1, 10, 40)
    sig, g = grid_gains(sc.system(p0), w, sc.derivatives(p0))
    assert np.allclose(sig, delayed_freqresp(sc.system(p0), w), rtol=1e-12)
    for k in range(p0.size):
        e = np.zeros(p0.size)
        e[k] = 1e-6 * max(1, abs(p0[k]))
        fd = (grid_gains(sc.system(p0 + e), w)[0] - grid_gains(sc.system(p0 - e), w)[0]) / (2 * e[k])
        assert np.max(np.abs(fd - g[:, k])) < 1e-6 * max(1.0, np.max(np.abs(fd)))


def test_casadi_callback_with_jacobian_in_ipopt():
    import casadi as ca

    def fobj(x):
        return np.array([(x[0] - 1) ** 2 + (x[1] - 2) ** 2]), np.array([[2 * (x[0] - 1), 2 * (x[1] - 2)]])

    def gcon(x):
        return np.array([x[0] ** 2 + x[1] ** 2]), np.array([[2 * x[0], 2 * x[1]]])

    F, G = numeric_function("f", fobj, 2, 1), numeric_function("g", gcon, 2, 1)
    X = ca.MX.sym("x", 2)
    rec = IterationRecorder(2, 1)
    r = solve_casadi_nlp({"x": X, "f": F(X), "g": G(X)}, [0.1, 0.1], lbg=-np.inf, ubg=1.0,
                         options={"ipopt.hessian_approximation": "limited-memory", "iteration_callback": rec.callback})
    assert r.info.ok
    assert np.allclose(r.x, np.array([1.0, 2.0]) / np.sqrt(5), atol=1e-7)
    assert len(rec.records) == r.info.iterations + 1


def test_synthetic_fixed_order_tuning_verified_independently(synthetic_problem):
    from asedesign.delay.critical import critical_delays

    plants, taus, par, p0, scs = synthetic_problem
    delta = 0.2
    # the start is unstable with the delays (the stabilising phase must run)
    assert np.max(verify_design(scs, p0).abscissa) > 0
    res = tune(scs, p0, objective="hinf", delta=delta, m=2, max_iter=25)
    assert res.stabilise_info is not None and res.stabilise_info.ok
    assert res.feasible and res.verification.passed
    assert np.all(res.verification.abscissa <= -delta + 1e-8)
    assert len([r for r in res.iterates if r.phase == "ipopt"]) >= 2
    assert all(r.feasible == (r.abscissa <= -delta + 1e-9) for r in res.iterates)
    first_feasible = next(r for r in res.iterates if r.phase == "ipopt")
    assert res.objective < 0.9 * first_feasible.objective  # the peak gain really went down
    # independent check 1: rightmost roots by the delay module at a much finer N
    ver = verify_design(scs, res.p, delta=delta, N=[3 * n for n in res.N])
    assert ver.passed and np.allclose(ver.abscissa, res.abscissa, atol=1e-8)
    # independent check 2: critical delays of each plant exceed the largest design delay
    for P in plants:
        cl = closed_loop(P, *par.matrices(res.p), 1.0)
        cd = critical_delays(cl.A[0], cl.A[1])
        assert cd.delay_margin > max(taus)
    # independent check 3: the peak gain on a dense grid agrees with the optimiser's
    j = 1
    dense = delayed_hinf(scs[j].system(res.p), omega=np.linspace(1e-3, 200, 40001)).value
    assert dense <= res.hinf[j] * (1 + 1e-6)
    assert dense >= res.hinf[j] * (1 - 1e-3)


def test_stalled_optimiser_reported_with_best_feasible_point(synthetic_problem):
    _, _, _, p0, scs = synthetic_problem
    res = tune(scs, p0, objective="hinf", delta=0.2, m=2, max_iter=3)
    assert res.info.status is SolverStatus.MAX_ITERATIONS
    assert res.feasible and res.verification.passed
    feas = [r.objective for r in res.iterates if r.phase == "ipopt" and r.feasible]
    assert res.objective <= min(feas) + 1e-9


def test_tune_bad_input(synthetic_problem):
    plants, _, par, p0, scs = synthetic_problem
    with pytest.raises(InputError, match="objective"):
        tune(scs, p0, objective="margin")
    with pytest.raises(InputError, match="delta"):
        tune(scs, p0, delta=-1.0)
    with pytest.raises(InputError, match="plants"):
        make_scenarios([object()], [0.1], par)
    with pytest.raises(InputError, match="tau"):
        closed_loop(plants[0], *par.matrices(p0), -0.1)


def test_delay_margin_gradient_and_mode():
    from asedesign.delay.critical import critical_delays
    from asedesign.tuning.spectral import RootEvaluator
    from asedesign.tuning.tune import _Margins

    plants = [flutter_like_plant(0.05), flutter_like_plant(0.02)]
    par, p0 = ModalParametrization.from_controller(*starting_controller(gain=2.0))
    scs = make_scenarios(plants, [0.05], par, performance=lambda i, j: i == 0)
    M = _Margins(RootEvaluator(scs, m=2, N=20), [0, 1], cap=1.0)
    v, J = M(p0)
    for i, P in enumerate(plants):
        cl = closed_loop(P, *par.matrices(p0), 1.0)
        assert abs(v[i] - critical_delays(cl.A[0], cl.A[1]).delay_margin) < 1e-12
    for k in range(p0.size):
        e = np.zeros(p0.size)
        e[k] = 1e-6 * max(1, abs(p0[k]))
        fd = (M(p0 + e)[0] - M(p0 - e)[0]) / (2 * e[k])
        assert np.allclose(fd, J[:, k], rtol=1e-5, atol=1e-9)
    res = tune(scs, p0, objective="delay_margin", delta=0.05, m=2, max_iter=15, hinf_max=1.0)
    assert res.feasible and res.verification.passed
    assert np.nanmax(res.hinf) <= 1.0 * (1 + 1e-6)
    from asedesign.delay.roots import rightmost_roots

    dm = []
    for P in plants:
        A = closed_loop(P, *par.matrices(res.p), 1.0).A
        dm.append(critical_delays(A[0], A[1]).delay_margin)
        below = rightmost_roots([A[0], A[1]], [0.0, 0.98 * dm[-1]], count=4).roots[0].real
        above = rightmost_roots([A[0], A[1]], [0.0, 1.02 * dm[-1]], count=4).roots[0].real
        assert below < 0 < above
    assert min(dm) > 2 * min(v)  # independently verified improvement of the delay margin
    assert abs(min(dm) + res.objective) < 1e-9


def test_delayed_plant_from_statespace():
    import control

    P = flutter_like_plant(0.05)
    B = np.hstack([P.Bu, P.Bw])
    C = np.vstack([P.Cy, P.Cz])
    D = np.zeros((3, 2))
    D[2, 0] = P.Dzu[1, 0]
    sys = control.ss(P.A, B, C, D, inputs=["u", "w"], outputs=["y", "z1", "z2"])
    Q = DelayedPlant.from_statespace(sys, control_inputs=["u"], disturbance_inputs=["w"],
                                     measured_outputs=["y"], performance_outputs=["z1", "z2"])
    for nm in ("A", "Bu", "Cy", "Bw", "Cz", "Dzu", "Dyw", "Dzw"):
        assert np.array_equal(getattr(Q, nm), getattr(P, nm)), nm
    with pytest.raises(InputError, match="control_inputs"):
        DelayedPlant.from_statespace(sys, control_inputs=["x"], measured_outputs=["y"])
    D2 = D.copy()
    D2[0, 0] = 1.0
    with pytest.raises(InputError, match="D_yu"):
        DelayedPlant.from_statespace(control.ss(P.A, B, C, D2), control_inputs=[0], measured_outputs=[0])


def test_hinf_with_required_delay_margins():
    from asedesign.delay.critical import critical_delays

    plants = [flutter_like_plant(0.05), flutter_like_plant(0.02)]
    par, p0 = ModalParametrization.from_controller(*starting_controller(gain=2.0))
    scs = make_scenarios(plants, [0.05], par, performance=lambda i, j: i == 0)
    dm0 = [critical_delays(*closed_loop(P, *par.matrices(p0), 1.0).A).delay_margin for P in plants]
    h0 = delayed_hinf(scs[0].system(p0)).value
    res = tune(scs, p0, objective="hinf", delta=0.05, m=2, max_iter=20, margin_min=[1.5 * d for d in dm0])
    assert res.feasible and res.verification.passed
    dm = [critical_delays(*closed_loop(P, *par.matrices(res.p), 1.0).A).delay_margin for P in plants]
    assert all(d >= 1.5 * d0 * (1 - 1e-9) for d, d0 in zip(dm, dm0))  # checked by the delay module
    assert res.objective < h0


def test_root_tracking_matches_full_computation(synthetic_problem):
    from asedesign.tuning.spectral import RootEvaluator

    _, _, _, p0, scs = synthetic_problem
    full = RootEvaluator(scs, m=2, N=20)
    tracked = RootEvaluator(scs, m=2, N=20, track=True, full_every=4)
    rng = np.random.default_rng(3)
    p = p0.copy()
    for _ in range(9):
        p = p + 1e-2 * rng.standard_normal(p.size) * np.abs(p)
        a, ja = full.values_and_jacobian(p)
        b, jb = tracked.values_and_jacobian(p)
        assert np.allclose(a, b, atol=1e-10) and np.allclose(ja, jb, rtol=1e-6, atol=1e-8)
    assert tracked.n_full < full.n_full  # the collocation eigenvalues were really skipped


def test_root_constraint_jacobian_vs_finite_differences(synthetic_problem):
    from asedesign.tuning.spectral import RootEvaluator

    _, _, _, p0, scs = synthetic_problem
    ev = RootEvaluator(scs, m=2, N=20)
    v, J = ev.values_and_jacobian(p0)
    assert v.shape == (len(scs) * 2,) and J.shape == (v.size, p0.size)
    for k in range(p0.size):
        e = np.zeros(p0.size)
        e[k] = 1e-6 * max(1.0, abs(p0[k]))
        fd = (ev.values(p0 + e) - ev.values(p0 - e)) / (2 * e[k])
        assert np.allclose(fd, J[:, k], rtol=1e-5, atol=1e-8)
