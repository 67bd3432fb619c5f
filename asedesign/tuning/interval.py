"""Stability on a whole delay interval as smooth constraints (issue 10, requirement (b)).

"Stable for every delay in ``[0, tau_hi]``" is ``tau_c >= tau_hi`` for the first critical delay,
but ``tau_c(p)`` is discontinuous: when a root branch ``lambda(tau)`` comes close to the
imaginary axis and turns back (nearly tangent) below ``tau_hi``, an arbitrarily small change
of the controller makes it cross there, and ``tau_c`` jumps down (the seed wing at 23 m/s:
a branch near 32.7 rad/s peaks at ``Re lambda = -7e-4`` at ``tau = 0.033 s`` while the crossing
that defines ``tau_c`` is at 0.0373 s on another branch).

The same requirement written as

    phi(p) = max_{tau in [0, tau_hi]}  alpha(p, tau)  <=  -delta,

with ``alpha`` the spectral abscissa of the single-delay loop ``x' = A0 x + A1 x(t - tau)``
(eq. 47), is Lipschitz in ``p``. Like the frequency peaks of the H-infinity objective, each
**local maximum over the delay** is a separate smooth constraint: at an interior local maximum
``tau*`` of a simple root branch, ``d/dp max_tau Re lambda = Re d lambda/dp`` at fixed ``tau*``
(envelope theorem; ``d Re lambda / d tau = 0`` there), and at the end point ``tau_hi`` the
partial derivative is the one-sided derivative. The root sensitivity is
:func:`~asedesign.delay.kernel.root_sensitivity` (``-u^H (dT/dp) v / (u^H T' v)``).

The local maxima are found on a uniform delay grid (rightmost roots from the delay module's
reduced collocation matrix, eqs. 54-58, each Newton-polished) and refined by a bounded scalar
search on the Newton-tracked branch. A maximum narrower than the grid spacing can be missed;
the callers therefore verify the end point with :func:`asedesign.delay.critical_delays`
(independent crossing method) and sample any delay it reveals.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from .._arrays import readonly, set_array
from ..delay.kernel import newton_iterate, root_sensitivity
from ..delay.roots import low_rank_factors, real_eigenvalues, reduced_collocation_matrix, rightmost_roots
from ..errors import InputError
from .spectral import Scenario

__all__ = ["DelayIntervalPeaks", "IntervalPeaks"]

_TAU0 = np.zeros(1)
_TAU0.setflags(write=False)


@dataclass(frozen=True, eq=False)
class IntervalPeaks:
    """Local maxima of the spectral abscissa over a delay interval at one parameter point.

    Attributes
    ----------
    tau : numpy.ndarray
        Delays of the maxima [s], largest ``Re lambda`` first (padded by repeating the largest),
        each twice: row ``2 i`` is the maximum's root branch, row ``2 i + 1`` the next distinct
        root at the same delay.
    roots : numpy.ndarray
        The roots of the rows [1/s].
    values : numpy.ndarray
        ``Re lambda`` there [1/s].
    jacobian : numpy.ndarray
        ``d Re lambda / d p`` at fixed delay, ``(n_peaks, n_p)``.
    grid_abscissa : numpy.ndarray
        Spectral abscissa on the delay grid [1/s].
    """

    tau: np.ndarray
    roots: np.ndarray
    values: np.ndarray
    jacobian: np.ndarray
    grid_abscissa: np.ndarray

    def __post_init__(self):
        P = np.size(self.tau)
        set_array(self, "tau", readonly(self.tau, name="tau", shape=(P,)))
        set_array(self, "roots", readonly(self.roots, name="roots", shape=(P,), dtype=complex))
        set_array(self, "values", readonly(self.values, name="values", shape=(P,)))
        set_array(self, "jacobian", readonly(self.jacobian, name="jacobian", shape=(P, None), finite=False))
        set_array(self, "grid_abscissa", readonly(self.grid_abscissa, name="grid_abscissa", shape=(None,)))


@dataclass(frozen=True, eq=False)
class _Loop:
    """The loop's matrices at one parameter point, with what every delay of the grid shares."""

    A: np.ndarray  # (2, n, n): A0, A1
    norms_merged: np.ndarray  # ||A0 + A1||_2 (Newton residual scale at tau = 0)
    norms: np.ndarray  # ||A0||_2, ||A1||_2 (tau > 0)
    factors: list  # A1 = U V (low_rank_factors), for the reduced collocation matrix
    merged0: np.ndarray  # (1, n, n): the DDE at tau = 0 as asedesign.delay.as_dde merges it, 0 + A0 + A1
    merged: np.ndarray  # (2, n, n): the DDE at tau > 0 as as_dde stores it, 0 + A_k


class DelayIntervalPeaks:
    """``max_{tau in [0, tau_hi]} Re lambda`` of a scenario's loop as smooth rows (module docstring).

    Parameters
    ----------
    scenario : Scenario
        Single-delay closed loop (``A`` of shape ``(2, n, n)``); its own delay is ignored.
    tau_hi : float
        End of the delay interval [s].
    N : int, optional
        Collocation degree at ``tau_hi`` (default: the automatic rule of
        :func:`asedesign.delay.rightmost_roots` at the first point); smaller delays use
        ``N tau / tau_hi`` (at least 8), which keeps the grid cost about proportional to the delay.
    n_tau : int
        Grid points on ``[0, tau_hi]``.
    n_peaks : int
        Local maxima returned (the largest ones, the largest repeated if fewer exist); each gives two
        rows (its root and the next distinct root at that delay).
    n_roots : int
        Rightmost roots (upper half plane) followed at each grid delay (the branches).
    extra_delays : sequence of float
        Grid delays added to the uniform grid [s] (see :meth:`add_delays`).
    """

    def __init__(self, scenario: Scenario, tau_hi: float, *, N: int | None = None, n_tau: int = 21,
                 n_peaks: int = 3, n_roots: int = 4, extra_delays=()):
        if not (np.isfinite(tau_hi) and tau_hi > 0):
            raise InputError("tau_hi", tau_hi, "must be a finite delay > 0 [s]")
        if int(n_tau) < 3:
            raise InputError("n_tau", n_tau, "must be >= 3")
        if int(n_peaks) < 1:
            raise InputError("n_peaks", n_peaks, "must be >= 1")
        self.scenario = scenario
        self.tau_hi = float(tau_hi)
        self.N = None if N is None else int(N)
        self.taus = np.linspace(0.0, self.tau_hi, int(n_tau))
        self.add_delays(extra_delays)
        self.n_peaks = int(n_peaks)
        self.n_roots = int(n_roots)
        self._key: bytes | None = None
        self._val: IntervalPeaks | None = None
        self._loop_key: bytes | None = None
        self._loop_val: _Loop | None = None
        self.n_evals = 0

    def add_delays(self, delays) -> None:
        """Add grid delays in ``(0, tau_hi)`` [s] (e.g. crossings found by a check between grid points)."""
        d = np.asarray(list(delays), dtype=float).ravel()
        if d.size and not np.all(np.isfinite(d)):
            raise InputError("extra_delays", d, "must be finite delays [s]")
        d = d[(d > 0) & (d < self.tau_hi)]
        self.taus = np.unique(np.concatenate([self.taus, d]))
        self._key = None

    def _loop(self, p) -> _Loop:
        key = p.tobytes()
        if self._loop_key == key:  # at() right after __call__ at the same point (the SQP's curvature update)
            return self._loop_val
        self._loop_key, self._loop_val = key, self._new_loop(p)
        return self._loop_val

    def _new_loop(self, p) -> _Loop:
        sys = self.scenario.system(p)
        if sys.A.shape[0] != 2:
            raise InputError("scenario", self.scenario.name, "delay-interval constraints need single-delay loops (A0, A1)")
        A = np.asarray(sys.A, dtype=float)
        merged0 = np.zeros((1,) + A.shape[1:])
        merged0[0] += A[0]
        merged0[0] += A[1]
        merged = np.zeros(A.shape)
        merged += A
        return _Loop(A, np.array([np.linalg.norm(A[0] + A[1], 2)]),
                     np.array([np.linalg.norm(A[0], 2), np.linalg.norm(A[1], 2)]),
                     low_rank_factors(A, [0.0, self.tau_hi]), merged0, merged)

    def _grid_roots(self, loop: _Loop, tau: float) -> np.ndarray:
        """Rightmost collocation estimates at one delay (upper half plane, largest real part first).

        Not polished: with ``N`` calibrated at ``tau_hi`` they locate the maxima; the selected
        maxima are polished (Newton) before they become rows.
        """
        A = loop.A
        if self.N is None:
            self.N = int(rightmost_roots(list(A), [0.0, self.tau_hi], count=6).N)
        if tau == 0.0:
            est = real_eigenvalues(A[0] + A[1])
        else:
            Nk = max(8, int(np.ceil(self.N * tau / self.tau_hi)))
            est = real_eigenvalues(reduced_collocation_matrix(A, [0.0, tau], Nk, factors=loop.factors))
        est = est[np.isfinite(est) & (est.imag >= -1e-9 * (1.0 + np.abs(est)))]
        return est[np.argsort(-est.real, kind="stable")][: self.n_roots]

    @staticmethod
    def _track(loop: _Loop, tau: float, lam0: complex, v0=None):
        """Newton-polished root near ``lam0`` at delay ``tau`` (``None`` if it does not converge nearby)."""
        # newton_root(loop.A, [0, tau], ...) on the arrays as_dde merges it to (built once per loop)
        if tau == 0.0:
            A, taus, norms = loop.merged0, _TAU0, loop.norms_merged
        else:
            A, taus, norms = loop.merged, np.array([0.0, tau]), loop.norms
        r = newton_iterate(A, taus, norms, complex(lam0), v0=v0, tol=1e-13, maxiter=20)
        if not r.ok or abs(r.lam - lam0) > 0.05 * (1.0 + abs(lam0)):
            return None
        return r

    def _rows(self, p, loop: _Loop, taus, roots):
        dA = self.scenario.dA(p)
        jac = np.empty((len(taus), p.size))
        done = {}  # rows repeated bit for bit (the padding of missing maxima, lam2 = lam): computed once
        for i, (t, lam) in enumerate(zip(taus, roots)):
            key = np.array([t, complex(lam).real, complex(lam).imag]).tobytes()
            if key in done:
                jac[i] = jac[done[key]]
                continue
            done[key] = i
            jac[i] = np.real(root_sensitivity(loop.A, np.array([0.0, t]), lam, dA))
        return jac

    def _search(self, loop: _Loop, lo: float, hi: float, t0: float, lam0: complex, d0: complex):
        """Maximise ``Re lambda`` over ``[lo, hi]`` of the branch through ``lam0`` at ``t0``.

        Newton-tracked with a secant predictor (``d0 = d lambda / d tau`` at ``t0`` to start).
        Returns ``(tau, polished root)`` or ``None`` if the branch cannot be followed.
        """
        state = {"t": t0, "lam": lam0, "d": d0, "v": None}

        def negre(t):
            start = state["lam"] + state["d"] * (t - state["t"])
            r = self._track(loop, float(t), start, state["v"])
            if r is None:
                return np.inf
            if t != state["t"]:
                state["d"] = (r.lam - state["lam"]) / (t - state["t"])
            state.update(t=float(t), lam=r.lam, v=r.v)
            return -r.lam.real

        res = minimize_scalar(negre, bounds=(lo, hi), method="bounded", options={"xatol": 1e-4 * self.tau_hi})
        if not np.isfinite(res.fun):
            return None
        r = self._track(loop, float(res.x), state["lam"] + state["d"] * (res.x - state["t"]), state["v"])
        return None if r is None else (float(res.x), r.lam)

    def __call__(self, p) -> IntervalPeaks:
        """Local maxima at ``p`` with their gradients (cached for the last ``p``).

        Candidates come from the root **branches** on the grid (each grid root linked to its
        mutual nearest neighbour at the next delay), not from the abscissa alone, so that a
        branch below a (nearly) delay-independent root is still seen: a grid root that is not
        below its branch's neighbours is a local maximum of that branch, bracketed by the two
        neighbouring delays and refined by a bounded scalar search on the Newton-tracked branch
        (at the ends of the interval: the end point itself). A root that does not move with the
        delay gives one point. The maxima are ranked by their polished ``Re lambda``; the
        ``n_peaks`` largest distinct ones are returned.
        """
        p = np.asarray(p, dtype=float).ravel()
        key = p.tobytes()
        if key == self._key:
            return self._val
        loop = self._loop(p)
        g = self.taus
        n = g.size
        grid = [self._grid_roots(loop, float(t)) for t in g]
        alpha = np.array([float(np.max(r.real)) for r in grid])

        # nearest[(i, k)][a]: the root at grid point k nearest to root a at i (k = i -+ 1), each computed once
        nearest = {}
        for i in range(n - 1):
            if grid[i].size and grid[i + 1].size:
                nearest[(i, i + 1)] = [int(np.argmin(np.abs(grid[i + 1] - lam))) for lam in grid[i]]
                nearest[(i + 1, i)] = [int(np.argmin(np.abs(grid[i] - lam))) for lam in grid[i + 1]]

        def link(a, i, k):
            """The root at grid point k on the branch of root a at i (mutual nearest neighbours)."""
            if not 0 <= k < n or grid[k].size == 0:
                return None
            j = nearest[(i, k)][a]
            back = nearest[(k, i)][j]
            return grid[k][j] if abs(grid[i][back] - grid[i][a]) == 0 else None

        cands = []  # (estimate, lo, hi, anchor delay, lam, secant d lambda / d tau); lo == hi: a point
        for i in range(n):
            for a, lam in enumerate(grid[i]):
                lp, ln = link(a, i, i - 1), link(a, i, i + 1)
                if (lp is not None and lp.real > lam.real) or (ln is not None and ln.real > lam.real):
                    continue  # not a maximum of its branch
                flat = all(q is None or abs(q - lam) <= 1e-7 * (1.0 + abs(lam)) for q in (lp, ln))
                if flat or i == 0 or i == n - 1:
                    cands.append((lam.real, g[i], g[i], g[i], lam, 0j))
                    continue
                q, tq = (ln, g[i + 1]) if ln is not None else (lp, g[i - 1])
                d = 0j if q is None else (q - lam) / (tq - g[i])
                cands.append((lam.real, g[i - 1], g[i + 1], g[i], lam, d))
        cands.sort(key=lambda c: -c[0])
        found = []  # (value, tau, root)
        pts: list = []  # point candidates kept (a flat root appears at every grid delay: once)
        todo = []
        for c in cands:
            if c[1] == c[2]:
                if any(abs(c[4] - q) <= 1e-3 * (1.0 + abs(q)) for q in pts):
                    continue
                pts.append(c[4])
            todo.append(c)
        for _, lo, hi, t0, lam, d in todo[: 3 * self.n_peaks]:
            if len(found) == self.n_peaks:
                break
            if lo == hi:
                r = self._track(loop, float(lo), lam)
                hit = (float(lo), lam if r is None else r.lam)
            else:
                hit = self._search(loop, float(lo), float(hi), float(t0), lam, d)
                if hit is None:
                    continue
            if any(abs(hit[1] - f[2]) <= 1e-6 * (1.0 + abs(f[2])) for f in found):
                continue
            found.append((hit[1].real, hit[0], hit[1]))
        if not found:  # every branch failed to track: the grid's rightmost root
            i = int(np.argmax(alpha))
            found.append((alpha[i], float(g[i]), complex(grid[i][0])))
        found.sort(key=lambda f: -f[0])
        found = found[: self.n_peaks]
        sel_tau, sel_root = [], []
        for _, t_best, lam_best in found:
            # the next distinct root at the same delay is a row too: where two roots have (nearly)
            # equal real parts the maximum is not differentiable, each root is (the m = 2 rule)
            lam2 = lam_best
            on_grid = np.flatnonzero(g == t_best)
            for est in (grid[int(on_grid[0])] if on_grid.size else self._grid_roots(loop, t_best)):
                if abs(est - lam_best) > 1e-3 * (1.0 + abs(lam_best)):
                    pol2 = self._track(loop, t_best, est)
                    lam2 = est if pol2 is None else pol2.lam
                    break
            sel_tau.append(t_best)
            sel_root.append((lam_best, lam2))
        while len(sel_tau) < self.n_peaks:
            sel_tau.append(sel_tau[0])
            sel_root.append(sel_root[0])
        taus = np.repeat(np.array(sel_tau), 2)
        roots = np.array([r for pair in sel_root for r in pair], dtype=complex)
        jac = self._rows(p, loop, taus, roots)
        self.n_evals += 1
        self._key, self._val = key, IntervalPeaks(taus, roots, roots.real, jac, alpha)
        return self._val

    def at(self, p, previous: IntervalPeaks) -> np.ndarray:
        """``d Re lambda / dp`` at ``p`` of the branches of ``previous`` at its (fixed) delays.

        For the curvature update of an SQP (the Lagrangian gradient at the new point with the
        old active set); a branch that does not track falls back to this point's own maxima.
        """
        p = np.asarray(p, dtype=float).ravel()
        loop = self._loop(p)
        roots = []
        for t, lam in zip(previous.tau, previous.roots):
            r = self._track(loop, float(t), complex(lam))
            if r is None:
                return self(p).jacobian.copy()
            roots.append(r.lam)
        return self._rows(p, loop, previous.tau, roots)
