"""Epigraph SQP for the exact-delay peak gain under root constraints (issue 10, seed wing).

Problem (the same as :func:`asedesign.tuning.barrier.tune_barrier`)::

    min_p  max_k ||G_k(p)||_peak      s.t.  c_ij(p) = Re lambda_ij(p) + delta_j <= 0

written in epigraph form with the **local peaks** of ``sigma_max G(j w)`` as separate
constraints::

    min_{p, t}  t   s.t.  sigma_max G_k(j w_l; p) <= t   (w_l the current local peak frequencies)
                          c_ij(p) <= 0

At a point where several peaks are equal (the usual end of BFGS on the max, see
``docs/tuning.md``) the max is nonsmooth, but each peak is smooth in ``p`` (a simple top
singular value at a stationary frequency), so the linearised constraints describe the
trade-off between the peaks and the root constraints exactly to first order.

Each outer iteration (a trust-region SQP, sequential linearised QP):

1. the peak frequencies are refreshed: local maxima of ``sigma_max`` on the default grid of
   :func:`~asedesign.tuning.delayed.default_grid`, those within ``peak_ratio`` of the largest,
   each refined by a bounded scalar search; gradients ``Re(u^H dG v)`` from the top singular
   pair (:func:`~asedesign.tuning.delayed.grid_gains`);
2. root values and gradients from the root sensitivities (the :class:`RootEvaluator`);
3. the QP, in scaled variables ``p = p_k + diag(s) z``::

       min  t + 0.5 z^T B z + rho sum v
       s.t. sigma_l + g_l^T S z <= t,   c_ij + J_ij^T S z <= -theta_j + v_ij,   v >= 0,
            ||z||_inf <= Delta

   (``theta_j = backoff x delta_j`` keeps the linearised roots slightly inside; the slack ``v``
   makes the QP always feasible), solved by Clarabel through :func:`asedesign.solvers.solve_cvxpy`;
   ``B`` is a damped-BFGS (Powell) approximation of the Hessian of the Lagrangian built from the
   QP multipliers;
4. the step is accepted if the exact merit ``phi = peak + rho sum max(0, c)`` decreases by at
   least ``eta`` times the predicted decrease, and -- once the iterate is feasible -- only if the
   trial point is feasible too (so every accepted iterate after the first feasible one is
   feasible); otherwise ``Delta`` is halved. Every trial point is recorded (phase ``"epigraph"``
   if accepted, ``"epigraph-rejected"`` otherwise) with its peak and feasibility.

Options on top of this scheme (all on by default where noted):

* ``interval_max``: stability on whole delay intervals as smooth rows, one per local maximum of
  ``Re lambda`` over the delay (:mod:`asedesign.tuning.interval`), the Lipschitz form of
  requirement (b) (``margin_min`` constrains ``tau_c`` instead, which is discontinuous where a
  root branch grazes the imaginary axis);
* second-order correction (``soc``, default on): a rejected trial step is re-solved once with the
  constraint values at the trial point before the radius shrinks (the phase of such a step is
  ``"epigraph-soc"``);
* flat bands (``band_ratio``, default 0.97): the grid frequencies within 3 % of the largest gain
  are peak rows too, so that a local maximum rising anywhere in a flat band is in the model.

It stops when ``Delta < min_radius``, the predicted decrease is below ``tol`` or after
``max_iter`` iterations (iteration-bounded: no wall-time cap decides the result). The returned
point is the best feasible iterate; the final QP's multipliers (``TuningResult.info.message``
and :class:`EpigraphResult`) show which peaks and roots are active.
"""
from __future__ import annotations

import logging
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from ..errors import InputError
from ..solvers import SolveInfo, SolverStatus, solve_cvxpy
from .delayed import default_grid, delayed_freqresp, delayed_hinf, grid_gains
from .interval import DelayIntervalPeaks
from .spectral import RootEvaluator, Scenario
from .tune import IterateRecord, TuningResult, _Margins, verify_design

__all__ = ["EpigraphResult", "local_peaks", "tune_epigraph"]

log = logging.getLogger(__name__)


def local_peaks(sys, roots=None, *, n_grid: int = 300, n_peaks: int = 6, peak_ratio: float = 0.6,
                xtol: float = 1e-9, band_ratio: float | None = None, n_band: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """Refined local maxima of ``sigma_max G(j w)`` within ``peak_ratio`` of the largest.

    With ``band_ratio`` the grid frequencies where ``sigma_max >= band_ratio x`` the largest
    (at most ``n_band`` of them, largest first) are returned too, after the refined maxima: where
    the gain is nearly flat over a band, a small change of the parameters raises a new local
    maximum anywhere in it, which a model built on the current maxima alone does not see.

    Returns
    -------
    omega : numpy.ndarray
        Peak frequencies [rad/s], largest peak first (``0`` if the gain is largest at ``w -> 0``).
    sigma : numpy.ndarray
        ``sigma_max`` there.
    """
    w = default_grid(sys, roots, n_grid=n_grid)
    s, _ = grid_gains(sys, w)
    idx = list(np.flatnonzero((s[1:-1] >= s[:-2]) & (s[1:-1] >= s[2:])) + 1)
    if s[0] >= s[1]:
        idx.append(0)
    idx = [i for i in idx if s[i] >= peak_ratio * s.max()]
    idx = sorted(idx, key=lambda i: -s[i])[:n_peaks]
    om, sg = [], []
    for i in idx:
        if i == 0:
            om.append(0.0)
            sg.append(float(s[0]))
            continue
        lo, hi = w[i - 1], (w[i + 1] if i + 1 < w.size else 1.5 * w[i])
        r = minimize_scalar(lambda x: -delayed_freqresp(sys, x)[0], bounds=(lo, hi), method="bounded",
                            options={"xatol": xtol * max(1.0, float(w[i]))})
        if -r.fun >= s[i]:
            om.append(float(r.x))
            sg.append(float(-r.fun))
        else:
            om.append(float(w[i]))
            sg.append(float(s[i]))
    order = np.argsort(-np.asarray(sg))
    om, sg = np.asarray(om)[order], np.asarray(sg)[order]
    if band_ratio is None:
        return om, sg
    smax = max(float(s.max()), float(sg.max()))
    band = [i for i in np.argsort(-s) if s[i] >= band_ratio * smax]
    band = [i for i in band if np.min(np.abs(om - w[i])) > 1e-6 * max(1.0, float(w[i]))][: int(n_band)]
    return np.concatenate([om, w[band]]), np.concatenate([sg, s[band]])


@dataclass(frozen=True, eq=False)
class EpigraphResult:
    """Last QP of :func:`tune_epigraph` (the evidence at the end point).

    Attributes
    ----------
    peak_omega : numpy.ndarray
        Local peak frequencies at the end point [rad/s].
    peak_sigma : numpy.ndarray
        ``sigma_max`` there.
    peak_multipliers : numpy.ndarray
        QP multipliers of the peak constraints (sum ~ 1 when the step is interior to the trust region).
    root_multipliers : numpy.ndarray
        QP multipliers of the root constraints, ``(S, m)`` [peak gain per 1/s].
    root_values : numpy.ndarray
        ``Re lambda + delta`` at the end point, ``(S, m)`` [1/s].
    radius : float
        Final trust-region radius (scaled).
    critical_delay_s : dict
        ``{scenario index: tau_c}`` of the ``margin_min`` scenarios at the end point [s].
    margin_multipliers : dict
        QP multipliers of the margin constraints.
    margin_jumps : dict
        ``{scenario index: tau}``: critical delays [s] of rejected trial points where ``tau_c`` fell
        far below its linearisation (a discontinuity: a root branch nearly tangent to the imaginary
        axis at ``tau``); :func:`~asedesign.tuning.wing.tune_wing` samples those delays as cuts.
    interval_peaks : dict
        ``{scenario index: IntervalPeaks}`` of the ``interval_max`` scenarios at the end point.
    """

    peak_omega: np.ndarray
    peak_sigma: np.ndarray
    peak_multipliers: np.ndarray
    root_multipliers: np.ndarray
    root_values: np.ndarray
    radius: float
    critical_delay_s: dict
    margin_multipliers: dict
    margin_jumps: dict
    interval_peaks: dict


def _qp(sig, G, c, J, theta, B, radius, rho):
    import cvxpy as cp

    n = G.shape[1]
    z, t = cp.Variable(n), cp.Variable()
    v = cp.Variable(c.size, nonneg=True)
    cons_pk = sig + G @ z <= t
    cons_rt = c + J @ z <= -theta + v
    prob = cp.Problem(cp.Minimize(t + 0.5 * cp.quad_form(z, cp.psd_wrap(B)) + rho * cp.sum(v)),
                      [cons_pk, cons_rt, cp.norm_inf(z) <= radius])
    info = solve_cvxpy(prob)
    if not info.ok or z.value is None:
        return None
    return (np.asarray(z.value, float), float(t.value), np.asarray(v.value, float),
            np.asarray(cons_pk.dual_value, float), np.asarray(cons_rt.dual_value, float))


def tune_epigraph(
    scenarios: Sequence[Scenario],
    p0,
    *,
    delta=0.0,
    m: int = 2,
    N=None,
    N_factor: float = 1.5,
    max_iter: int = 30,
    radius: float = 0.05,
    min_radius: float = 1e-4,
    max_radius: float = 0.5,
    rho: float = 10.0,
    backoff: float = 0.1,
    eta: float = 0.1,
    tol: float = 1e-6,
    n_grid: int = 300,
    n_peaks: int = 6,
    peak_ratio: float = 0.6,
    evaluator: RootEvaluator | None = None,
    polish: bool = False,
    margin_min: Mapping | None = None,
    margin_watch: float = 1.2,
    margin_every: int = 10,
    margin_backoff: float = 2e-3,
    restarts: int = 2,
    interval_max: Mapping | None = None,
    interval_delta: float = 0.005,
    interval_grid: int = 21,
    soc: bool = True,
    band_ratio: float | None = 0.97,
) -> tuple[TuningResult, EpigraphResult]:
    """Trust-region SQP on the epigraph of the local peaks (see the module docstring).

    Parameters
    ----------
    scenarios : sequence of Scenario
        Closed loops; those with ``performance=True`` give the peak constraints (at least one).
    p0 : array_like
        Start parameters (need not be feasible: the merit's penalty ``rho`` drives feasibility).
    delta : float or sequence of float
        Required decay rate per scenario [1/s].
    m : int
        Rightmost distinct roots constrained per scenario.
    N, N_factor, evaluator, polish
        As in :func:`~asedesign.tuning.barrier.tune_barrier`.
    max_iter : int
        Outer (QP) iterations.
    radius, min_radius, max_radius : float
        Trust-region radius in scaled variables ``z = (p - p_k) / s``, ``s = |p0| + 1e-3 max |p0|``
        (initial, stop, largest).
    rho : float
        Penalty of the merit and of the QP slacks [peak gain per 1/s].
    backoff : float
        Linearised root constraints ask for ``c <= -backoff delta`` (interval rows: ``-backoff interval_delta``).
    eta : float
        Acceptance: actual merit decrease ``>= eta x`` predicted.
    tol : float
        Stop when the predicted decrease is below this.
    n_grid, n_peaks, peak_ratio, band_ratio
        Peak search (:func:`local_peaks`): the refined local maxima and the grid frequencies within
        ``band_ratio`` of the largest gain (``None``: the maxima only) are the peak rows of the QP.
    margin_min : mapping, optional
        ``{scenario index: tau_req [s]}``: constraints ``1 - tau_c(p) / tau_req <= 0`` on the first
        critical delay of those (single-delay) scenarios' loops (crossing method,
        :func:`asedesign.delay.critical_delays`; gradient ``d tau_c/dp = -Re(dlambda/dp) / Re(dlambda/dtau)``
        at the crossing root). Only the *watched* margins (``tau_c < margin_watch x tau_req`` at the
        last full check) are recomputed at every trial point; all are recomputed every
        ``margin_every`` accepted steps and at the end (the others keep their last value, zero gradient).
    restarts : int
        When the radius falls below ``min_radius``, restart up to this many times with the initial
        radius and ``B = 1e-2 I`` (the curvature model may be what stalls at a kink).
    margin_backoff : float
        Linearised margin constraints ask for ``1 - tau_c / tau_req <= -margin_backoff``.
    interval_max : mapping, optional
        ``{scenario index: tau_hi [s]}``: stability on the whole delay interval ``[0, tau_hi]`` of
        those (single-delay) scenarios' loops as the Lipschitz constraints
        ``max_{tau <= tau_hi} Re lambda(p, tau) <= -interval_delta``, one row per local maximum
        over the delay (:class:`~asedesign.tuning.interval.DelayIntervalPeaks`; the smooth
        alternative to ``margin_min``, whose ``tau_c(p)`` jumps where a branch is nearly tangent
        to the imaginary axis).
    interval_delta : float
        Decay rate required on the delay intervals [1/s].
    interval_grid : int
        Delay grid points of each interval.
    soc : bool
        Second-order correction: when a trial step is rejected (infeasible or too little merit
        decrease), re-solve the QP once with the constraint values at the trial point
        (``c(x_trial) - J z`` in place of ``c(x)``) and try that step before shrinking the radius.

    Returns
    -------
    (TuningResult, EpigraphResult)
    """
    t0 = time.perf_counter()
    S = len(scenarios)
    dl = np.broadcast_to(np.asarray(delta, dtype=float), (S,)).copy() if np.ndim(delta) == 0 else np.asarray(delta, float)
    if dl.shape != (S,) or np.any(dl < 0) or not np.all(np.isfinite(dl)):
        raise InputError("delta", delta, f"must be one finite value >= 0 or one per scenario ({S})")
    perf = [j for j, sc in enumerate(scenarios) if sc.performance]
    if not perf:
        raise InputError("scenarios", S, "need at least one performance scenario for the peak objective")
    if not max_iter >= 1:
        raise InputError("max_iter", max_iter, "must be >= 1")
    p = np.array(p0, dtype=float).ravel()
    scale = np.abs(p) + 1e-3 * max(1.0, float(np.max(np.abs(p))))
    ev = evaluator or RootEvaluator(scenarios, m=m, N=N, polish=polish)
    if evaluator is None and N is None:
        ev.calibrate_N(p, factor=N_factor)
    drows = np.repeat(dl, ev.m)
    nr = drows.size
    mm = {int(j): float(t) for j, t in (margin_min or {}).items()}
    for j, t in mm.items():
        if not (0 <= j < S) or not t > 0:
            raise InputError("margin_min", {j: t}, f"keys must be scenario indices < {S}, values > 0 [s]")
    mkeys = sorted(mm)
    mfun = {j: _Margins(ev, [j], 3.0 * mm[j]) for j in mkeys}
    mstate = {"val": np.zeros(len(mkeys)), "watch": set(mkeys)}
    ikeys = sorted(int(j) for j in (interval_max or {}))
    for j in ikeys:
        if not (0 <= j < S) or not float(interval_max[j]) > 0:
            raise InputError("interval_max", {j: interval_max[j]}, f"keys must be scenario indices < {S}, values > 0 [s]")
    if not interval_delta >= 0:
        raise InputError("interval_delta", interval_delta, "must be >= 0 [1/s]")
    ifun = {j: DelayIntervalPeaks(scenarios[j], float(interval_max[j]), n_tau=interval_grid) for j in ikeys}
    ni = sum(2 * f.n_peaks for f in ifun.values())
    theta = np.concatenate([backoff * drows, np.full(ni, backoff * interval_delta), np.full(len(mkeys), margin_backoff)])
    nri = nr + ni  # root rows, interval rows, then margin rows

    def margin_rows(x, full):
        val = mstate["val"].copy()
        jac_m = np.zeros((len(mkeys), x.size))
        for q, j in enumerate(mkeys):
            if full or j in mstate["watch"]:
                tcv, g = mfun[j](x)
                val[q] = 1.0 - float(tcv[0]) / mm[j]
                jac_m[q] = -g[0] / mm[j]
        if full:
            mstate["val"] = val
            mstate["watch"] = {j for q, j in enumerate(mkeys) if 1.0 - val[q] < margin_watch}
        return val, jac_m

    icache: dict = {}  # recent points' interval maxima (the BFGS update needs the old point's)

    def interval_rows(x, previous=None):
        if not ikeys:
            return np.zeros(0), np.zeros((0, x.size)), {}
        key = x.tobytes()
        pk = icache.pop(key, None) or {j: ifun[j](x) for j in ikeys}
        icache[key] = pk  # most recent last
        while len(icache) > 4:
            icache.pop(next(iter(icache)))
        cv = np.concatenate([pk[j].values + interval_delta for j in ikeys])
        if previous is None:
            return cv, np.vstack([pk[j].jacobian for j in ikeys]), pk
        return cv, np.vstack([ifun[j].at(x, previous[j]) for j in ikeys]), pk

    def point(x, need_grad=True, full=False):
        vals, jac = ev.values_and_jacobian(x)
        c = vals + drows
        if ikeys:
            ci, ji, _ = interval_rows(x)
            c, jac = np.concatenate([c, ci]), np.vstack([jac, ji])
        if mkeys:
            cm, jm = margin_rows(x, full)
            c, jac = np.concatenate([c, cm]), np.vstack([jac, jm])
        om_all, sg_all, G_all, own = [], [], [], []
        for j in perf:
            if np.max(vals[j * ev.m:(j + 1) * ev.m]) >= 0:
                return c, jac, np.inf, None, None, None, None
            sysj = ev.systems(x)[j]
            om, sg = local_peaks(sysj, ev._evaluate(x, False).all_roots[j], n_grid=n_grid, n_peaks=n_peaks,
                                 peak_ratio=peak_ratio, band_ratio=band_ratio)
            om_all.append(om)
            sg_all.append(sg)
            own.append(np.full(om.size, j))
            if need_grad:
                G_all.append(grid_gains(sysj, om, scenarios[j].derivatives(x))[1])
        om, sg = np.concatenate(om_all), np.concatenate(sg_all)
        G = np.vstack(G_all) if need_grad else None
        return c, jac, float(sg.max()), om, sg, G, np.concatenate(own)

    def peak_grads_at(x, om, own):
        # gradients of sigma_max at fixed frequencies (the previous peaks) at a new point
        G = np.empty((om.size, x.size))
        for j in perf:
            sel = own == j
            if np.any(sel):
                G[sel] = grid_gains(ev.systems(x)[j], om[sel], scenarios[j].derivatives(x))[1]
        return G

    def merit(peak, c):
        return peak + rho * float(np.sum(np.maximum(c, 0.0)))

    records: list[IterateRecord] = []
    c, jac, peak, om, sg, G, own = point(p, full=True)
    if not np.isfinite(peak):
        raise InputError("p0", "performance loop unstable", "the epigraph SQP needs a stable performance scenario at the start")
    records.append(IterateRecord("epigraph", 0, peak, float(np.max(c[:nr] - drows)), bool(np.all(c <= 0))))
    feas = bool(np.all(c <= 0))
    best = (peak, p.copy()) if feas else None
    Bm = np.eye(p.size) * 1e-2
    Delta = float(radius)
    status, raw = SolverStatus.MAX_ITERATIONS, "max_iter"
    duals = (np.zeros(sg.size), np.zeros(c.size))
    n_acc = n_restart = n_soc = 0
    jumps: dict = {}
    for k in range(1, int(max_iter) + 1):
        Gs, Js = G * scale, jac * scale
        q = _qp(sg, Gs, c, Js, theta, Bm, Delta, rho)
        if q is None:
            status, raw = SolverStatus.NUMERICAL_ERROR, "qp_failed"
            break
        z, tq, v, mu_pk, mu_rt = q
        duals = (mu_pk, mu_rt)
        phi = merit(peak, c)
        pred = phi - (tq + rho * float(np.sum(v)))
        if pred < tol:
            status, raw = SolverStatus.OPTIMAL, "converged"
            break
        x = p + scale * z
        c2, jac2, peak2, om2, sg2, G2, own2 = point(x)
        feas2 = bool(np.all(c2 <= 0))
        ok = np.isfinite(peak2) and (feas2 or not feas) and phi - merit(peak2, c2) >= eta * pred
        why = ("" if ok else ":unstable" if not np.isfinite(peak2) else ":infeasible" if (feas and not feas2)
               else ":merit")
        if why == ":infeasible" and mkeys:
            # a margin row far above its linear prediction: tau_c(p) jumped (a root branch tangent to
            # the imaginary axis below tau_req); the caller may sample that delay as a root constraint
            lin = c[nri:] + (jac[nri:] * scale) @ z
            for q, j in enumerate(mkeys):
                if c2[nri + q] > 0 and c2[nri + q] - lin[q] > 0.02:
                    jumps[j] = mm[j] * (1.0 - float(c2[nri + q]))
        if not ok and log.isEnabledFor(logging.DEBUG):
            log.debug("epigraph %d rejected%s: pred %.3g, actual %.3g (peak %.6g -> %.6g, model t %.6g), "
                      "max c %.3g -> %.3g (model %.3g)", k, why, pred, phi - merit(peak2, c2), peak, peak2, tq,
                      float(np.max(c)), float(np.max(c2)), float(np.max(c + Js @ z)))
        records.append(IterateRecord("epigraph" if ok else "epigraph-rejected" + why, k, peak2,
                                     float(np.max(c2[:nr] - drows)), feas2))
        if not ok and soc and why in (":infeasible", ":merit"):
            # second-order correction: the constraint curvature along z (interval maxima, roots) is
            # what the linearisation missed; re-solve with the rows' values at the trial point
            q2 = _qp(sg, Gs, c2 - Js @ z, Js, theta, Bm, Delta, rho)
            if q2 is not None:
                xs = p + scale * q2[0]
                t2 = point(xs)
                fs = bool(np.all(t2[0] <= 0))
                if np.isfinite(t2[2]) and (fs or not feas) and phi - merit(t2[2], t2[0]) >= eta * pred:
                    z, x, ok, why = q2[0], xs, True, ""
                    c2, jac2, peak2, om2, sg2, G2, own2 = t2
                    feas2 = fs
                    n_soc += 1
                records.append(IterateRecord("epigraph-soc" if ok else "epigraph-soc-rejected", k, t2[2],
                                             float(np.max(t2[0][:nr] - drows)), fs))
        at_edge = np.max(np.abs(z)) >= 0.99 * Delta
        if ok:
            # damped BFGS on the Lagrangian (scaled variables), multipliers of this QP
            gl_old = mu_pk @ Gs + mu_rt @ Js
            jac_new = jac2
            if ikeys:  # interval rows at the old maxima's delays (same active set as the QP)
                ji_old = interval_rows(x, interval_rows(p)[2])[1]
                jac_new = np.vstack([jac2[:nr], ji_old, jac2[nri:]])
            gl_new = mu_pk @ (peak_grads_at(x, om, own) * scale) + mu_rt @ (jac_new * scale)
            sv, yv = z, gl_new - gl_old
            Bs = Bm @ sv
            sBs = float(sv @ Bs)
            if sBs > 0:
                sy = float(sv @ yv)
                th = 1.0 if sy >= 0.2 * sBs else 0.8 * sBs / (sBs - sy)
                r = th * yv + (1 - th) * Bs
                Bm = Bm - np.outer(Bs, Bs) / sBs + np.outer(r, r) / float(sv @ r)
                Bm = 0.5 * (Bm + Bm.T)
            ratio = (phi - merit(peak2, c2)) / pred
            p, c, jac, peak, om, sg, G, own, feas = x, c2, jac2, peak2, om2, sg2, G2, own2, feas2
            n_acc += 1
            if mkeys and n_acc % max(1, int(margin_every)) == 0:  # full margin check, refresh the watch list
                c = point(p, need_grad=False, full=True)[0]
                feas = bool(np.all(c <= 0))
            if feas and (best is None or peak < best[0]):
                best = (peak, p.copy())
            if ratio > 0.75 and at_edge:
                Delta = min(2 * Delta, max_radius)
        else:
            Delta *= 0.5
            if Delta < min_radius and n_restart < int(restarts):
                # restart: forget the curvature model (it may be what stalls at a kink)
                n_restart += 1
                Bm, Delta = np.eye(p.size) * 1e-2, float(radius)
            elif Delta < min_radius:
                status, raw = SolverStatus.OPTIMAL_INACCURATE, "radius"
                break
        log.debug("epigraph %d: peak %.5g, max c %.3g, Delta %.3g, %s (trial: worst row %d, %.3g)", k, peak, np.max(c),
                  Delta, records[-1].phase, int(np.argmax(c2)), float(np.max(c2)))
    if best is not None:
        p = best[1]
    c, jac, peak, om, sg, _, _ = point(p, need_grad=False, full=True)
    feasible = bool(np.all(c <= 0))
    vals = (c[:nr] - drows).reshape(S, ev.m)
    hv = np.full(S, np.nan)
    for j in perf:
        hv[j] = delayed_hinf(ev.systems(p)[j], roots=ev._evaluate(p, False).all_roots[j], n_grid=n_grid, n_peaks=8).value
    if not feasible:
        status, raw = SolverStatus.INFEASIBLE, "infeasible"
    msg = (f"epigraph SQP: {raw} after {len(records) - 1} trial steps ({n_acc} accepted, {n_soc} by second-order "
           f"correction, {n_restart} restarts), "
           f"radius {Delta:.3g}, "
           f"{om.size} peaks, active peak multipliers {np.round(duals[0], 3).tolist()}")
    info = SolveInfo("epigraph-sqp", status, raw, len(records) - 1, time.perf_counter() - t0, msg)
    ver = verify_design(scenarios, p, delta=dl, N=[max(2 * int(n), 24) for n in ev.N])
    if feasible and not ver.passed and info.ok:
        info = SolveInfo(info.solver, SolverStatus.CERTIFICATE_FAILED, raw, info.iterations, info.solve_s,
                         f"verification at finer N failed: abscissa {ver.abscissa}")
    res = TuningResult(p, float(np.nanmax(hv)), vals.max(axis=1), hv, feasible, tuple(records), info, None, ver,
                       list(ev.N), ev.n_evals, time.perf_counter() - t0)
    ep = EpigraphResult(om, sg, duals[0], duals[1][:nr].reshape(S, ev.m), vals + dl[:, None], Delta,
                        {j: mm[j] * (1.0 - c[nri + q]) for q, j in enumerate(mkeys)},
                        {j: float(duals[1][nri + q]) for q, j in enumerate(mkeys)}, dict(jumps),
                        {j: ifun[j](p) for j in ikeys})
    return res, ep
