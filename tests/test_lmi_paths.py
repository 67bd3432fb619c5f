"""LMI synthesis: the one-SDP path (reconstruction from the gamma-optimal point), the refinement
decision from the bound multipliers, the stalled-solver retry, and the scaling argument they rest on."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import control

from asedesign.errors import InputError
from asedesign.synthesis import hinf_lmi, load_compleib
from asedesign.synthesis import lmi as lmi_mod


def _plant(refdir, name):
    return load_compleib(refdir / "compleib" / f"{name}.mat")


def _projected_max_eig(sp, R, S, g):
    """Largest eigenvalues of the two projected bounded-real LMIs at (R, S, gamma), in numpy."""
    A, B1, B2, C1, C2, D11, D12, D21 = sp.A, sp.B1, sp.B2, sp.C1, sp.C2, sp.D11, sp.D12, sp.D21
    nw, nz = B1.shape[1], C1.shape[0]
    NR = sla.null_space(np.hstack([B2.T, D12.T]))
    NS = sla.null_space(np.hstack([C2, D21]))
    M1 = np.block([[A @ R + R @ A.T, R @ C1.T, B1], [C1 @ R, -g * np.eye(nz), D11], [B1.T, D11.T, -g * np.eye(nw)]])
    M2 = np.block([[A.T @ S + S @ A, S @ B1, C1.T], [B1.T @ S, -g * np.eye(nw), D11.T], [C1, D11, -g * np.eye(nz)]])
    T1, T2 = sla.block_diag(NR, np.eye(nw)), sla.block_diag(NS, np.eye(nz))
    e1 = np.linalg.eigvalsh(0.5 * (T1.T @ M1 @ T1 + (T1.T @ M1 @ T1).T)).max()
    e2 = np.linalg.eigvalsh(0.5 * (T2.T @ M2 @ T2 + (T2.T @ M2 @ T2).T)).max()
    return e1, e2


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(min_value=0, max_value=10_000), st.floats(min_value=1.0005, max_value=1.1))
def test_scaled_gamma_point_stays_feasible(seed, a):
    """(a R, a S) at a gamma is feasible whenever (R, S) is at gamma (the direct path's premise)."""
    rng = np.random.default_rng(seed)
    n = 3
    A = rng.standard_normal((n, n)) - 2.0 * np.eye(n)
    P = control.ss(A, rng.standard_normal((n, 3)), rng.standard_normal((3, n)),
                   np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [0.5, 1.0, 0.0]]))
    parts = lmi_mod._partition(P, 1, 1)
    sp = lmi_mod._prepare(*parts[:8], balance=True)
    info, g, R, S, _gain = lmi_mod._solve_gamma(sp, solver="CLARABEL", beta=1e4, eps=1e-9, options={})
    assert info.ok and g is not None
    e1, e2 = _projected_max_eig(sp, R, S, g)
    scale = max(1.0, g, np.linalg.norm(R, 2), np.linalg.norm(S, 2))
    assert e1 <= 1e-7 * scale and e2 <= 1e-7 * scale  # the solver's point, to its feasibility tolerance
    # congruence with diag(sqrt a, sqrt a, 1/sqrt a) (norm^2 = a) plus a more negative w or z block:
    # the largest eigenvalue can grow at most by the factor a where it is positive
    f1, f2 = _projected_max_eig(sp, a * R, a * S, a * g)
    assert f1 <= a * max(e1, 0.0) + 1e-12 * scale
    assert f2 <= a * max(e2, 0.0) + 1e-12 * scale
    # the coupling becomes strict: sqrt eig(a R a S) = a sqrt eig(R S) >= a (1 - feasibility tol) > 1
    _, sig0 = lmi_mod._balancing_transform(R, S)
    _, sig = lmi_mod._balancing_transform(a * R, a * S)
    assert np.allclose(sig, a * sig0, rtol=1e-8)
    assert sig0.min() >= 1 - 1e-4 and sig.min() > 1.0


def test_one_sdp_when_the_optimum_reconstructs(refdir):
    """DIS5 (regular): controller from the gamma-optimal point itself -> one SDP in total, certified
    within 1 % of the optimum, the optimum equal to the Riccati gamma."""
    pl = _plant(refdir, "DIS5")
    r = hinf_lmi(pl.sys, pl.nmeas, pl.ncon)
    assert r.ok and r.n_solves == 1 and r.backoff_info is None
    assert r.closed_loop_hinf <= r.gamma * (1 + 1e-3)
    assert r.closed_loop_hinf <= 1.01 * r.gamma_opt
    _, _, g_ric, _ = control.hinfsyn(pl.sys, pl.nmeas, pl.ncon)
    assert abs(r.gamma_opt - g_ric) <= 5e-3 * g_ric
    # conditioning of the direct path: controller poles within DIRECT_SPEED x the plant's scale
    wK = np.max(np.abs(np.linalg.eigvals(np.asarray(r.controller.A))))
    assert wK <= lmi_mod.DIRECT_SPEED * np.linalg.norm(np.asarray(pl.sys.A), 2) * 10
    # the back-off (second-SDP) path on the same plant delivers an equivalent design
    r2 = hinf_lmi(pl.sys, pl.nmeas, pl.ncon, direct=False)
    assert r2.ok and r2.n_solves >= 2
    assert np.isclose(r2.gamma_opt, r.gamma_opt, rtol=1e-6)
    assert r2.closed_loop_hinf <= 1.01 * r.gamma_opt


def test_ill_conditioned_direct_result_goes_to_the_backoff(refdir):
    """AC2 (singular): the direct reconstruction certifies but leaves a closed-loop pole at
    ~-4e-5 rad/s with controller poles ~1e6 rad/s; it must be refused and the conditioned
    back-off SDP used instead (closed loop well damped)."""
    pl = _plant(refdir, "AC2")
    r = hinf_lmi(pl.sys, pl.nmeas, pl.ncon)
    assert r.ok and r.n_solves >= 2 and r.backoff_info is not None
    assert np.max(r.closed_loop_poles.real) < -1e-3
    assert r.closed_loop_hinf <= 1.01 * r.gamma_opt


def test_infeasible_solver_point_is_rejected(refdir):
    """A point that violates the coupling (eig(R S) < 1) is reported as a violation."""
    pl = _plant(refdir, "AC4")
    sp = lmi_mod._prepare(*lmi_mod._partition(pl.sys, pl.nmeas, pl.ncon)[:8], balance=True)
    info, g, R, S, _ = lmi_mod._solve_gamma(sp, solver="CLARABEL", beta=1e4, eps=1e-9, options={})
    assert lmi_mod._point_violation(sp, R, S, g) <= 1e-6
    assert lmi_mod._point_violation(sp, 0.5 * R, 0.5 * S, g) > 1e-3  # eig(RS) / 4 < 1
    assert lmi_mod._point_violation(sp, R, S, 0.5 * g) > 0  # below the optimum: LMIs violated


def test_refinement_when_the_multipliers_predict_a_gain(refdir):
    """HE1 is singular: the bound on R, S matters (5 % in gamma); the refinement must still run."""
    pl = _plant(refdir, "HE1")
    r = hinf_lmi(pl.sys, pl.nmeas, pl.ncon)
    assert r.ok and r.n_solves >= 2
    assert abs(r.gamma_opt - 0.0737) <= 5e-3 * 0.0737
    no = hinf_lmi(pl.sys, pl.nmeas, pl.ncon, refine=0)
    assert no.gamma_opt > 1.03 * r.gamma_opt  # without it the bound costs > 3 %


def test_stalled_solver_is_retried(refdir):
    """HE5: Clarabel stalls at a 4e-3 relative gap (NumericalError); the relaxed retry recovers the
    optimum (Riccati value within 0.5 %) and the design is certified."""
    pl = _plant(refdir, "HE5")
    _, _, g_ric, _ = control.hinfsyn(pl.sys, pl.nmeas, pl.ncon)
    r = hinf_lmi(pl.sys, pl.nmeas, pl.ncon)
    assert r.ok
    assert abs(r.gamma_opt - g_ric) <= 5e-3 * g_ric
    assert r.closed_loop_hinf <= r.gamma * (1 + 1e-3)
    assert r.closed_loop_hinf <= 1.01 * r.gamma_opt


def test_refine_tol_checked():
    P = control.ss(np.array([[-1.0]]), np.array([[1.0, 1.0]]), np.array([[1.0], [1.0]]),
                   np.array([[0.0, 1.0], [1.0, 0.0]]))
    with pytest.raises(InputError, match="refine_tol"):
        hinf_lmi(P, 1, 1, refine_tol=-1.0)
    with pytest.raises(InputError, match="refine_tol"):
        hinf_lmi(P, 1, 1, refine_tol=float("nan"))
