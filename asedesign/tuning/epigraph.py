"""Epigraph SQP for the exact-delay peak gain under root constraints (the tuning engine).

Problem::

    min_p  max_k ||G_k(p)||_peak      s.t.  c_ij(p) = Re lambda_ij(p) + delta_j <= 0

written in epigraph form with the **local peaks** of ``sigma_max G(j w)`` as separate
constraints::

    min_{p, t}  t   s.t.  sigma_max G_k(j w_l; p) <= t   (w_l the current local peak frequencies)
                          c_ij(p) <= 0

At a point where several peaks are equal the max is nonsmooth, but each peak is smooth in
``p`` (a simple top singular value at a stationary frequency), so the linearised constraints
describe the trade-off between the peaks and the root constraints exactly to first order.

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
   makes the QP always feasible), solved by Clarabel (the data cvxpy would build, :func:`_qp_data`);
   ``B`` is a damped-BFGS (Powell) approximation of the Hessian of the Lagrangian built from the
   QP multipliers;
4. the step is accepted if the exact merit ``phi = peak + rho sum max(0, c)`` decreases by at
   least ``eta`` times the predicted decrease, and -- once the iterate is feasible -- only if the
   trial point is feasible too (so every accepted iterate after the first feasible one is
   feasible); otherwise ``Delta`` is halved. Every trial point is recorded (phase ``"epigraph"``
   if accepted, ``"epigraph-rejected"`` otherwise) with its peak and feasibility.

On top of this scheme:

* ``interval_max``: stability on whole delay intervals as smooth rows, one per local maximum of
  ``Re lambda`` over the delay (:mod:`asedesign.tuning.interval`), requirement (b);
* second-order correction (``soc``): a rejected trial step is re-solved once with the constraint
  values at the trial point before the radius shrinks (phase ``"epigraph-soc"``);
* flat bands (``band_ratio``): the grid frequencies within 3 % of the largest gain are peak rows
  too, so that a local maximum rising anywhere in a flat band is in the model.

It stops when ``Delta < min_radius`` (after ``restarts`` curvature resets), the predicted
decrease is below ``tol`` or after ``max_iter`` iterations (iteration-bounded: no wall-time cap
decides the result). The returned point is the best feasible iterate; the final QP's
multipliers (:class:`~asedesign.tuning.result.EpigraphResult`) show which peaks and roots are active.
"""
from __future__ import annotations

import logging
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from ..errors import InputError
from ..solvers import SolveInfo, SolverStatus, solve_clarabel
from .delayed import default_grid, delayed_freqresp, delayed_hinf, grid_gains
from .interval import DelayIntervalPeaks
from .result import EpigraphResult, IterateRecord, TuningResult, verify_design
from .spectral import RootEvaluator, Scenario

__all__ = ["EpigraphOptions", "local_peaks", "tune_epigraph"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class EpigraphOptions:
    """Settings of :func:`tune_epigraph` (defaults: the seed-wing tuning of the pipeline).

    Attributes
    ----------
    m : int
        Rightmost distinct roots constrained per scenario.
    N : int or tuple of int, optional
        Collocation degree per scenario (default: the delay module's automatic rule at the start
        times ``N_factor``).
    N_factor : float
        Safety factor on the automatic ``N``.
    polish : bool
        Newton-polish the collocation estimates inside the optimiser (the verification always does).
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
    restarts : int
        When the radius falls below ``min_radius``, restart up to this many times with the initial
        radius and ``B = 1e-2 I`` (the curvature model may be what stalls at a kink).
    interval_delta : float
        Decay rate required on the delay intervals of ``interval_max`` [1/s].
    interval_grid : int
        Delay grid points of each interval.
    soc : bool
        Second-order correction of rejected steps.
    """

    m: int = 2
    N: int | tuple | None = None
    N_factor: float = 1.5
    polish: bool = False
    max_iter: int = 30
    radius: float = 0.05
    min_radius: float = 1e-4
    max_radius: float = 0.5
    rho: float = 10.0
    backoff: float = 0.1
    eta: float = 0.1
    tol: float = 1e-6
    n_grid: int = 300
    n_peaks: int = 6
    peak_ratio: float = 0.6
    band_ratio: float | None = 0.97
    restarts: int = 2
    interval_delta: float = 0.005
    interval_grid: int = 21
    soc: bool = True

    def __post_init__(self):
        if not int(self.max_iter) >= 1:
            raise InputError("max_iter", self.max_iter, "must be >= 1")
        if not self.interval_delta >= 0:
            raise InputError("interval_delta", self.interval_delta, "must be >= 0 [1/s]")
        if int(self.m) < 1:
            raise InputError("m", self.m, "must be >= 1")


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


def _qp_data(sig, G, c, J, theta, B, radius, rho):
    """Clarabel data ``(P, q, A, b)`` of the step QP, exactly as cvxpy builds them for the problem

    ``min t + 0.5 z^T B z + rho sum v  s.t.  sig + G z <= t,  c + J z <= -theta + v,  v >= 0,
    ||z||_inf <= radius`` (variables ``x = [t, z, v, s]``, ``s`` the bound of ``|z|``; rows: ``v >= 0``,
    the peak rows, the root rows, ``z <= s``, ``-z <= s``, ``s <= radius``; all in the nonnegative cone
    of ``A x + slack = b``; explicit zeros dropped, ``P`` the upper triangle), so that the solver sees the
    same numbers as through :func:`asedesign.solvers.solve_cvxpy` without the modelling layer's
    canonicalisation on every step.
    """
    import scipy.sparse as sp

    npk, n = G.shape
    nc = c.size
    iz, iv, i_s = 1, 1 + n, 1 + n + nc
    r_pk, r_rt = nc, nc + npk
    r_up, r_lo, r_rad = r_rt + nc, r_rt + nc + n, r_rt + nc + 2 * n
    ar_pk, ar_rt, ar_n = np.arange(npk), np.arange(nc), np.arange(n)
    rows = [r_pk + ar_pk]
    cols = [np.zeros(npk, int)]
    vals = [np.full(npk, -1.0)]
    for j in range(n):  # z_j: the peak gradients, the root gradients, +-1 of |z_j| <= s
        rows += [r_pk + ar_pk, r_rt + ar_rt, np.array([r_up + j, r_lo + j])]
        cols += [np.full(npk + nc + 2, iz + j)]
        vals += [G[:, j], J[:, j], np.array([1.0, -1.0])]
    rows += [np.column_stack([ar_rt, r_rt + ar_rt]).ravel(), r_up + ar_n, r_lo + ar_n, np.array([r_rad])]
    cols += [np.repeat(iv + ar_rt, 2), np.full(2 * n + 1, i_s)]
    vals += [np.full(2 * nc, -1.0), np.full(2 * n, -1.0), np.array([1.0])]
    m, nx = r_rad + 1, i_s + 1
    A = sp.csc_array((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(m, nx))
    A.eliminate_zeros()
    Bt = sp.triu(sp.csc_array(B), format="coo")
    P = sp.csc_array((Bt.data, (Bt.row + iz, Bt.col + iz)), shape=(nx, nx))
    P.eliminate_zeros()
    b = np.concatenate([np.zeros(nc), -sig, -(c + theta), np.zeros(2 * n), [radius]])
    q = np.concatenate([[1.0], np.zeros(n), np.full(nc, rho), [0.0]])
    return P, q, A, b


def _qp(sig, G, c, J, theta, B, radius, rho):
    """The step QP (module docstring, step 3) by Clarabel with its default settings: ``(z, t, v, peak
    multipliers, root multipliers)`` as cvxpy returns them (``v`` projected on ``v >= 0``), ``None``
    unless solved (``Solved`` or ``AlmostSolved``)."""
    import clarabel

    npk, n = G.shape
    nc = c.size
    P, q, A, b = _qp_data(sig, G, c, J, theta, B, radius, rho)
    sol = solve_clarabel(P, q, A, b, [clarabel.NonnegativeConeT(b.size)])
    if not sol.info.ok or sol.x is None or sol.z is None:
        return None
    x, y = sol.x, sol.z
    return (x[1:1 + n].copy(), float(x[0]), np.maximum(x[1 + n:1 + n + nc], 0.0),
            y[nc:nc + npk].copy(), y[nc + npk:nc + npk + nc].copy())


@dataclass
class _Point:
    """Constraint rows, peak and peak rows at one parameter point."""

    c: np.ndarray
    jac: np.ndarray
    peak: float
    om: np.ndarray | None
    sg: np.ndarray | None
    G: np.ndarray | None
    own: np.ndarray | None

    @property
    def feasible(self) -> bool:
        return bool(np.all(self.c <= 0))


class _Problem:
    """The scenarios' rows (roots, delay intervals, peaks) of the epigraph SQP, evaluated per point."""

    def __init__(self, scenarios, dl, ev: RootEvaluator, interval_max, opts: EpigraphOptions):
        self.scenarios, self.ev, self.opts = scenarios, ev, opts
        self.perf = [j for j, sc in enumerate(scenarios) if sc.performance]
        self.drows = np.repeat(dl, ev.m)
        self.nr = self.drows.size
        self.ikeys = sorted(int(j) for j in (interval_max or {}))
        self.ifun = {j: DelayIntervalPeaks(scenarios[j], float(interval_max[j]), n_tau=opts.interval_grid)
                     for j in self.ikeys}
        ni = sum(2 * f.n_peaks for f in self.ifun.values())
        self.theta = np.concatenate([opts.backoff * self.drows, np.full(ni, opts.backoff * opts.interval_delta)])
        self.icache: dict = {}  # recent points' interval maxima (the BFGS update needs the old point's)

    def interval_rows(self, x, previous=None):
        if not self.ikeys:
            return np.zeros(0), np.zeros((0, x.size)), {}
        key = x.tobytes()
        pk = self.icache.pop(key, None) or {j: self.ifun[j](x) for j in self.ikeys}
        self.icache[key] = pk  # most recent last
        while len(self.icache) > 4:
            self.icache.pop(next(iter(self.icache)))
        cv = np.concatenate([pk[j].values + self.opts.interval_delta for j in self.ikeys])
        if previous is None:
            return cv, np.vstack([pk[j].jacobian for j in self.ikeys]), pk
        return cv, np.vstack([self.ifun[j].at(x, previous[j]) for j in self.ikeys]), pk

    def point(self, x, need_grad: bool = True) -> _Point:
        ev, o = self.ev, self.opts
        vals, jac = ev.values_and_jacobian(x)
        c = vals + self.drows
        if self.ikeys:
            ci, ji, _ = self.interval_rows(x)
            c, jac = np.concatenate([c, ci]), np.vstack([jac, ji])
        om_all, sg_all, G_all, own = [], [], [], []
        for j in self.perf:
            if np.max(vals[j * ev.m:(j + 1) * ev.m]) >= 0:
                return _Point(c, jac, np.inf, None, None, None, None)
            sysj = ev.systems(x)[j]
            om, sg = local_peaks(sysj, ev.all_roots(x)[j], n_grid=o.n_grid, n_peaks=o.n_peaks,
                                 peak_ratio=o.peak_ratio, band_ratio=o.band_ratio)
            om_all.append(om)
            sg_all.append(sg)
            own.append(np.full(om.size, j))
            if need_grad:
                G_all.append(grid_gains(sysj, om, self.scenarios[j].derivatives(x))[1])
        om, sg = np.concatenate(om_all), np.concatenate(sg_all)
        G = np.vstack(G_all) if need_grad else None
        return _Point(c, jac, float(sg.max()), om, sg, G, np.concatenate(own))

    def peak_grads_at(self, x, om, own):
        """Gradients of ``sigma_max`` at fixed frequencies (the previous peaks) at a new point."""
        G = np.empty((om.size, x.size))
        for j in self.perf:
            sel = own == j
            if np.any(sel):
                G[sel] = grid_gains(self.ev.systems(x)[j], om[sel], self.scenarios[j].derivatives(x))[1]
        return G

    def merit(self, pt: _Point) -> float:
        return pt.peak + self.opts.rho * float(np.sum(np.maximum(pt.c, 0.0)))

    def record(self, phase: str, k: int, pt: _Point) -> IterateRecord:
        return IterateRecord(phase, k, pt.peak, float(np.max(pt.c[:self.nr] - self.drows)), pt.feasible)


@dataclass
class _State:
    """The SQP iterate: point, curvature model, radius, counters."""

    p: np.ndarray
    pt: _Point
    B: np.ndarray
    Delta: float
    feas: bool
    best: tuple | None
    duals: tuple
    n_acc: int = 0
    n_restart: int = 0
    n_soc: int = 0


def _trial(pb: _Problem, st: _State, scale, q, k: int, records: list):
    """Evaluate the QP step (and its second-order correction); ``(ok, z, x, point)``."""
    o = pb.opts
    z, tq, v = q[0], q[1], q[2]
    phi = pb.merit(st.pt)
    pred = phi - (tq + o.rho * float(np.sum(v)))
    x = st.p + scale * z
    pt2 = pb.point(x)
    feas2 = pt2.feasible
    ok = np.isfinite(pt2.peak) and (feas2 or not st.feas) and phi - pb.merit(pt2) >= o.eta * pred
    why = ("" if ok else ":unstable" if not np.isfinite(pt2.peak) else ":infeasible" if (st.feas and not feas2)
           else ":merit")
    Js = st.pt.jac * scale
    if not ok and log.isEnabledFor(logging.DEBUG):
        log.debug("epigraph %d rejected%s: pred %.3g, actual %.3g (peak %.6g -> %.6g, model t %.6g), "
                  "max c %.3g -> %.3g (model %.3g)", k, why, pred, phi - pb.merit(pt2), st.pt.peak, pt2.peak, tq,
                  float(np.max(st.pt.c)), float(np.max(pt2.c)), float(np.max(st.pt.c + Js @ z)))
    records.append(pb.record("epigraph" if ok else "epigraph-rejected" + why, k, pt2))
    if not ok and o.soc and why in (":infeasible", ":merit"):
        # second-order correction: the constraint curvature along z (interval maxima, roots) is
        # what the linearisation missed; re-solve with the rows' values at the trial point
        q2 = _qp(st.pt.sg, st.pt.G * scale, pt2.c - Js @ z, Js, pb.theta, st.B, st.Delta, o.rho)
        if q2 is not None:
            xs = st.p + scale * q2[0]
            t2 = pb.point(xs)
            fs = t2.feasible
            if np.isfinite(t2.peak) and (fs or not st.feas) and phi - pb.merit(t2) >= o.eta * pred:
                z, x, ok, pt2 = q2[0], xs, True, t2
                st.n_soc += 1
            records.append(pb.record("epigraph-soc" if ok else "epigraph-soc-rejected", k, t2))
    return ok, z, x, pt2, pred, phi


def _accept(pb: _Problem, st: _State, scale, z, x, pt2: _Point, mu_pk, mu_rt, pred, phi):
    """Damped-BFGS update of the Lagrangian's curvature (scaled variables), move to ``x``."""
    at_edge = np.max(np.abs(z)) >= 0.99 * st.Delta
    Gs, Js = st.pt.G * scale, st.pt.jac * scale
    gl_old = mu_pk @ Gs + mu_rt @ Js
    jac_new = pt2.jac
    if pb.ikeys:  # interval rows at the old maxima's delays (same active set as the QP)
        ji_old = pb.interval_rows(x, pb.interval_rows(st.p)[2])[1]
        jac_new = np.vstack([pt2.jac[:pb.nr], ji_old])
    gl_new = mu_pk @ (pb.peak_grads_at(x, st.pt.om, st.pt.own) * scale) + mu_rt @ (jac_new * scale)
    sv, yv = z, gl_new - gl_old
    Bm = st.B
    Bs = Bm @ sv
    sBs = float(sv @ Bs)
    if sBs > 0:
        sy = float(sv @ yv)
        th = 1.0 if sy >= 0.2 * sBs else 0.8 * sBs / (sBs - sy)
        r = th * yv + (1 - th) * Bs
        Bm = Bm - np.outer(Bs, Bs) / sBs + np.outer(r, r) / float(sv @ r)
        st.B = 0.5 * (Bm + Bm.T)
    ratio = (phi - pb.merit(pt2)) / pred
    st.p, st.pt, st.feas = x, pt2, pt2.feasible
    st.n_acc += 1
    if st.feas and (st.best is None or st.pt.peak < st.best[0]):
        st.best = (st.pt.peak, st.p.copy())
    if ratio > 0.75 and at_edge:
        st.Delta = min(2 * st.Delta, pb.opts.max_radius)


def _iterate(pb: _Problem, st: _State, scale, records: list):
    """The SQP loop; returns ``(status, raw)``."""
    o = pb.opts
    for k in range(1, int(o.max_iter) + 1):
        q = _qp(st.pt.sg, st.pt.G * scale, st.pt.c, st.pt.jac * scale, pb.theta, st.B, st.Delta, o.rho)
        if q is None:
            return SolverStatus.NUMERICAL_ERROR, "qp_failed"
        st.duals = (q[3], q[4])
        if pb.merit(st.pt) - (q[1] + o.rho * float(np.sum(q[2]))) < o.tol:
            return SolverStatus.OPTIMAL, "converged"
        ok, z, x, pt2, pred, phi = _trial(pb, st, scale, q, k, records)
        if ok:
            _accept(pb, st, scale, z, x, pt2, q[3], q[4], pred, phi)
        else:
            st.Delta *= 0.5
            if st.Delta < o.min_radius and st.n_restart < int(o.restarts):
                # restart: forget the curvature model (it may be what stalls at a kink)
                st.n_restart += 1
                st.B, st.Delta = np.eye(st.p.size) * 1e-2, float(o.radius)
            elif st.Delta < o.min_radius:
                return SolverStatus.OPTIMAL_INACCURATE, "radius"
        log.debug("epigraph %d: peak %.5g, max c %.3g, Delta %.3g, %s (trial: worst row %d, %.3g)", k, st.pt.peak,
                  np.max(st.pt.c), st.Delta, records[-1].phase, int(np.argmax(pt2.c)), float(np.max(pt2.c)))
    return SolverStatus.MAX_ITERATIONS, "max_iter"


def _checked_delta(delta, S: int) -> np.ndarray:
    dl = np.broadcast_to(np.asarray(delta, dtype=float), (S,)).copy() if np.ndim(delta) == 0 else np.asarray(delta, float)
    if dl.shape != (S,) or np.any(dl < 0) or not np.all(np.isfinite(dl)):
        raise InputError("delta", delta, f"must be one finite value >= 0 or one per scenario ({S})")
    return dl


def tune_epigraph(scenarios: Sequence[Scenario], p0, *, delta=0.0, interval_max: Mapping | None = None,
                  options: EpigraphOptions | None = None,
                  evaluator: RootEvaluator | None = None) -> tuple[TuningResult, EpigraphResult]:
    """Trust-region SQP on the epigraph of the local peaks (see the module docstring).

    Parameters
    ----------
    scenarios : sequence of Scenario
        Closed loops; those with ``performance=True`` give the peak constraints (at least one,
        stable at ``p0``).
    p0 : array_like
        Start parameters (need not satisfy the root constraints: the merit's penalty drives
        feasibility; the performance loops must be stable).
    delta : float or sequence of float
        Required decay rate per scenario [1/s].
    interval_max : mapping, optional
        ``{scenario index: tau_hi [s]}``: stability on the whole delay interval ``[0, tau_hi]`` of
        those (single-delay) scenarios' loops as the Lipschitz constraints
        ``max_{tau <= tau_hi} Re lambda(p, tau) <= -interval_delta``, one row per local maximum
        over the delay (:class:`~asedesign.tuning.interval.DelayIntervalPeaks`).
    options : EpigraphOptions, optional
    evaluator : RootEvaluator, optional
        Reuse an evaluator (its ``N`` and ``m`` are kept).

    Returns
    -------
    (TuningResult, EpigraphResult)
    """
    t0 = time.perf_counter()
    o = options or EpigraphOptions()
    S = len(scenarios)
    dl = _checked_delta(delta, S)
    if not any(sc.performance for sc in scenarios):
        raise InputError("scenarios", S, "need at least one performance scenario for the peak objective")
    for j in (interval_max or {}):
        if not (0 <= int(j) < S) or not float(interval_max[j]) > 0:
            raise InputError("interval_max", {j: interval_max[j]}, f"keys must be scenario indices < {S}, values > 0 [s]")
    p = np.array(p0, dtype=float).ravel()
    scale = np.abs(p) + 1e-3 * max(1.0, float(np.max(np.abs(p))))
    ev = evaluator or RootEvaluator(scenarios, m=o.m, N=o.N, polish=o.polish)
    if evaluator is None and o.N is None:
        ev.calibrate_N(p, factor=o.N_factor)
    pb = _Problem(scenarios, dl, ev, interval_max, o)
    pt = pb.point(p)
    if not np.isfinite(pt.peak):
        raise InputError("p0", "performance loop unstable", "the epigraph SQP needs a stable performance scenario at the start")
    records = [pb.record("epigraph", 0, pt)]
    st = _State(p, pt, np.eye(p.size) * 1e-2, float(o.radius), pt.feasible, (pt.peak, p.copy()) if pt.feasible else None,
                (np.zeros(pt.sg.size), np.zeros(pt.c.size)))
    status, raw = _iterate(pb, st, scale, records)
    return _finish(pb, st, dl, status, raw, records, t0)


def _finish(pb: _Problem, st: _State, dl, status, raw, records, t0):
    """Best feasible iterate, its peak on a finer search, the verification."""
    ev, S = pb.ev, len(pb.scenarios)
    p = st.best[1] if st.best is not None else st.p
    pt = pb.point(p, need_grad=False)
    feasible = pt.feasible
    vals = (pt.c[:pb.nr] - pb.drows).reshape(S, ev.m)
    hv = np.full(S, np.nan)
    for j in pb.perf:
        hv[j] = delayed_hinf(ev.systems(p)[j], roots=ev.all_roots(p)[j], n_grid=pb.opts.n_grid, n_peaks=8).value
    if not feasible:
        status, raw = SolverStatus.INFEASIBLE, "infeasible"
    msg = (f"epigraph SQP: {raw} after {len(records) - 1} trial steps ({st.n_acc} accepted, {st.n_soc} by second-order "
           f"correction, {st.n_restart} restarts), "
           f"radius {st.Delta:.3g}, "
           f"{pt.om.size} peaks, active peak multipliers {np.round(st.duals[0], 3).tolist()}")
    info = SolveInfo("epigraph-sqp", status, raw, len(records) - 1, time.perf_counter() - t0, msg)
    ver = verify_design(pb.scenarios, p, delta=dl, N=[max(2 * int(n), 24) for n in ev.N], claimed=hv)
    if feasible and not ver.passed and info.ok:
        info = SolveInfo(info.solver, SolverStatus.CERTIFICATE_FAILED, raw, info.iterations, info.solve_s,
                         f"verification failed: abscissa {ver.abscissa} at finer N, certified peak {ver.hinf}")
    res = TuningResult(p, float(np.nanmax(hv)), vals.max(axis=1), hv, feasible, tuple(records), info, ver,
                       list(ev.N), ev.n_evals, time.perf_counter() - t0)
    ep = EpigraphResult(pt.om, pt.sg, st.duals[0], st.duals[1][:pb.nr].reshape(S, ev.m), vals + dl[:, None], st.Delta,
                        {j: pb.ifun[j](p) for j in pb.ikeys})
    return res, ep
