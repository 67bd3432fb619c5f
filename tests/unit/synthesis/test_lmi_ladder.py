"""LMI synthesis, issue 17 (session 9): the raised-level closed-form ladder that replaces the
reconstruction SDP on singular plants, its screening (only well-conditioned candidates are certified),
and the batched computations (elimination gains, frequency sweeps) checked against the loops they
replace."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from asedesign.lti import freqresp_sigma_max
from asedesign.synthesis import hinf_lmi, load_compleib
from asedesign.synthesis import lmi as lmi_mod


def _plant(refdir, name):
    return load_compleib(refdir / "compleib" / f"{name}.mat")


def test_ladder_reconstructs_pas_without_a_controller_sdp(refdir):
    """PAS (D12 = D21 = 0): every candidate at gamma_b is unstable or far too fast; built at a raised
    level and certified against gamma_b itself, a conditioned one certifies (2026-12-22: before, the
    controller SDP; 4 SDPs, closed loop 11.159). No SDP beyond the gamma levels, the bound reported is
    gamma_b, the controller within the speed limit."""
    pl = _plant(refdir, "PAS")
    r = hinf_lmi(pl.sys, pl.nmeas, pl.ncon)
    assert r.ok and r.source.startswith("ladder")
    assert r.n_solves == r.n_gamma_solves  # no reconstruction SDP
    gb = r.gamma_lmi * (1 + 3e-3) + 1e-6
    assert r.gamma == pytest.approx(gb, rel=1e-9)  # certified against gamma_b, not the raised level
    assert r.closed_loop_hinf <= r.gamma * (1 + lmi_mod.CERT_RTOL)
    assert r.gamma_opt <= r.closed_loop_hinf <= 11.159
    parts = lmi_mod._partition(pl.sys, pl.nmeas, pl.ncon)
    sp = lmi_mod._prepare(*parts[:8], balance=True)
    assert np.max(np.abs(np.linalg.eigvals(np.asarray(r.controller.A)))) <= lmi_mod.DIRECT_SPEED * sp.omega0


def _ctx(refdir, name, **kw):
    pl = _plant(refdir, name)
    parts = lmi_mod._partition(pl.sys, pl.nmeas, pl.ncon)
    full = lmi_mod._parts_to_ss(parts)
    sp = lmi_mod._prepare(*parts[:8], balance=True)
    lqg, om = lmi_mod._lqg_bound(sp, full, parts[8], pl.nmeas, pl.ncon)
    args = dict(slow_limit=-1e-9, fast_limit=1e12)
    args.update(kw)
    ctx = lmi_mod._Ctx(full, parts[8], pl.nmeas, pl.ncon, 1.0, "CLARABEL", {}, 3e-3, 1e-6, 1e-9, 0.1, **args)
    return pl, sp, lqg, om, ctx


def test_screened_candidate_counts_nowhere(refdir):
    """A screened candidate that the conditioning filter would refuse is dropped before its norm: no
    candidate, no reserve, no refused norm (so gamma_opt cannot move through it). One it accepts is
    certified exactly as without the screen."""
    _pl, sp, lqg, om, ctx = _ctx(refdir, "DIS5", fast_limit=0.0)  # every controller "too fast"
    assert lmi_mod._certify(ctx, om, sp, lqg, 1.0, 0.0, "ladder", screen=True) is None
    assert ctx.reserve is None and ctx.refused_cl == np.inf
    _pl, sp, lqg, om, ctx = _ctx(refdir, "DIS5")
    c = lmi_mod._certify(ctx, om, sp, lqg, 1.0, 0.0, "ladder", screen=True)
    plain = lmi_mod._certify(ctx, om, sp, lqg, 1.0, 0.0, "ladder")
    assert c.ok and c.cl == plain.cl


def test_screen_closed_loop_matrix_matches_the_lft():
    """The screen's closed-loop state matrix (D22 != 0 included) has the eigenvalues of the LFT's:
    the screen passes exactly when the LFT's max Re pole is below the slow limit."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        n, nk, nw, nz, nu, ny = 4, 3, 2, 2, 2, 3
        A = rng.standard_normal((n, n)) - 2 * np.eye(n)
        B = rng.standard_normal((n, nw + nu))
        C = rng.standard_normal((nz + ny, n))
        D = 0.3 * rng.standard_normal((nz + ny, nw + nu))
        K = (rng.standard_normal((nk, nk)) - 3 * np.eye(nk), rng.standard_normal((nk, ny)),
             rng.standard_normal((nu, nk)), 0.2 * rng.standard_normal((nu, ny)))
        full = (A, B, C, D)
        mx = np.max(np.linalg.eigvals(lmi_mod.closed_loop(full, K, ny, nu)[0]).real)
        for shift, expected in ((1e-6, True), (-1e-6, False)):
            ctx = lmi_mod._Ctx(full, D[nz:, nw:], ny, nu, 1.0, "CLARABEL", {}, 3e-3, 1e-6, 1e-9, 0.1,
                               slow_limit=mx + shift * max(1.0, abs(mx)), fast_limit=1e12)
            assert lmi_mod._screened(ctx, K) is expected


def _loewner_loop(Phi0, G, H):
    """The elimination gain as first written: one shift at a time."""
    m = G.shape[1]
    hs = float(np.linalg.norm(H, 2)) if H.size else 0.0
    gs = float(np.linalg.norm(G, 2)) if G.size else 0.0
    ref = max(hs, gs**2 / max(float(np.linalg.norm(Phi0, 2)), 1e-300), 1e-300)
    cands = []
    for e in np.r_[np.logspace(-16, 2, 19) * ref, 0.0]:
        try:
            Mi = np.linalg.pinv(H) if e == 0.0 else np.linalg.inv(H + e * np.eye(m))
        except np.linalg.LinAlgError:
            continue
        K = -Mi @ G.T
        if not np.all(np.isfinite(K)):
            continue
        cands.append((float(np.linalg.eigvalsh(lmi_mod._sym(Phi0 + G @ K + K.T @ G.T + K.T @ H @ K)).max()), e, K))
    lmin = min(c[0] for c in cands)
    if lmin < 0:
        lam, _e, K = max((c for c in cands if c[0] <= 0.5 * lmin), key=lambda c: c[1])
    else:
        lam, _e, K = min(cands, key=lambda c: c[0])
    return lam, K


@pytest.mark.parametrize("seed", range(8))
def test_batched_loewner_min_equals_the_loop(seed):
    """Bitwise the same gain and eigenvalue as the per-shift loop (regular, singular and zero H)."""
    rng = np.random.default_rng(seed)
    for k in range(60):
        r, m = int(rng.integers(1, 20)), int(rng.integers(1, 5))
        G = rng.standard_normal((r, m)) * 10 ** rng.uniform(-3, 3)
        W = rng.standard_normal((m, m if k % 3 else max(m - 1, 0)))
        H = W @ W.T if k % 7 else np.zeros((m, m))
        P = rng.standard_normal((r, r))
        Phi0 = 0.5 * (P + P.T) - rng.uniform(0, 5) * np.eye(r)
        lam, K = lmi_mod._loewner_min(Phi0, G, H)
        lam0, K0 = _loewner_loop(Phi0, G, H)
        assert lam == lam0 and np.array_equal(K, K0)


def _sigma_loop(A, B, C, D, omega):
    H, Q = sla.hessenberg(A, calc_q=True)
    Bt, Ct, eye = Q.T @ B, C @ Q, np.eye(A.shape[0])
    return np.array([np.linalg.norm(Ct @ np.linalg.solve(1j * w * eye - H, Bt) + D, 2) for w in omega])


@pytest.mark.parametrize("n, m, p, nw", [(1, 1, 1, 1), (5, 2, 3, 7), (12, 3, 2, 300), (20, 1, 4, 600)])
def test_batched_freqresp_equals_the_loop(n, m, p, nw):
    """The batched sweep of lti.freqresp_sigma_max equals the per-frequency loop bitwise (more than one
    batch of 256 included)."""
    rng = np.random.default_rng(n + nw)
    A, B, C, D = (rng.standard_normal(s) for s in ((n, n), (n, m), (p, n), (p, m)))
    omega = np.r_[0.0, np.logspace(-3, 3, nw)]
    np.testing.assert_array_equal(freqresp_sigma_max(A, B, C, D, omega), _sigma_loop(A, B, C, D, omega))


def _fake(cl, source):
    return lmi_mod._Cand(True, cl, cl, np.array([-1.0 + 0j]), (np.zeros((1, 1)),) * 4, 0.0, 1.0, source)


@pytest.mark.parametrize("lower_cl, scg_ok, expected", [(1.01, True, "backoff-scg"), (1.001, True, "direct"),
                                                        (1.01, False, "direct")])
def test_closed_forms_then_one_sdp_lower_levels_kept_above_the_bound(refdir, monkeypatch, lower_cl, scg_ok, expected):
    """Order of the fallbacks: every closed form (the less extreme levels included) before any SDP, then
    the change-of-variables SDP; the controller and projected SDPs only if that fails with nothing
    certified. A less extreme level's controller above the top level's gamma_b is kept while the SDP is
    tried, the better delivered (ROC10, 2026-12-22); one within that bound is delivered at once (ROC5)."""
    _pl, sp, _lqg, _om, ctx = _ctx(refdir, "DIS5")
    n = sp.A.shape[0]
    lv = lambda g: lmi_mod._Level(sp, g, g, np.eye(n), np.eye(n), np.eye(n), np.ones(n), 0.0, 1.0, None)  # noqa: E731
    lower, top = lv(2.0), lv(1.0)  # top level: gamma_b = 1.003
    calls = []

    def direct(c, level, conditioned=True):
        calls.append("direct")
        return _fake(lower_cl, "direct") if level is lower else None

    def scg(c, level):
        calls.append("scg")
        return _fake(1.002, "backoff-scg") if scg_ok else None

    def no_sdp(c, level):
        raise AssertionError("a second reconstruction SDP was tried")

    monkeypatch.setattr(lmi_mod, "_direct", direct)
    monkeypatch.setattr(lmi_mod, "_direct_ladder", lambda c, level: None)
    monkeypatch.setattr(lmi_mod, "_direct_interior", lambda c, level: None)
    monkeypatch.setattr(lmi_mod, "_backoff_scg", scg)
    for name in ("_omega_sdp", "_backoff_projected"):
        monkeypatch.setattr(lmi_mod, name, no_sdp)
    best = lmi_mod._reconstruct(ctx, [lower, top], direct=True, fast=True)
    assert best.ok and best.source == expected
    assert calls[:2] == ["direct", "direct"]  # both levels' closed forms before the SDP
    assert ("scg" in calls) == (lower_cl > 1.003)
