"""Optimisers for nonsmooth, nonconvex functions such as the spectral abscissa.

* :func:`bfgs_weak_wolfe` -- BFGS with the weak-Wolfe bracketing line search of
  Lewis & Overton, "Nonsmooth optimization via quasi-Newton methods", Math. Program.
  141 (2013) 135-163. The weak (not strong) Wolfe condition ``g(x+td).d >= c2 g(x).d`` is
  essential on nonsmooth functions: near a kink the directional derivative jumps, so the
  strong condition ``|g(x+td).d| <= c2 |g(x).d|`` may have no solution and the line
  search stalls. Termination follows HANSO: the min-norm element of the convex hull of
  the gradients at the recent iterates that lie within ``sample_radius`` of the current
  one is an approximate Clarke-stationarity measure.
* :func:`gradient_sampling` -- Burke, Lewis & Overton (2005): descent along the negative
  min-norm element of the convex hull of gradients sampled in an ``eps``-ball, with
  ``eps`` shrinking when that element is small. Robust and slow; used as a fallback.

Both take ``fun(x) -> (f, g)`` (value and gradient where differentiable; ``f = inf``
or NaN is treated as "outside the domain", e.g. an unstable closed loop) and return a
:class:`NonsmoothResult` with a :class:`~asedesign.solvers.SolveInfo`.
"""
from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from ..errors import InputError
from ..solvers import SolveInfo, SolverStatus

__all__ = ["NonsmoothResult", "bfgs_weak_wolfe", "gradient_sampling", "min_norm_convex", "minimize_nonsmooth"]

log = logging.getLogger(__name__)

Fun = Callable[[np.ndarray], tuple[float, np.ndarray]]


@dataclass(frozen=True, eq=False)
class NonsmoothResult:
    """Outcome of a nonsmooth minimisation.

    Attributes
    ----------
    x : numpy.ndarray
        Best point found (lowest finite ``f``).
    f : float
        ``fun(x)``.
    stationarity : float
        Norm of the min-norm element of the convex hull of nearby gradients (0 at a
        Clarke-stationary point).
    n_evals : int
        Function evaluations.
    history : numpy.ndarray
        ``f`` at each accepted iterate.
    iterates : numpy.ndarray
        Accepted iterates, one per row.
    info : SolveInfo
        Status (``OPTIMAL`` when the stationarity test passed, ``OPTIMAL_INACCURATE`` when
        the line search could not make progress, which on nonsmooth functions typically
        means a kink was reached to working precision, ``MAX_ITERATIONS`` otherwise).
    """

    x: np.ndarray
    f: float
    stationarity: float
    n_evals: int
    history: np.ndarray
    iterates: np.ndarray
    info: SolveInfo


def min_norm_convex(G: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Min-norm element of the convex hull of the columns of ``G``.

    Solves ``min ||G w||`` over the unit simplex by the augmented non-negative least
    squares ``min ||[G; M 1^T] w - [0; M]||`` (a large weight ``M`` enforces
    ``sum w = 1``), followed by an exact renormalisation.

    Returns
    -------
    d : numpy.ndarray
        ``G w``.
    w : numpy.ndarray
        Convex weights.
    """
    G = np.atleast_2d(np.asarray(G, dtype=float))
    m = G.shape[1]
    if m == 1:
        return G[:, 0].copy(), np.ones(1)
    scale = max(1.0, float(np.max(np.abs(G))))
    Gs = G / scale
    M = 1e4
    Aug = np.vstack([Gs, M * np.ones((1, m))])
    rhs = np.concatenate([np.zeros(G.shape[0]), [M]])
    try:
        w, _ = nnls(Aug, rhs, maxiter=50 * m)
    except RuntimeError:
        w = np.ones(m) / m
    s = w.sum()
    w = w / s if s > 0 else np.ones(m) / m
    return G @ w, w


def _safe_eval(fun: Fun, x: np.ndarray) -> tuple[float, np.ndarray]:
    f, g = fun(x)
    f = float(f)
    g = np.asarray(g, dtype=float).ravel()
    if not np.isfinite(f) or not np.all(np.isfinite(g)):
        return np.inf, np.full(x.size, np.nan)
    return f, g


def _weak_wolfe(fun: Fun, x, f0, g0, d, *, c1, c2, max_bisect=50, max_expand=40):
    """Lewis-Overton bracketing line search. Returns (t, x, f, g, ok, n_evals)."""
    gd0 = float(g0 @ d)
    lo, hi = 0.0, np.inf
    t = 1.0
    n = 0
    best = None
    for _ in range(max_bisect + max_expand):
        xt = x + t * d
        ft, gt = _safe_eval(fun, xt)
        n += 1
        if np.isfinite(ft) and (best is None or ft < best[2]):
            best = (t, xt, ft, gt)
        if not (ft < f0 + c1 * t * gd0):  # Armijo fails (or outside the domain)
            hi = t
        elif float(gt @ d) < c2 * gd0:  # weak Wolfe fails: step too short
            lo = t
        else:
            return t, xt, ft, gt, True, n
        if hi < np.inf:
            t = 0.5 * (lo + hi)
            if hi - lo < 1e-16 * max(1.0, t):
                break
        else:
            t = 2.0 * lo
    if best is not None and best[2] < f0:
        return best[0], best[1], best[2], best[3], False, n
    return 0.0, x, f0, g0, False, n


def bfgs_weak_wolfe(
    fun: Fun,
    x0,
    *,
    max_iter: int = 500,
    tol: float = 1e-8,
    sample_radius: float = 1e-6,
    n_sample: int | None = None,
    c1: float = 1e-4,
    c2: float = 0.5,
    H0=None,
    f_target: float = -np.inf,
    callback: Callable[[int, np.ndarray, float], None] | None = None,
) -> NonsmoothResult:
    """BFGS with a weak-Wolfe line search for nonsmooth minimisation (Lewis-Overton 2013).

    Parameters
    ----------
    fun : callable
        ``fun(x) -> (f, g)``; ``f = inf`` marks points outside the domain.
    x0 : array_like
        Start (must have finite ``f``).
    max_iter : int, optional
        Maximum BFGS iterations.
    tol : float, optional
        Stop when the min-norm convex combination of the gradients at the iterates within
        ``sample_radius`` of the current one has norm below ``tol``.
    sample_radius : float, optional
        Radius (in ``x`` units) of the stationarity test.
    n_sample : int, optional
        How many recent gradients enter the test (default ``min(100, 2 n + 10)``).
    c1, c2 : float, optional
        Armijo and weak-Wolfe constants, ``0 < c1 < c2 < 1``.
    H0 : array_like, optional
        Initial inverse Hessian (default identity scaled after the first step).
    f_target : float, optional
        Stop as soon as ``f <= f_target`` (status ``OPTIMAL``, raw ``"target_reached"``),
        e.g. when a feasible (stable) point is all that is wanted.
    callback : callable, optional
        ``callback(k, x, f)`` after each accepted iterate.

    Returns
    -------
    NonsmoothResult
    """
    if not 0 < c1 < c2 < 1:
        raise InputError("c1, c2", (c1, c2), "must satisfy 0 < c1 < c2 < 1")
    t0 = time.perf_counter()
    x = np.array(x0, dtype=float).ravel()
    n = x.size
    f, g = _safe_eval(fun, x)
    if not np.isfinite(f):
        raise InputError("x0", x0, "the objective must be finite at the start point")
    nsamp = n_sample or min(100, 2 * n + 10)
    H = np.eye(n) if H0 is None else np.array(H0, dtype=float)
    scaled = H0 is not None
    evals = 1
    hist_f, hist_x = [f], [x.copy()]
    recent_x, recent_g = [x.copy()], [g.copy()]
    status, raw, stat = SolverStatus.MAX_ITERATIONS, "max_iter", np.inf
    k = 0
    for k in range(1, max_iter + 1):
        d = -H @ g
        if not (g @ d < 0):
            H = np.eye(n)
            d = -g
        if np.linalg.norm(g) == 0:
            status, raw, stat = SolverStatus.OPTIMAL, "zero_gradient", 0.0
            break
        t, xn, fn, gn, ok, ne = _weak_wolfe(fun, x, f, g, d, c1=c1, c2=c2)
        evals += ne
        if t == 0.0:
            status, raw = SolverStatus.OPTIMAL_INACCURATE, "line_search_failed"
            break
        s, y = xn - x, gn - g
        x, f, g = xn, fn, gn
        hist_f.append(f)
        hist_x.append(x.copy())
        if callback is not None:
            callback(k, x.copy(), f)
        if f <= f_target:
            status, raw = SolverStatus.OPTIMAL, "target_reached"
            break
        sy = float(s @ y)
        if ok and sy > 0:
            if not scaled:
                H = np.eye(n) * sy / float(y @ y)
                scaled = True
            rho = 1.0 / sy
            Hy = H @ y
            H = H - rho * (np.outer(s, Hy) + np.outer(Hy, s)) + (rho * rho * float(y @ Hy) + rho) * np.outer(s, s)
        recent_x.append(x.copy())
        recent_g.append(g.copy())
        recent_x, recent_g = recent_x[-nsamp:], recent_g[-nsamp:]
        near = [i for i, xi in enumerate(recent_x) if np.linalg.norm(xi - x) <= sample_radius]
        dmin, _ = min_norm_convex(np.array([recent_g[i] for i in near]).T)
        stat = float(np.linalg.norm(dmin))
        if stat <= tol:
            status, raw = SolverStatus.OPTIMAL, "stationary"
            break
        if not ok and np.linalg.norm(s) <= 1e-15 * max(1.0, np.linalg.norm(x)):
            status, raw = SolverStatus.OPTIMAL_INACCURATE, "step_too_small"
            break
    if not np.isfinite(stat):
        stat = float(np.linalg.norm(g))
    info = SolveInfo("bfgs-weak-wolfe", status, raw, k, time.perf_counter() - t0,
                     f"stationarity {stat:.3e} (radius {sample_radius:g})")
    log.debug("bfgs_weak_wolfe: %s after %d iterations, f=%.12g", raw, k, f)
    return NonsmoothResult(x, f, stat, evals, np.array(hist_f), np.array(hist_x), info)


def gradient_sampling(
    fun: Fun,
    x0,
    *,
    eps0: float = 1e-1,
    eps_min: float = 1e-8,
    tol: float = 1e-6,
    n_sample: int | None = None,
    max_iter: int = 500,
    seed: int = 0,
    callback: Callable[[int, np.ndarray, float], None] | None = None,
) -> NonsmoothResult:
    """Gradient sampling (Burke, Lewis & Overton 2005) with a shrinking sampling radius.

    Parameters
    ----------
    fun : callable
        ``fun(x) -> (f, g)``.
    x0 : array_like
        Start (finite ``f``).
    eps0, eps_min : float, optional
        Initial and final sampling radius.
    tol : float, optional
        Optimality tolerance on the min-norm sampled gradient, at every radius.
    n_sample : int, optional
        Samples per iteration (default ``2 n``).
    max_iter : int, optional
        Iteration limit.
    seed : int, optional
        Seed of the sampling generator (results are reproducible).

    Returns
    -------
    NonsmoothResult
    """
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    x = np.array(x0, dtype=float).ravel()
    n = x.size
    m = n_sample or 2 * n
    f, g = _safe_eval(fun, x)
    if not np.isfinite(f):
        raise InputError("x0", x0, "the objective must be finite at the start point")
    evals = 1
    eps = float(eps0)
    hist_f, hist_x = [f], [x.copy()]
    status, raw, stat = SolverStatus.MAX_ITERATIONS, "max_iter", np.inf
    k = 0
    for k in range(1, max_iter + 1):
        grads = [g]
        for _ in range(m):
            u = rng.standard_normal(n)
            u *= eps * rng.random() ** (1.0 / n) / np.linalg.norm(u)
            fs, gs = _safe_eval(fun, x + u)
            evals += 1
            if np.isfinite(fs):
                grads.append(gs)
        dmin, _ = min_norm_convex(np.array(grads).T)
        stat = float(np.linalg.norm(dmin))
        if stat <= tol:
            if eps <= eps_min:
                status, raw = SolverStatus.OPTIMAL, "stationary"
                break
            eps *= 0.1
            continue
        d = -dmin
        t = 1.0
        moved = False
        for _ in range(60):
            xt = x + t * d
            ft, gt = _safe_eval(fun, xt)
            evals += 1
            if ft < f - 1e-6 * t * stat * stat:
                x, f, g = xt, ft, gt
                moved = True
                break
            t *= 0.5
        if not moved:
            if eps <= eps_min:
                status, raw = SolverStatus.OPTIMAL_INACCURATE, "line_search_failed"
                break
            eps *= 0.1
            continue
        hist_f.append(f)
        hist_x.append(x.copy())
        if callback is not None:
            callback(k, x.copy(), f)
    info = SolveInfo("gradient-sampling", status, raw, k, time.perf_counter() - t0,
                     f"stationarity {stat:.3e} at radius {eps:.1e}")
    return NonsmoothResult(x, f, stat, evals, np.array(hist_f), np.array(hist_x), info)


def minimize_nonsmooth(
    fun: Fun,
    x0,
    *,
    rounds: int = 4,
    bfgs_options: dict | None = None,
    sampling_options: dict | None = None,
    ftol: float = 1e-12,
    time_limit: float | None = None,
) -> NonsmoothResult:
    """BFGS (weak Wolfe) with gradient-sampling restarts, in the spirit of HANSO.

    Each round runs :func:`bfgs_weak_wolfe`; if it stops without passing its
    stationarity test (typically a line-search failure in a curved, non-Lipschitz valley
    where two roots coalesce), :func:`gradient_sampling` is run from the best point with
    a sampling radius of ``1e-2 (1 + ||x||)`` and BFGS is restarted from where it ends,
    until a round improves ``f`` by less than ``ftol (1 + |f|)``.

    With ``time_limit`` [s] the phase running when it is reached stops at its next iterate
    (status ``MAX_ITERATIONS``, raw status ``"time_limit"``; the best iterate is returned).

    Returns
    -------
    NonsmoothResult
        Best point over all phases; ``info.message`` lists every phase's status.
    """
    t0 = time.perf_counter()
    bo = dict(bfgs_options or {})
    so = dict(sampling_options or {})
    if time_limit is not None:
        if not time_limit >= 0:
            raise InputError("time_limit", time_limit, "must be >= 0 [s]")
        seen: dict = {}

        def timed(user):
            def cb(k, xk, fk):
                if "f" not in seen or fk < seen["f"]:
                    seen.update(f=float(fk), x=np.array(xk, dtype=float))
                if user is not None:
                    user(k, xk, fk)
                if time.perf_counter() - t0 > time_limit:
                    raise _OutOfTime
            return cb

        bo["callback"] = timed(bo.get("callback"))
        so["callback"] = timed(so.get("callback"))
        try:
            return _hanso(fun, x0, rounds, bo, so, ftol, t0)
        except _OutOfTime:
            x = seen.get("x", np.array(x0, dtype=float).ravel())
            f = float(fun(x)[0])
            info = SolveInfo("hanso", SolverStatus.MAX_ITERATIONS, "time_limit", None, time.perf_counter() - t0,
                             f"time_limit after {time.perf_counter() - t0:.1f} s")
            return NonsmoothResult(x, f, np.nan, 0, np.array([f]), x[None, :], info)
    return _hanso(fun, x0, rounds, bo, so, ftol, t0)


class _OutOfTime(Exception):
    pass


def _hanso(fun, x0, rounds, bo, so, ftol, t0) -> NonsmoothResult:
    x = np.array(x0, dtype=float).ravel()
    phases: list[str] = []
    best: NonsmoothResult | None = None
    hist_f: list[np.ndarray] = []
    hist_x: list[np.ndarray] = []
    evals = 0
    it = 0
    status = SolverStatus.MAX_ITERATIONS
    for rnd in range(rounds):
        r = bfgs_weak_wolfe(fun, x, **bo)
        evals += r.n_evals
        it += r.info.iterations or 0
        hist_f.append(r.history)
        hist_x.append(r.iterates)
        phases.append(f"bfgs:{r.info.raw_status}({r.info.iterations})")
        improved = best is None or r.f < best.f - ftol * (1 + abs(best.f))
        if best is None or r.f < best.f:
            best = r
        if r.info.status is SolverStatus.OPTIMAL:
            status = SolverStatus.OPTIMAL
            break
        if not improved and rnd > 0:
            status = SolverStatus.OPTIMAL_INACCURATE
            break
        opts = {"eps0": 1e-2 * (1 + np.linalg.norm(best.x)), "max_iter": 200}
        opts.update(so)
        g = gradient_sampling(fun, best.x, **opts)
        evals += g.n_evals
        it += g.info.iterations or 0
        hist_f.append(g.history)
        hist_x.append(g.iterates)
        phases.append(f"gs:{g.info.raw_status}({g.info.iterations})")
        if g.f < best.f:
            best = g
        x = best.x
        status = SolverStatus.OPTIMAL_INACCURATE
    assert best is not None
    info = SolveInfo("hanso", status, phases[-1].split(":")[1].split("(")[0], it, time.perf_counter() - t0,
                     "; ".join(phases) + f"; stationarity {best.stationarity:.3e}")
    return NonsmoothResult(best.x, best.f, best.stationarity, evals, np.concatenate(hist_f),
                           np.concatenate(hist_x), info)
