"""Peak-gain minimisation under exact-delay root constraints by nonsmooth BFGS.

Problem (the ``"hinf"`` problem of :func:`asedesign.tuning.tune.tune`)::

    min_p  max_k ||G_k(p)||_peak      s.t.  Re lambda_ij(p) <= -delta_j   (every scenario j, root i < m)

solved in two phases, both with the weak-Wolfe BFGS of
:func:`asedesign.tuning.nonsmooth.bfgs_weak_wolfe` (which tolerates the kinks of the peak
gain -- a max over frequency -- and of the ordered root real parts):

1. **Exact penalty** (only if the start violates a constraint)::

       f_1(p) = peak(p) + rho sum_ij max(0, Re lambda_ij + delta_j + margin)

   with ``f_1 = inf`` where a performance scenario is unstable (its peak gain means nothing
   there). It stops at the first iterate that satisfies every constraint with the margin,
   which keeps the peak gain low while the loop is made feasible (pure spectral-abscissa
   minimisation, the fallback if the penalty phase stalls, typically triples the peak gain).
2. **Log barrier**, for each ``mu`` of a decreasing sequence::

       f_2(p) = peak(p) - mu sum_ij log(-(Re lambda_ij + delta_j))      (inf outside)

   Every iterate of this phase is strictly feasible, so the best point is always feasible.

Compared with IPOPT (limited-memory Hessian) on the same constraints, which on the seed wing
took steps into strongly unstable regions and did not return (see ``docs/tuning.md``), the
barrier keeps every accepted iterate feasible.
"""
from __future__ import annotations

import logging
import time
from collections.abc import Sequence

import numpy as np

from ..errors import InputError
from ..solvers import SolveInfo, SolverStatus
from .delayed import delayed_hinf, peak_gradient
from .nonsmooth import bfgs_weak_wolfe, minimize_nonsmooth
from .spectral import RootEvaluator, Scenario
from .tune import IterateRecord, TuningResult, verify_design

__all__ = ["tune_barrier"]

log = logging.getLogger(__name__)


class _Stop(Exception):
    def __init__(self, x):
        super().__init__("feasible")
        self.x = x


class _Objective:
    """Peak gains of the performance scenarios and root constraints, cached per point."""

    def __init__(self, ev: RootEvaluator, perf: Sequence[int], delta: np.ndarray, n_grid: int):
        self.ev, self.perf, self.n_grid = ev, list(perf), int(n_grid)
        self.delta_rows = np.repeat(delta, ev.m)
        self._key = None
        self._val = None

    def evaluate(self, p):
        """``(peak, d peak/dp, Re lambda + delta (rows), jacobian)``; peak = inf if a performance loop is unstable."""
        p = np.asarray(p, dtype=float).ravel()
        if self._key is not None and np.array_equal(p, self._key):
            return self._val
        vals, jac = self.ev.values_and_jacobian(p)
        c = vals + self.delta_rows
        m = self.ev.m
        peak, gpk = -np.inf, np.zeros(p.size)
        if self.perf:
            for j in self.perf:
                if np.max(vals[j * m:(j + 1) * m]) >= 0:
                    peak, gpk = np.inf, np.full(p.size, np.nan)
                    break
                sysj = self.ev.systems(p)[j]
                h = delayed_hinf(sysj, roots=self.ev._evaluate(p, False).all_roots[j], n_grid=self.n_grid, n_peaks=8)
                if h.value > peak:
                    peak = h.value
                    gpk = peak_gradient(sysj, h.peak_omega, self.ev.scenarios[j].derivatives(p))
        else:
            peak = 0.0
        self._key, self._val = p.copy(), (float(peak), gpk, c, jac)
        return self._val


def tune_barrier(
    scenarios: Sequence[Scenario],
    p0,
    *,
    delta=0.0,
    m: int = 2,
    N=None,
    N_factor: float = 1.5,
    mu: Sequence[float] = (1e-3, 1e-4),
    rho: float = 10.0,
    margin: float = 0.02,
    max_iter: int = 60,
    penalty_iter: int = 60,
    n_grid: int = 300,
    time_limit: float | None = None,
    evaluator: RootEvaluator | None = None,
    penalty_minimise: bool = False,
    polish: bool = True,
) -> TuningResult:
    """Minimise the worst exact-delay peak gain subject to ``Re lambda <= -delta`` (see module doc).

    Parameters
    ----------
    scenarios : sequence of Scenario
        Closed loops; those with ``performance=True`` enter the objective.
    p0 : array_like
        Start parameters.
    delta : float or sequence of float
        Required decay rate per scenario [1/s] (one value for all, or one per scenario).
    m : int
        Rightmost distinct roots per scenario constrained separately.
    N : int or sequence, optional
        Collocation degrees (default: the delay module's automatic rule at ``p0`` times ``N_factor``).
    mu : sequence of float
        Barrier weights of the successive barrier phases.
    rho : float
        Penalty weight of the feasibility phase [peak gain per 1/s].
    margin : float
        The penalty phase stops when every constraint holds with this margin [1/s].
    max_iter : int
        BFGS iterations per barrier phase.
    penalty_iter : int
        BFGS iterations of the penalty phase.
    n_grid : int
        Log-grid points of the peak-gain sweep (plus root frequencies, plus refinement).
    time_limit : float, optional
        Wall-time budget [s]: a running BFGS phase stops at the first iterate after it (keeping
        that iterate) and no new phase starts.
    evaluator : RootEvaluator, optional
        Reuse an evaluator (its ``N`` is kept).
    polish : bool
        Newton-polish the collocation estimates inside the optimiser (see
        :class:`~asedesign.tuning.spectral.RootEvaluator`; the verification always polishes).
    penalty_minimise : bool
        Minimise the exact penalty for ``penalty_iter`` iterations (then start the barrier from
        its best iterate feasible with the margin) instead of stopping at the first such iterate.

    Returns
    -------
    TuningResult
        ``info`` is the status of the last BFGS phase (``OPTIMAL_INACCURATE`` when its line
        search stalled at a kink, which is the usual end on these functions), with every
        phase in ``info.message``; ``INFEASIBLE`` if no feasible point was found (the point
        with the smallest constraint violation is then returned).
    """
    t0 = time.perf_counter()
    S = len(scenarios)
    dl = np.broadcast_to(np.asarray(delta, dtype=float), (S,)).copy() if np.ndim(delta) == 0 else np.asarray(delta, float)
    if dl.shape != (S,) or np.any(dl < 0) or not np.all(np.isfinite(dl)):
        raise InputError("delta", delta, f"must be one finite value >= 0 or one per scenario ({S})")
    mus = [float(x) for x in mu]
    if not mus or any(not x > 0 for x in mus):
        raise InputError("mu", mu, "must be a non-empty sequence of positive barrier weights")
    p = np.array(p0, dtype=float).ravel()
    perf = [j for j, sc in enumerate(scenarios) if sc.performance]
    ev = evaluator or RootEvaluator(scenarios, m=m, N=N, polish=polish)
    if evaluator is None and N is None:
        ev.calibrate_N(p, factor=N_factor)
    obj = _Objective(ev, perf, dl, n_grid)
    records: list[IterateRecord] = []
    phases: list[str] = []

    def record(phase, k, x):
        peak, _, c, _ = obj.evaluate(x)
        vals = c - obj.delta_rows
        records.append(IterateRecord(phase, k, peak, float(np.max(vals)), bool(np.all(c <= 1e-12))))

    def over_time():
        return time_limit is not None and time.perf_counter() - t0 > time_limit

    # ---- phase 1: exact penalty until feasible with a margin ----------------------------
    stab_info = None
    _, _, c0, _ = obj.evaluate(p)
    record("start", 0, p)
    if np.max(c0) > 0:
        def f_pen(x):
            peak, gpk, c, jac = obj.evaluate(x)
            if not np.isfinite(peak):
                return np.inf, gpk
            act = c + margin > 0
            return peak + rho * float(np.sum(c[act] + margin)), gpk + rho * jac[act].sum(axis=0)

        best_pen: list = []  # (peak, x) of the best iterate feasible with the margin

        def cb_pen(k, x, f):
            record("penalty", k, x)
            peak_x, _, c_x, _ = obj.evaluate(x)
            ok_x = np.max(c_x) + margin <= 0
            if ok_x and (not best_pen or peak_x < best_pen[0]):
                best_pen[:] = [peak_x, x.copy()]
            if (ok_x and not penalty_minimise) or over_time():
                raise _Stop(best_pen[1] if best_pen else x)

        if np.isfinite(f_pen(p)[0]):
            n_before = len(records)
            try:
                r = bfgs_weak_wolfe(f_pen, p, max_iter=penalty_iter, callback=cb_pen)
                stab_info = r.info
                p = best_pen[1] if best_pen else r.x
                phases.append(f"penalty:{r.info.raw_status}({r.info.iterations})")
            except _Stop as s:
                p = s.x
                ok = bool(np.max(obj.evaluate(p)[2]) + margin <= 0)
                stab_info = SolveInfo("bfgs-weak-wolfe", SolverStatus.OPTIMAL if ok else SolverStatus.MAX_ITERATIONS,
                                      "feasible" if ok else "time_limit", None, time.perf_counter() - t0,
                                      "penalty phase reached feasibility" if ok else "penalty phase hit the time limit")
                phases.append(f"penalty:{'feasible' if ok else 'time_limit'}({len(records) - n_before})")
        if np.max(obj.evaluate(p)[2]) > 0:  # fallback: spectral abscissa over all scenarios
            def f_ab(x):
                _, _, c, jac = obj.evaluate(x)
                i = int(np.argmax(c))
                return float(c[i]), jac[i].copy()

            left = None if time_limit is None else max(0.0, time_limit - (time.perf_counter() - t0))
            r = minimize_nonsmooth(f_ab, p, rounds=3, bfgs_options={"f_target": -margin, "max_iter": 200},
                                   time_limit=left)
            stab_info = r.info
            p = r.x
            for k, x in enumerate(r.iterates):
                record("stabilise", k, x)
            phases.append(f"abscissa:{r.info.message.split(';')[0]}")
    feasible = bool(np.max(obj.evaluate(p)[2]) < 0)
    info = SolveInfo("bfgs-barrier", SolverStatus.INFEASIBLE, "infeasible", 0, time.perf_counter() - t0,
                     "no feasible point; " + "; ".join(phases))

    # ---- phase 2: log barrier ---------------------------------------------------------------
    n_it = 0
    if feasible and perf:
        for mu_k in mus:
            if over_time():
                phases.append(f"barrier(mu={mu_k:g}):skipped(time)")
                continue

            def f_bar(x, mu_k=mu_k):
                peak, gpk, c, jac = obj.evaluate(x)
                if not np.isfinite(peak) or np.any(c >= 0):
                    return np.inf, np.full(x.size, np.nan)
                s = -c
                return peak - mu_k * float(np.sum(np.log(s))), gpk + mu_k * np.sum(jac / s[:, None], axis=0)

            def cb_bar(k, x, f, mu_k=mu_k):
                record(f"barrier({mu_k:g})", k, x)
                if over_time():
                    raise _Stop(x)

            n_before = len(records)
            try:
                r = bfgs_weak_wolfe(f_bar, p, max_iter=max_iter, callback=cb_bar)
                n_it += r.info.iterations or 0
                p = r.x
                phases.append(f"barrier(mu={mu_k:g}):{r.info.raw_status}({r.info.iterations})")
                status, raw = r.info.status, r.info.raw_status
            except _Stop as s:  # time limit inside the phase: keep the last (feasible) iterate
                k_done = len(records) - n_before
                n_it += k_done
                p = s.x
                phases.append(f"barrier(mu={mu_k:g}):time_limit({k_done})")
                status, raw = SolverStatus.MAX_ITERATIONS, "time_limit"
            info = SolveInfo("bfgs-barrier", status, raw, n_it, time.perf_counter() - t0, "; ".join(phases))
    elif feasible:
        info = SolveInfo("bfgs-barrier", SolverStatus.OPTIMAL, "feasible", 0, time.perf_counter() - t0,
                         "; ".join(phases) + "; no performance scenario: feasibility only")

    # the returned point: the barrier's last iterate (strictly feasible), else the feasibility phase's
    _, _, c, _ = obj.evaluate(p)
    vals = (c - obj.delta_rows).reshape(S, ev.m)
    feas = bool(np.all(c <= 0))
    hv = np.full(S, np.nan)
    for j in perf:
        hv[j] = delayed_hinf(ev.systems(p)[j], roots=ev._evaluate(p, False).all_roots[j], n_grid=n_grid, n_peaks=8).value
    ver = verify_design(scenarios, p, delta=dl, N=[max(2 * int(n), 24) for n in ev.N])
    if feas and not ver.passed and info.ok:
        info = SolveInfo(info.solver, SolverStatus.CERTIFICATE_FAILED, info.raw_status, info.iterations, info.solve_s,
                         f"verification at finer N failed: abscissa {ver.abscissa}")
    return TuningResult(p, float(np.nanmax(hv)) if perf else float(np.max(vals)), vals.max(axis=1), hv, feas,
                        tuple(records), info, stab_info, ver, list(ev.N), ev.n_evals, time.perf_counter() - t0)
