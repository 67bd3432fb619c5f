"""Penalty + log-barrier BFGS tuning and the wing driver's cutting planes (synthetic plants)."""
from __future__ import annotations

import numpy as np
import pytest

from asedesign.delay import critical_delays, newton_root, rightmost_roots
from asedesign.errors import InputError
from asedesign.tuning.barrier import tune_barrier
from asedesign.tuning.delayed import delayed_hinf
from asedesign.tuning.fixed_order import (
    closed_loop,
)
from asedesign.tuning.sensitivity import polish_root
from asedesign.tuning.synthetic import flutter_like_plant, starting_controller
from asedesign.tuning.tune import verify_design
from asedesign.tuning.wing import check_controller, tune_wing


def test_polish_root_is_the_delay_module_newton():
    A = np.array([[[0.0, 1.0], [-4.0, -0.1]], [[0.0, 0.0], [-1.0, -0.5]]])
    tau = np.array([0.0, 0.3])
    lam0 = rightmost_roots(list(A), list(tau), count=2).roots[0] + 0.01
    a, b = polish_root(A, tau, lam0), newton_root(A, tau, lam0, tol=1e-13, maxiter=50)
    assert a.root == b.lam and a.converged
    T = -a.root * np.eye(2) + A[0] + A[1] * np.exp(-tau[1] * a.root)
    assert np.linalg.svd(T, compute_uv=False)[-1] < 1e-12 * (1 + np.abs(A).sum())


def test_barrier_tuning_feasible_every_barrier_iterate_and_verified(synthetic_problem):
    plants, taus, par, p0, scs = synthetic_problem
    delta = 0.2
    assert np.max(verify_design(scs, p0).abscissa) > 0  # infeasible start: the penalty phase runs
    res = tune_barrier(scs, p0, delta=delta, m=2, max_iter=25, penalty_iter=40, mu=(1e-3,))
    assert res.feasible and res.verification.passed
    # the performance loop is unstable at the start, so its peak gain means nothing there: the
    # feasibility phase falls back from the penalty to the spectral abscissa
    assert res.info.message.startswith("abscissa:") and "barrier" in res.info.message
    bar = [r for r in res.iterates if r.phase.startswith("barrier")]
    assert len(bar) >= 2 and all(r.feasible for r in bar)  # the barrier never leaves the feasible set
    assert all(r.abscissa <= -delta for r in bar)
    first = next(r for r in res.iterates if r.phase.startswith("barrier"))
    assert res.objective < 0.9 * first.objective  # the peak gain really went down
    # independent checks: roots at a much finer N, critical delays, dense-grid peak
    ver = verify_design(scs, res.p, delta=delta, N=[3 * n for n in res.N])
    assert ver.passed and np.allclose(ver.abscissa, res.abscissa, atol=1e-8)
    for P in plants:
        cd = critical_delays(*closed_loop(P, *par.matrices(res.p), 1.0).A)
        assert cd.delay_margin > max(taus)
    dense = delayed_hinf(scs[1].system(res.p), omega=np.linspace(1e-3, 200, 40001)).value
    assert dense == pytest.approx(res.hinf[1], rel=1e-3)


def test_barrier_rejects_bad_options(synthetic_problem):
    _, _, _, p0, scs = synthetic_problem
    with pytest.raises(InputError, match="delta"):
        tune_barrier(scs, p0, delta=[0.1, 0.2])
    with pytest.raises(InputError, match="delta"):
        tune_barrier(scs, p0, delta=-1.0)
    with pytest.raises(InputError, match="mu"):
        tune_barrier(scs, p0, mu=())


def test_wing_driver_meets_margin_requirements_checked_by_crossings():
    # "speeds" = growing negative damping of the flutter mode; requirement: stable on [0, tau_req]
    plants = {float(V): flutter_like_plant(0.01 * V, name=f"V={V}") for V in (1, 2, 3, 4)}
    K0 = starting_controller(gain=2.0)
    start = check_controller(plants, K0, tau_d=0.05, design_speed=4.0, required={})
    cl = {V: closed_loop(P, *K0, 0.05) for V, P in plants.items()}
    tc0 = {V: critical_delays(c.A[0], c.A[1]).delay_margin for V, c in cl.items()}
    req = {3.0: 1.5 * tc0[3.0], 4.0: 1.5 * tc0[4.0]}
    w = tune_wing(plants, K0, design_speed=4.0, tau_d=0.05, required=req, delta=0.02, max_rounds=2,
                  max_iter=20, penalty_iter=30, mu=(1e-3,))
    assert not w.start_check.margins_ok and w.check.margins_ok and w.check.stable
    assert w.rounds and all(np.isfinite(r["peak"]) for r in w.rounds)
    # the check is the crossing method on the final controller, recomputed here
    for V, t in req.items():
        c = closed_loop(plants[V], *w.controller, 0.05)
        tcv = critical_delays(c.A[0], c.A[1]).delay_margin
        assert tcv == pytest.approx(w.check.critical_delay_s[V], rel=1e-6) and tcv >= t
        # and by roots just inside the interval
        assert rightmost_roots([c.A[0], c.A[1]], [0.0, 0.99 * t], count=4).spectral_abscissa < 0
    assert start.hinf > 0 and np.isfinite(w.check.hinf)
