"""LMI synthesis, the work around the solver: state balancing with incremental updates, the batched
Schur-form frequency sweep, the certificate's early exit and the certificate of candidates that can
only count through a lower norm. Each is checked against the plain computation it replaces."""
from __future__ import annotations

import numpy as np
import pytest

from asedesign.lti import freqresp_sigma_max, hinf_norm
from asedesign.solvers import SolveInfo, SolverStatus
from asedesign.synthesis import load_compleib
from asedesign.synthesis import lmi as lmi_mod


def _plant(refdir, name):
    return load_compleib(refdir / "compleib" / f"{name}.mat")


def _balance_reference(A, B, C, iters: int = 40) -> np.ndarray:
    """The Gauss-Seidel balancing as first written: rows and columns formed whole at every step."""
    n = A.shape[0]
    d = np.ones(n)
    for _ in range(iters):
        changed = False
        for i in range(n):
            ac, ar = A[:, i] * (d[i] / d), A[i, :] * (d / d[i])
            col = np.linalg.norm(np.r_[ac, C[:, i] * d[i]]) - abs(ac[i])
            row = np.linalg.norm(np.r_[ar, B[i, :] / d[i]]) - abs(ac[i])
            if col == 0.0 or row == 0.0:
                continue
            f = 2.0 ** np.round(0.5 * np.log2(row / col))
            if f != 1.0 and abs(np.log2(f)) >= 1:
                d[i] *= f
                changed = True
        if not changed:
            break
    return d


@pytest.mark.parametrize("seed", range(6))
def test_balance_states_equals_the_plain_sweep(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 25))
    s = 10.0 ** rng.uniform(-6, 6, n)  # badly scaled states
    A = (rng.standard_normal((n, n)) * (rng.random((n, n)) < 0.6)) * s[:, None] / s[None, :]
    B = rng.standard_normal((n, 3)) * s[:, None]
    C = rng.standard_normal((4, n)) / s[None, :]
    np.testing.assert_array_equal(lmi_mod._balance_states(A, B, C), _balance_reference(A, B, C))


@pytest.mark.parametrize("name", ["AC4", "HE6", "ROC10", "HF2D18", "AC10"])
def test_balance_states_equals_the_plain_sweep_on_compleib(refdir, name):
    pl = _plant(refdir, name)
    A, B, C = (np.asarray(m, dtype=float) for m in (pl.sys.A, pl.sys.B, pl.sys.C))
    np.testing.assert_array_equal(lmi_mod._balance_states(A, B, C), _balance_reference(A, B, C))


@pytest.mark.parametrize("n, m, p", [(1, 1, 1), (4, 1, 3), (6, 2, 2), (8, 3, 2), (10, 4, 5), (30, 2, 6)])
def test_sigma_evaluator_matches_the_per_frequency_svd(n, m, p):
    rng = np.random.default_rng(n * 100 + m * 10 + p)
    A = rng.standard_normal((n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.05) * np.eye(n)  # lightly damped, stable
    B, C, D = rng.standard_normal((n, m)), rng.standard_normal((p, n)), rng.standard_normal((p, m))
    omega = np.r_[0.0, np.logspace(-3, 3, 700)]  # more than one chunk
    got = lmi_mod._sigma_grid(A, B, C, D, omega)
    ref = freqresp_sigma_max(A, B, C, D, omega)
    np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-14 * np.max(ref))


def test_sigma_evaluator_without_states_is_the_feedthrough():
    D = np.array([[3.0, 4.0]])
    f = lmi_mod._sigma_evaluator(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), D)
    np.testing.assert_allclose(f(np.array([0.0, 1.0, 10.0])), 5.0)


def test_certified_norm_early_exit_is_a_lower_bound_above_the_limit():
    rng = np.random.default_rng(7)
    n = 8
    A = rng.standard_normal((n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.1) * np.eye(n)
    B, C, D = rng.standard_normal((n, 2)), rng.standard_normal((3, n)), np.zeros((3, 2))
    poles = np.linalg.eigvals(A)
    full = lmi_mod._certified_norm(A, B, C, D, poles)
    assert full >= hinf_norm((A, B, C, D)).value * (1 - 1e-12)
    # a limit above the norm: the full evaluation, the same value
    assert lmi_mod._certified_norm(A, B, C, D, poles, limit=full * (1 + 1e-3)) == full
    # a limit below it: a sampled value above the limit and not above the norm (the loop fails either way)
    low = lmi_mod._certified_norm(A, B, C, D, poles, limit=0.5 * full)
    assert 0.5 * full < low <= full * (1 + 1e-12)


def _lqg_setup(refdir, name):
    pl = _plant(refdir, name)
    parts = lmi_mod._partition(pl.sys, pl.nmeas, pl.ncon)
    full = lmi_mod._parts_to_ss(parts)
    sp = lmi_mod._prepare(*parts[:8], balance=True)
    lqg, om = lmi_mod._lqg_bound(sp, full, parts[8], pl.nmeas, pl.ncon)
    assert np.isfinite(lqg)
    return pl, parts, full, sp, lqg, om


def test_ill_conditioned_candidate_certified_by_a_level_test(refdir):
    """A candidate that the conditioning filter will refuse counts only through "is its norm below X":
    certified by one level test at gamma_b (1 + CERT_RTOL) (``cl`` that bound, the closed loop kept), its
    norm evaluated on demand (``_exact``) to the plain certificate's value. Below its norm: not ok."""
    pl, parts, full, sp, lqg, om = _lqg_setup(refdir, "DIS5")

    def ctx():
        return lmi_mod._Ctx(full, parts[8], pl.nmeas, pl.ncon, 1.0, "CLARABEL", {}, 3e-3, 1e-6, 1e-9, 0.1,
                            slow_limit=-1e-12, fast_limit=0.0)  # every controller is "too fast"

    plain = lmi_mod._certify(ctx(), om, sp, lqg, 1.0, 0.0, "direct")
    assert plain.ok and plain.cl == pytest.approx(lqg, rel=1e-12) and plain.loop is None
    limit = lqg * (1 + lmi_mod.CERT_RTOL)
    c = ctx()
    tent = lmi_mod._certify(c, om, sp, lqg, 1.0, 0.0, "direct", conditioned=True)
    assert tent.ok and tent.cl == limit and tent.loop is not None
    assert lmi_mod._exact(tent).cl == plain.cl and lmi_mod._exact(tent).ok
    refused = lmi_mod._conditioned(c, tent)
    assert not refused.ok and c.reserve is tent and c.pending == [tent] and c.refused_cl == np.inf
    c2 = ctx()
    low = lmi_mod._certify(c2, om, sp, 0.99 * lqg / (1 + lmi_mod.CERT_RTOL), 1.0, 0.0, "direct", conditioned=True)
    assert not low.ok and low.loop is None and "level test" in c2.last_reason


@pytest.mark.parametrize("seed", range(4))
def test_level_test_agrees_with_the_norm(seed):
    """``_norm_below(x)`` is ``||G||_inf < x`` (stable systems, 1 % either side of the norm, with and
    without a feedthrough, one stiff system whose near-axis Hamiltonian eigenvalues must be discarded)."""
    rng = np.random.default_rng(seed)
    n = 6
    A = rng.standard_normal((n, n))
    if seed == 3:
        A[0, 0] = -1e9  # a pole near -1e9: the imaginary-axis tolerance 1e-8 x 1e9 takes in slow eigenvalues
    A -= (np.max(np.linalg.eigvals(A).real) + 0.1) * np.eye(n)
    B, C = rng.standard_normal((n, 2)), rng.standard_normal((3, n))
    D = 0.1 * rng.standard_normal((3, 2)) if seed % 2 else np.zeros((3, 2))
    poles = np.linalg.eigvals(A)
    g = lmi_mod._certified_norm(A, B, C, D, poles)
    assert lmi_mod._norm_below(A, B, C, D, poles, 1.01 * g)
    assert not lmi_mod._norm_below(A, B, C, D, poles, 0.99 * g)
    assert lmi_mod._norm_below(A, B, C, D, poles, np.inf)


def test_pending_candidates_evaluated_only_below_the_lmi_value(refdir, monkeypatch):
    """A refused candidate certified by a level test enters gamma_upper with its exact norm when that is
    below both the best exhibited norm and the LMI value; otherwise its norm is never evaluated."""
    pl, parts, full, sp, lqg, om = _lqg_setup(refdir, "DIS5")
    c = lmi_mod._Ctx(full, parts[8], pl.nmeas, pl.ncon, 1.0, "CLARABEL", {}, 3e-3, 1e-6, 1e-9, 0.1,
                     slow_limit=-1e-12, fast_limit=0.0)
    tent = lmi_mod._certify(c, om, sp, lqg, 1.0, 0.0, "direct", conditioned=True)
    lmi_mod._conditioned(c, tent)
    best = lmi_mod._Cand(True, 2.0 * lqg, 2.0 * lqg, tent.poles, (np.zeros((1, 1)),) * 4, 0.0, 1.0, "direct")
    calls = []
    orig = lmi_mod._certified_norm
    monkeypatch.setattr(lmi_mod, "_certified_norm", lambda *a, **k: calls.append(1) or orig(*a, **k))
    assert lmi_mod._pending_upper(c, best, best.cl, 0.999 * lqg) == best.cl and not calls  # above the LMI value
    up = lmi_mod._pending_upper(c, best, best.cl, 1.5 * lqg)
    assert up == pytest.approx(lqg, rel=1e-12) and len(calls) == 1
    assert lmi_mod._pending_upper(c, tent, best.cl, 1.5 * lqg) == best.cl  # the delivered one itself: skipped


def test_refinement_restores_a_bound_cut_for_a_numerical_failure(refdir, monkeypatch):
    """AC7 (2026-12-22): the first gamma solves fail numerically, the retry cuts the bound on R, S from
    1e4 to 1e2, and refining at 1e2 stalled at 0.090 (gamma_opt 0.075) where the bound 1e4 gives 0.0381.
    The refinement, in balanced coordinates, tries the original bound first and keeps it when it pays."""
    pl = _plant(refdir, "DIS5")
    parts = lmi_mod._partition(pl.sys, pl.nmeas, pl.ncon)
    sp = lmi_mod._prepare(*parts[:8], balance=True)
    n = sp.A.shape[0]
    ctx = lmi_mod._Ctx(lmi_mod._parts_to_ss(parts), parts[8], pl.nmeas, pl.ncon, 1.0, "CLARABEL", {}, 3e-3, 1e-6,
                       1e-9, 0.1, slow_limit=-1e-6, fast_limit=1e6)
    info_ok = SolveInfo("CLARABEL", SolverStatus.OPTIMAL, "optimal", 20, 0.01, "")
    info_bad = SolveInfo("CLARABEL", SolverStatus.NUMERICAL_ERROR, "solver_error", 0, 0.01, "failed")
    calls = []

    def fake_level(c, s, *, beta, eps, lam, opts):
        calls.append(beta)
        if len(calls) <= 2:
            return info_bad  # default, then relaxed tolerances: then the bound is cut
        g = {100.0: 0.2, 1e4: 0.0381}[beta]
        return lmi_mod._Level(s, g, g, np.eye(n), np.eye(n), np.eye(n), np.ones(n), 1.0, beta, info_ok)

    monkeypatch.setattr(lmi_mod, "_gamma_level", fake_level)
    levels, _info, b = lmi_mod._gamma_levels(ctx, sp, beta=1e4, margin=1e-9, lam=0.0, refine=1, refine_tol=1e-3)
    assert calls == [1e4, 1e4, 100.0, 1e4]
    assert [lv.gv for lv in levels] == [0.2, 0.0381] and b == 1e4


def test_lqg_far_below_the_level_no_sdp_reconstruction(refdir, monkeypatch):
    """LQG norm more than LQG_FIRST below the LMI level (ROC4: 25.42 vs 29.50): the SDP reconstructions
    are not tried; the LQG controller, certified the same way, is delivered when the closed-form
    reconstructions give nothing."""
    pl, parts, full, sp, lqg, om = _lqg_setup(refdir, "DIS5")
    ctx = lmi_mod._Ctx(full, parts[8], pl.nmeas, pl.ncon, 1.0, "CLARABEL", {}, 3e-3, 1e-6, 1e-9, 0.1,
                       slow_limit=-1e-6, fast_limit=1e6, om_lqg=om, lqg=lqg)
    n = sp.A.shape[0]

    def no_sdp(c, lv):
        raise AssertionError("an SDP reconstruction was tried")

    for name in ("_omega_sdp", "_backoff_projected", "_backoff_scg"):
        monkeypatch.setattr(lmi_mod, name, no_sdp)
    monkeypatch.setattr(lmi_mod, "_direct", lambda c, lv, conditioned=True: None)
    monkeypatch.setattr(lmi_mod, "_direct_interior", lambda c, lv: None)
    lv = lmi_mod._Level(sp, 2.0 * lqg, 2.0 * lqg, np.eye(n), np.eye(n), np.eye(n), np.ones(n), 0.0, 1.0, None)
    best = lmi_mod._reconstruct(ctx, [lv], direct=True, fast=True)
    assert best.ok and best.source == "lqg" and best.cl == pytest.approx(lqg, rel=1e-12)
    # the LQG controller not far enough below: the SDP reconstructions are tried
    lv = lmi_mod._Level(sp, 1.05 * lqg, 1.05 * lqg, np.eye(n), np.eye(n), np.eye(n), np.ones(n), 0.0, 1.0, None)
    with pytest.raises(AssertionError, match="SDP reconstruction"):
        lmi_mod._reconstruct(ctx, [lv], direct=True, fast=True)


def test_projected_formula_from_its_gamma_free_part(refdir, monkeypatch):
    """The Iwasaki-Skelton candidates from ``_projected_prep`` (made once per point) are bitwise those
    made from scratch, with the residuals of the LMI built at each gamma_b (DIS5's verified point at the
    ladder's levels); ``_direct_candidates`` with a key keeps that part and reuses it."""
    pl = _plant(refdir, "DIS5")
    seen = {}
    orig = lmi_mod._reconstruct

    def spy(ctx, levels, **kw):
        seen["ctx"], seen["lv"] = ctx, levels[-1]
        return orig(ctx, levels, **kw)

    monkeypatch.setattr(lmi_mod, "_reconstruct", spy)
    lmi_mod.hinf_lmi(pl.sys, pl.nmeas, pl.ncon)
    ctx, lv = seen["ctx"], seen["lv"]
    gs, sp = lmi_mod._scaled_level(ctx, lv)
    X = (1.0 + 0.5 * ctx.backoff) * np.diag(lv.sig)
    prep = lmi_mod._projected_prep(sp, X, X)
    T, sig = lmi_mod._balancing_transform(X, X)
    sig = np.maximum(sig, 1.0)
    off = np.sqrt(sig**2 - 1.0)
    P = np.block([[np.diag(sig), np.diag(off)], [np.diag(off), np.diag(sig)]])
    gb = lv.gv * (1.0 + ctx.backoff) + ctx.floor
    checked = 0
    for f in lmi_mod.LADDER:
        g = f * gb / gs
        Theta, Gam, Lam = lmi_mod._brl_data(lmi_mod._transform(sp, T), P, g)  # the data built at g
        assert np.array_equal(prep[0] - g * prep[1], Theta) and np.array_equal(prep[2], Gam)
        assert np.array_equal(prep[3], Lam)
        ref = lmi_mod._reconstruct_projected(sp, X, X, g)
        new = lmi_mod._reconstruct_projected(sp, X, X, g, prep)
        assert len(new) == len(ref) and all(a[0] == b[0] and np.array_equal(a[1], b[1]) for a, b in zip(ref, new))
        for res, Om in new:  # the residuals are those of the LMI built at g
            GOL = Gam @ Om @ Lam
            assert res == pytest.approx(np.linalg.eigvalsh(lmi_mod._sym(Theta + GOL + GOL.T)).max() / g, rel=1e-9)
            checked += 1
    assert checked >= 4
    ctx.prep.clear()
    first = [Om for Om, _s in lmi_mod._direct_candidates(ctx, sp, X, gb / gs, eliminated=False, key="p")]
    assert set(ctx.prep) == {"p"} and first
    again = [Om for Om, _s in lmi_mod._direct_candidates(ctx, sp, X, gb / gs, eliminated=False, key="p")]
    assert len(first) == len(again) and all(np.array_equal(a, b) for a, b in zip(first, again))
