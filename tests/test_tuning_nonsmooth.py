"""Nonsmooth optimisers and the analytic spectral-abscissa optima O1, O2 of dde_tests.json."""
from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.special import lambertw

from asedesign.errors import InputError
from asedesign.tuning.nonsmooth import (
    bfgs_weak_wolfe,
    gradient_sampling,
    min_norm_convex,
    minimize_nonsmooth,
)
from asedesign.tuning.sensitivity import cluster_roots
from asedesign.tuning.spectral import RootEvaluator, Scenario


def nonsmooth_rosenbrock(x, w=8.0):
    r = x[1] - x[0] ** 2
    f = w * abs(r) + (1 - x[0]) ** 2
    g = np.array([-2 * x[0] * w * np.sign(r) - 2 * (1 - x[0]), w * np.sign(r)])
    return f, g


def test_min_norm_convex():
    G = np.array([[1.0, -1.0, 0.0], [1.0, 1.0, 3.0]])
    d, w = min_norm_convex(G)
    assert np.allclose(d, [0.0, 1.0], atol=1e-6) and abs(w.sum() - 1) < 1e-12 and np.all(w >= 0)
    d, _ = min_norm_convex(np.array([[1.0, -1.0], [0.0, 0.0]]))
    assert np.linalg.norm(d) < 1e-6


def test_bfgs_weak_wolfe_nonsmooth_rosenbrock():
    r = bfgs_weak_wolfe(nonsmooth_rosenbrock, [-1.2, 1.0], max_iter=1000, tol=1e-10)
    assert r.info.status.ok
    assert np.linalg.norm(r.x - 1.0) < 1e-4 and r.f < 1e-8
    assert np.all(np.diff(r.history) <= 0)  # monotone descent


def test_gradient_sampling_nonsmooth_rosenbrock():
    r = gradient_sampling(nonsmooth_rosenbrock, [-1.2, 1.0], max_iter=2000, tol=1e-6)
    assert r.info.status.ok
    assert np.linalg.norm(r.x - 1.0) < 1e-4


def test_bfgs_refuses_infeasible_start_and_bad_constants():
    with pytest.raises(InputError, match="x0"):
        bfgs_weak_wolfe(lambda x: (np.inf, x), [1.0])
    with pytest.raises(InputError, match="c1"):
        bfgs_weak_wolfe(nonsmooth_rosenbrock, [0.0, 0.0], c1=0.6, c2=0.5)


def o1_scenario(a, tau):
    return Scenario(lambda p: (np.array([[[a]], [[-p[0]]]]), [0.0, tau]), affine=True, name="O1")


def o2_scenario(tau):
    def build(p):
        return np.array([[[0.0, 1.0], [0.0, 0.0]], [[0.0, 0.0], [-p[0], -p[1]]]]), [0.0, tau]

    return Scenario(build, affine=True, name="O2")


def test_cluster_roots_at_lambert_double_root():
    # x' = a x - k x(t - tau) at k* has the double root a - 1/tau; nearby the moment roots
    # match the Lambert-W branches 0 and -1 and their derivatives
    a, tau = 1.0, 0.5
    ks = np.exp(a * tau - 1) / tau
    for k in (ks * (1 - 1e-6), ks * (1 + 1e-6)):
        A, t = np.array([[[a]], [[-k]]]), np.array([0.0, tau])
        dA = np.zeros((1, 2, 1, 1))
        dA[0, 1] = -1.0
        cr = cluster_roots(A, t, dA, a - 1 / tau, 0.3, 2)
        z = -k * tau * np.exp(-a * tau)
        ref = np.array([a + lambertw(z, b) / tau for b in (0, -1)])
        assert abs(cr.count - 2) < 1e-9
        got = np.sort_complex(cr.roots)
        ref = np.sort_complex(ref if k > ks else ref.real + 0j)
        assert np.max(np.abs(got - ref)) < 1e-10
        # conjugate side: common real part; derivative of Re equals d(a + Re W/tau)/dk, bounded
        if k > ks:
            h = 1e-9
            fd = (np.real(a + lambertw(-(k + h) * tau * np.exp(-a * tau)) / tau) - ref[0].real) / h
            assert np.allclose(cr.gradients[:, 0].real, fd, rtol=1e-3)


@pytest.mark.parametrize("case", [0, 1])
def test_O1_optimum(refdir, case):
    ref = json.loads((refdir / "dde_tests.json").read_text())["spectral_abscissa_optima"]["O1"]["cases"][case]
    ev = RootEvaluator([o1_scenario(ref["a"], ref["tau"])], m=1)
    ev.calibrate_N([0.5 * ref["k"]])
    r = minimize_nonsmooth(ev.abscissa, [0.5 * ref["k"]], bfgs_options={"tol": 1e-10})
    assert abs(r.x[0] - ref["k"]) < 1e-6
    assert abs(r.f - ref["alpha"]) < 1e-4
    # independent check: Lambert W principal branch at the optimum (scipy returns nan at
    # exactly z = -1/e, so evaluate a relative 1e-13 away: alpha moves by ~sqrt(1e-13))
    z = -r.x[0] * ref["tau"] * np.exp(-ref["a"] * ref["tau"])
    lam = ref["a"] + lambertw(z * (1 - 1e-13)) / ref["tau"]
    assert abs(lam.real - ref["alpha"]) < 1e-4


def test_O2_optimum_weak_wolfe(refdir):
    o2 = json.loads((refdir / "dde_tests.json").read_text())["spectral_abscissa_optima"]["O2"]
    tau = 2.0  # any delay: the optimum scales as kp* tau^2, kd* tau, alpha* tau
    kp_s, kd_s = 0.0791223398932496 / tau**2, 0.4611587920072035 / tau
    assert abs(o2["alpha_tau"] - (-2 + np.sqrt(2))) < 1e-12
    ev = RootEvaluator([o2_scenario(tau)], m=1, N=14)
    x0 = [1.25 * kp_s, 1.1 * kd_s]
    r = minimize_nonsmooth(ev.abscissa, x0, bfgs_options={"tol": 1e-10, "max_iter": 300})
    assert abs(r.x[0] - kp_s) < 1e-4 and abs(r.x[1] - kd_s) < 1e-4
    assert abs(r.f * tau - o2["alpha_tau"]) < 1e-4
    # the optimal root is triple: three roots within eps^(1/3)-ish of alpha*
    roots = ev._evaluate(r.x, False).all_roots[0]
    assert np.sum(np.abs(roots - o2["alpha_tau"] / tau) < 1e-2) >= 3


@pytest.mark.slow
def test_O2_optimum_from_far_start_needs_sampling_restart():
    tau = 1.0
    kp_s, kd_s = 0.0791223398932496, 0.4611587920072035
    ev = RootEvaluator([o2_scenario(tau)], m=1, N=14)
    first = bfgs_weak_wolfe(ev.abscissa, [0.05, 0.3], tol=1e-10, max_iter=300)
    r = minimize_nonsmooth(ev.abscissa, [0.05, 0.3], bfgs_options={"tol": 1e-10, "max_iter": 300})
    assert r.f <= first.f
    assert abs(r.x[0] - kp_s) < 1e-4 and abs(r.x[1] - kd_s) < 1e-4


def test_minimize_nonsmooth_stops_at_its_time_limit():
    import time

    def slow_abs(x):  # |x1| + |x2|, a kink at 0, each evaluation >= 1 ms
        time.sleep(0.001)
        return float(np.sum(np.abs(x))), np.sign(x)

    t = time.perf_counter()
    r = minimize_nonsmooth(slow_abs, np.array([3.0, -2.0]), rounds=50, time_limit=0.2,
                           bfgs_options={"max_iter": 10_000, "tol": 0.0},
                           sampling_options={"max_iter": 10_000, "tol": 0.0, "eps_min": 0.0})
    assert time.perf_counter() - t < 2.0  # not the 10 000-iteration budget
    assert r.info.raw_status == "time_limit" and r.info.status.value == "max_iterations"
    assert r.f == pytest.approx(float(np.sum(np.abs(r.x)))) and r.f < 5.0  # best iterate, lower than the start
    with pytest.raises(InputError, match="time_limit"):
        minimize_nonsmooth(slow_abs, np.zeros(2), time_limit=-1.0)
