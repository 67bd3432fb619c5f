"""Parametrised DDE scenarios and their rightmost roots with gradients.

A :class:`Scenario` maps the parameter vector ``p`` to a :class:`DDE` (a closed
loop at one speed ``V_i`` and one delay ``tau_j``). :class:`RootEvaluator` computes, for
every scenario, the ``m`` rightmost *distinct* roots (one per conjugate pair, via
:func:`asedesign.delay.rightmost_roots`) and the gradients of their real parts from
:func:`asedesign.delay.kernel.root_sensitivity`. These feed

* the constraints ``Re lambda_ij(p) <= -delta`` (one per root, so that the SQP sees the
  different branches separately rather than their nonsmooth maximum), and
* the spectral abscissa ``alpha(p) = max_ij Re lambda_ij(p)`` with the gradient of the
  active root (:meth:`RootEvaluator.abscissa`).

Sorting the roots by real part makes the ``i``-th value an order statistic: continuous in
``p`` and smooth except where two roots swap, where the gradient jumps (the SQP keeps the
``m`` rightmost roots as separate rows for that reason).

The collocation degree ``N`` is fixed during an optimisation (chosen once at the start
by the delay module's automatic rule, times a safety factor) so that the function does
not change discontinuously with ``N``; results are re-checked at a finer ``N`` afterwards.
"""
from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..delay.kernel import DDE, cluster_roots, newton_root, root_sensitivity
from ..delay.roots import real_eigenvalues, reduced_collocation_matrix, rightmost_roots
from ..errors import InputError

__all__ = ["RootEvaluator", "Scenario"]

log = logging.getLogger(__name__)


def _as_system(obj) -> DDE:
    if isinstance(obj, DDE):
        return obj
    if isinstance(obj, (tuple, list)) and len(obj) == 2:
        return DDE(np.asarray(obj[0], dtype=float), np.asarray(obj[1], dtype=float))
    raise InputError("scenario builder output", type(obj).__name__, "must be a DDE or an (A, tau) pair")


@dataclass(frozen=True)
class Scenario:
    """One closed-loop case ``p -> DDE`` (e.g. speed ``V_i``, delay ``tau_j``).

    Parameters
    ----------
    build : callable
        ``build(p) -> DDE`` or ``(A, tau)`` (``A`` of shape ``(K+1, n, n)``).
    name : str
        Label used in reports.
    affine : bool
        The builder is affine in ``p`` (true for closed loops of a controller in the
        parametrisations of :mod:`asedesign.tuning.fixed_order`): the derivatives are then
        the exact differences ``build(p + e_i) - build(p)``.
    fd_step : float
        Central-difference step for non-affine builders without ``derivative``.
    derivative : callable, optional
        ``derivative(p) -> list of DDE`` holding ``d(A, B, C, D)/dp_i``.
    performance : bool
        Whether the scenario enters the H-infinity objective.
    """

    build: Callable
    name: str = ""
    affine: bool = False
    fd_step: float = 1e-6
    derivative: Callable | None = None
    performance: bool = False
    _dcache: dict = field(default_factory=dict, init=False, repr=False, compare=False, hash=False)

    def system(self, p) -> DDE:
        """The scenario's DDE at ``p`` (the builder's output; the last two points' are kept: a DDE is
        immutable and the optimiser asks for the same point several times)."""
        p = np.asarray(p, dtype=float)
        key = (p.shape, p.tobytes())
        memo = self._dcache.setdefault("systems", {})
        sys = memo.get(key)
        if sys is None:
            sys = _as_system(self.build(p))
            if len(memo) >= 2:
                memo.pop(next(iter(memo)))
            memo[key] = sys
        return sys

    def derivatives(self, p) -> list[DDE]:
        """``d system / d p_i`` for each parameter (a list of :class:`DDE`).

        For an affine builder the derivatives do not depend on ``p``: they are computed
        once and cached.
        """
        p = np.asarray(p, dtype=float)
        if self.derivative is not None:
            return [_as_system(d) for d in self.derivative(p)]
        if self.affine and self._dcache.get("n") == p.size:
            return self._dcache["d"]
        base = self.system(p)
        out = []
        for i in range(p.size):
            e = np.zeros_like(p)
            if self.affine:
                e[i] = 1.0
                sp, sm, h2 = self.system(p + e), base, 1.0
            else:
                e[i] = self.fd_step * max(1.0, abs(p[i]))
                sp, sm, h2 = self.system(p + e), self.system(p - e), 2.0 * e[i]
            out.append(DDE((sp.A - sm.A) / h2, base.tau, (sp.B - sm.B) / h2,
                                   (sp.C - sm.C) / h2, (sp.D - sm.D) / h2))
        if self.affine:
            self._dcache.update(n=p.size, d=out, dA=np.array([d.A for d in out]))
        return out

    def dA(self, p) -> np.ndarray:
        """``d A_k / d p_i`` as one array of shape ``(n_p, K+1, n, n)`` (cached when affine)."""
        d = self.derivatives(p)
        if self.affine and "dA" in self._dcache:
            return self._dcache["dA"]
        return np.array([x.A for x in d])


def _distinct_indices(r: np.ndarray, m: int) -> np.ndarray:
    ok = np.flatnonzero(r.imag >= -1e-9 * (1.0 + np.abs(r)))
    if ok.size == 0:
        raise InputError("roots", r, "no root with a non-negative imaginary part")
    ok = ok[np.argsort(-r[ok].real, kind="stable")]
    if ok.size < m:
        ok = np.concatenate([ok, np.repeat(ok[-1:], m - ok.size)])
    return ok[:m]


@dataclass
class _Raw:
    roots: np.ndarray
    complete: bool
    N: int


@dataclass
class _Eval:
    systems: list  # per scenario DDE
    roots: list  # per scenario: (m,) complex, selected
    values: np.ndarray  # (S*m,)
    all_roots: list  # per scenario: all computed roots (clusters replaced)
    sel: list  # per scenario: indices into all_roots
    cl_grads: list  # per scenario: {index: complex gradient} for cluster roots
    complete: list
    N: list
    jac: np.ndarray | None = None


class RootEvaluator:
    """Rightmost roots of every scenario, their real parts and gradients, with a cache.

    Parameters
    ----------
    scenarios : sequence of Scenario
        Closed-loop cases.
    m : int
        Distinct rightmost roots per scenario that become separate constraints.
    N : int or sequence of int, optional
        Collocation degree per scenario (``None``: automatic rule of
        :func:`asedesign.delay.rightmost_roots` at every call -- avoid inside optimisers).
    roots_fn : callable, optional
        ``roots_fn(A, tau, count=, N=, polish=) -> object with .roots`` (default: the
        eigenvalues of :func:`asedesign.delay.roots.collocation_matrix` at fixed ``N``,
        :func:`asedesign.delay.rightmost_roots` otherwise).
    cluster_tol : float
        Relative distance below which roots are treated as a cluster (contour moments).
    track : bool
        Root tracking: start Newton from the roots of the previous evaluation instead of
        recomputing the collocation eigenvalues, with a full eigenvalue computation every
        ``full_every`` evaluations and whenever tracking fails (a root does not converge,
        moves by more than 10 %, two roots merge, or a cluster is present). Much faster for
        large loops; a root entering from the left of the tracked set is only seen at the
        next full computation, so final designs must be verified (:func:`~asedesign.tuning.result.verify_design`).
    full_every : int
        Period of the full computations when tracking.
    polish : bool
        Newton-polish the isolated collocation estimates (:func:`asedesign.delay.newton_root`).
        ``False`` uses the estimates as they are (with the calibrated ``N`` they agree with the
        polished roots to about ``1e-12`` relative on the seed wing's loops, and polishing was half
        the cost of an evaluation); clusters are still recomputed from contour moments.
    """

    def __init__(self, scenarios: Sequence[Scenario], *, m: int = 3, N=None, roots_fn=None,
                 cluster_tol: float = 1e-3, track: bool = False, full_every: int = 5, polish: bool = True):
        if len(scenarios) == 0:
            raise InputError("scenarios", scenarios, "must contain at least one scenario")
        if int(m) < 1:
            raise InputError("m", m, "must be >= 1")
        self.scenarios = list(scenarios)
        self.m = int(m)
        S = len(self.scenarios)
        self.N = [N] * S if N is None or np.isscalar(N) else list(N)
        if len(self.N) != S:
            raise InputError("N", N, f"must be one value or one per scenario ({S})")
        self._default_roots = roots_fn is None
        self.roots_fn = rightmost_roots if roots_fn is None else roots_fn
        self.cluster_tol = float(cluster_tol)
        self.polish = bool(polish)
        self.track = bool(track)
        self.full_every = max(1, int(full_every))
        self._prev: list | None = None
        self._since_full = 0
        self.n_full = 0
        self._cache: dict[bytes, _Eval] = {}
        self.n_evals = 0

    def calibrate_N(self, p, *, factor: float = 1.5, n_min: int = 16) -> list[int]:
        """Fix ``N`` per scenario from the automatic rule at ``p`` times ``factor``."""
        Ns = []
        for sc in self.scenarios:
            sys = sc.system(p)
            rr = self.roots_fn(list(sys.A), list(sys.tau), count=2 * self.m + 2)
            Ns.append(int(max(n_min, np.ceil(factor * max(int(getattr(rr, "N", n_min)), 1)))))
        self.N = Ns
        self._cache.clear()
        return Ns

    def _clusters(self, allr: np.ndarray) -> list[np.ndarray]:
        """Index groups of roots closer than ``cluster_tol (1 + |lambda|)`` (single linkage)."""
        n = allr.size
        label = np.arange(n)
        for i in range(n):
            for j in range(i + 1, n):
                if abs(allr[i] - allr[j]) <= self.cluster_tol * (1.0 + abs(allr[i])):
                    label[label == label[j]] = label[i]
        return [np.flatnonzero(label == g) for g in np.unique(label) if np.count_nonzero(label == g) >= 2]

    def _scenario_roots(self, sc: Scenario, p: np.ndarray, sys: DDE, allr: np.ndarray):
        """Polish collocation estimates: clusters by contour moments, others by Newton.

        The estimates keep their multiplicity (unlike separately polished roots, two
        estimates of a nearly double root may otherwise converge to the same root).
        """
        cl_grad: dict[int, np.ndarray] = {}
        groups = self._clusters(allr) if self.cluster_tol > 0 else []
        allr = allr.copy()
        in_cluster = np.zeros(allr.size, bool)
        for idx in groups:
            in_cluster[idx] = True
        for j in np.flatnonzero(~in_cluster) if self.polish else ():
            if allr[j].imag < 0 and np.all(np.isreal(sys.A)):
                continue
            pr = newton_root(sys.A, sys.tau, allr[j], tol=1e-13, maxiter=50)
            if abs(pr.lam - allr[j]) <= 1e-4 * (1.0 + abs(allr[j])):
                allr[j] = pr.lam
        if np.all(np.isreal(sys.A)):  # keep conjugates exact
            for j in np.flatnonzero(~in_cluster & (allr.imag < 0)):
                k = np.argmin(np.abs(allr - np.conj(allr[j])))
                allr[j] = np.conj(allr[k])
        if not groups:
            return allr, cl_grad
        dA = sc.dA(p)
        for idx in groups:
            cl = allr[idx]
            c = complex(np.mean(cl))
            if np.all(np.isreal(sys.A)) and abs(c.imag) < self.cluster_tol * (1 + abs(c)):
                c = complex(c.real, 0.0)
            spread = float(np.max(np.abs(cl - c)))
            others = np.delete(allr, idx)
            d_out = float(np.min(np.abs(others - c))) if others.size else 1.0 + abs(c)
            radius = min(0.5 * d_out, 0.1 * (1.0 + abs(c)))
            if radius <= 3.0 * spread:
                continue
            cr = cluster_roots(sys.A, sys.tau, dA, c, radius, idx.size)
            if abs(cr.count - idx.size) > 0.1:
                log.debug("cluster at %s: contour count %.3f != %d, kept Newton roots", c, cr.count, idx.size)
                continue
            order_old = np.lexsort((cl.real, cl.imag))
            order_new = np.lexsort((cr.roots.real, cr.roots.imag))
            for io, jn in zip(order_old, order_new):
                allr[idx[io]] = cr.roots[jn]
                cl_grad[int(idx[io])] = cr.gradients[jn]
        return allr, cl_grad

    def _raw_roots(self, sys: DDE, N):
        """Unpolished collocation estimates at the fixed ``N`` (polished here, see above).

        With the default ``roots_fn`` and a fixed ``N`` these are the eigenvalues of the
        delay module's collocation matrix (eqs. 54-58), the ``2 m + 2`` rightmost; the
        delay module warns that unpolished estimates are "not resolved", which is expected
        here, so its logger is quietened for a user-supplied ``roots_fn``.
        """
        if self._default_roots and N is not None:
            # same eigenvalues as the collocation matrix A_N (eq. 57), size n + N rank(A_1)
            est = real_eigenvalues(reduced_collocation_matrix(sys.A, sys.tau, int(N)))
            est = est[np.isfinite(est)]
            est = est[np.argsort(-est.real, kind="stable")][: 2 * self.m + 2]
            return _Raw(est, True, int(N))
        dl = logging.getLogger("asedesign.delay.roots")
        level = dl.level
        dl.setLevel(logging.ERROR)
        try:
            return self.roots_fn(list(sys.A), list(sys.tau), count=2 * self.m + 2, N=N, polish=False)
        finally:
            dl.setLevel(level)

    def _compute(self, p: np.ndarray, tracking: bool) -> _Eval | None:
        """Roots of every scenario at ``p``; ``None`` if tracking was asked and failed."""
        systems, roots, vals, alls, sel, grads, comp, Ns = [], [], [], [], [], [], [], []
        for k, (sc, N) in enumerate(zip(self.scenarios, self.N)):
            sys = sc.system(p)
            if tracking:
                est = self._track_roots(sys, self._prev[k])
                if est is None:
                    return None
                allr, clg = self._scenario_roots(sc, p, sys, est)
                if clg:  # a cluster appeared: recompute from the collocation
                    return None
                complete, Nk = True, N
            else:
                rr = self._raw_roots(sys, N)
                allr, clg = self._scenario_roots(sc, p, sys, np.asarray(rr.roots, dtype=complex))
                complete, Nk = bool(getattr(rr, "complete", True)), getattr(rr, "N", N)
            idx = _distinct_indices(allr, self.m)
            systems.append(sys)
            roots.append(allr[idx])
            vals.append(allr[idx].real)
            alls.append(allr)
            sel.append(idx)
            grads.append(clg)
            comp.append(complete)
            Ns.append(Nk)
        self.n_evals += 1
        if tracking:
            self._since_full += 1
        else:
            self._since_full = 0
            self.n_full += 1
        self._prev = [r.copy() for r in alls]
        return _Eval(systems, roots, np.concatenate(vals), alls, sel, grads, comp, Ns)

    def _track_roots(self, sys: DDE, prev: np.ndarray) -> np.ndarray | None:
        """Newton from the previous roots; ``None`` if tracking fails (see ``track``).

        Previous estimates that do not polish (spurious collocation eigenvalues far left,
        unresolved at this ``N``) are dropped; at least ``m + 1`` distinct roots must remain.
        """
        real = bool(np.all(np.isreal(sys.A)))
        out = []
        for lam0 in prev:
            if real and lam0.imag < 0:
                continue
            pr = newton_root(sys.A, sys.tau, lam0, tol=1e-12, maxiter=20)
            if not pr.ok or abs(pr.lam - lam0) > 0.1 * (1.0 + abs(lam0)):
                if lam0.real >= np.sort(prev.real)[::-1][min(2 * self.m - 1, prev.size - 1)]:
                    return None  # one of the rightmost roots was lost
                continue
            r = pr.lam
            r = complex(r.real, 0.0) if real and abs(r.imag) < 1e-12 * (1 + abs(r)) else r
            out.append(r)
            if real and r.imag != 0:
                out.append(r.conjugate())
        out = np.array(out, dtype=complex)
        if np.count_nonzero(out.imag >= 0) < self.m + 1:
            return None
        d = np.abs(out[:, None] - out[None, :]) + np.diag(np.full(out.size, np.inf))
        if np.min(d) < 1e-6 * (1.0 + np.max(np.abs(out))):
            return None
        return out[np.argsort(-out.real, kind="stable")]

    def _evaluate(self, p, need_jac: bool) -> _Eval:
        p = np.asarray(p, dtype=float).ravel()
        key = p.tobytes()
        ev = self._cache.get(key)
        if ev is not None and (ev.jac is not None or not need_jac):
            return ev
        if ev is None:
            tracking = self.track and self._prev is not None and self._since_full < self.full_every
            ev = self._compute(p, True) if tracking else None
            if ev is None:
                ev = self._compute(p, False)
        if need_jac and ev.jac is None:
            rows = []
            for sc, sys, allr, idx, clg in zip(self.scenarios, ev.systems, ev.all_roots, ev.sel, ev.cl_grads):
                dA = sc.dA(p)
                for j in idx:
                    j = int(j)
                    if j in clg:
                        rows.append(np.real(clg[j]))
                    else:
                        rows.append(np.real(root_sensitivity(sys.A, sys.tau, allr[j], dA)))
            ev.jac = np.array(rows)
        if len(self._cache) > 64:
            self._cache.clear()
        self._cache[key] = ev
        return ev

    def roots(self, p) -> list[np.ndarray]:
        """Distinct rightmost roots per scenario (``m`` each) [1/s]."""
        return self._evaluate(p, False).roots

    def systems(self, p) -> list[DDE]:
        """The scenarios' closed loops at ``p``."""
        return self._evaluate(p, False).systems

    def all_roots(self, p) -> list[np.ndarray]:
        """Every computed root per scenario at ``p`` (clusters replaced by their contour-moment roots) [1/s]."""
        return self._evaluate(p, False).all_roots

    def values(self, p) -> np.ndarray:
        """``Re lambda_ij`` stacked scenario by scenario, ``(S m,)`` [1/s]."""
        return self._evaluate(p, False).values.copy()

    def values_and_jacobian(self, p) -> tuple[np.ndarray, np.ndarray]:
        """``(Re lambda_ij, d Re lambda_ij / dp)`` of shapes ``(S m,)`` and ``(S m, n_p)``."""
        ev = self._evaluate(p, True)
        return ev.values.copy(), ev.jac.copy()

    def abscissa(self, p) -> tuple[float, np.ndarray]:
        """Spectral abscissa over all scenarios and the gradient of the active root."""
        ev = self._evaluate(p, True)
        i = int(np.argmax(ev.values))
        g = ev.jac[i]
        if not np.all(np.isfinite(g)):
            return float(ev.values[i]), np.full(g.size, np.nan)
        return float(ev.values[i]), g.copy()
