"""Rightmost characteristic roots of linear retarded delay differential equations.

The DDE (eq. 48)

    x'(t) = sum_k A_k x(t - tau_k),    0 = tau_0 < tau_1 < ... < tau_m,

has the characteristic matrix (eq. 49)

    T(lambda) = -lambda I + sum_k A_k exp(-lambda tau_k).

Its roots are the eigenvalues of the infinitesimal generator of the solution operator
(eqs. 50-53).  The generator is discretised by Chebyshev collocation on
``[-tau_m, 0]`` (eqs. 54-58); the eigenvalues of the collocation matrix ``A_N`` are
polished by Newton's method on ``T(lambda) v = 0`` with a bordering normalisation, so that
every reported root carries its own residual (the certificate), independent of ``N``.

Public functions: :func:`rightmost_roots`, :func:`collocation_matrix`,
:func:`reduced_collocation_matrix`, :func:`low_rank_factors`, :func:`default_N`.  The DDE
type, the characteristic matrix, Newton's method and the root sensitivities are in
:mod:`asedesign.delay.kernel`.
"""
from __future__ import annotations

import functools
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .._arrays import readonly, set_array
from ..errors import InputError
from .kernel import (
    DDE,
    RESIDUAL_TOL,
    as_dde,
    char_matrix,
    char_matrix_dlam,
    left_vector,
    newton_iterate,
    residual_scale,
)

__all__ = [
    "RightmostRoots",
    "chebyshev_nodes",
    "collocation_matrix",
    "default_N",
    "low_rank_factors",
    "real_eigenvalues",
    "real_part_bound",
    "reduced_collocation_matrix",
    "rightmost_roots",
]

log = logging.getLogger(__name__)

#: relative distance between the collocation estimate and the polished root below which the
#: collocation (for this N) is said to have resolved the root
RESOLVE_TOL = 1e-6
#: relative agreement of the polished roots at two successive N accepted as convergence in N
AGREE_TOL = 1e-7
#: relative distance within which unresolved polished roots are treated as one multiple root
CLUSTER_TOL = 1e-4
#: residual accepted for roots that are only converged in N (e.g. multiple roots)
MULTIPLE_RESIDUAL_TOL = 1e-10
#: largest collocation degree tried by the automatic N rule
N_MAX = 200
#: size ``n + N sum_k rank(A_k)`` of the dense eigenproblem (see
#: :func:`reduced_collocation_matrix`) above which ``sparse=None`` selects shift-invert
SPARSE_SIZE = 1000
#: largest dense size for the fallback when the sparse shifts do not cover the region
DENSE_MAX = 4000


# --------------------------------------------------------------------------------------
# collocation of the infinitesimal generator, eqs. (54)-(58)
# --------------------------------------------------------------------------------------
def chebyshev_nodes(N: int, tau_max: float) -> np.ndarray:
    """Chebyshev points ``theta_i = tau_max/2 (cos(i pi/N) - 1)``, i = 0..N (eq. 54) [s]."""
    i = np.arange(N + 1)
    return 0.5 * tau_max * (np.cos(i * np.pi / N) - 1.0)


def _cheb_diff(N: int, tau_max: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nodes, barycentric weights and differentiation matrix on [-tau_max, 0]."""
    x = np.cos(np.arange(N + 1) * np.pi / N)
    c = np.ones(N + 1)
    c[0] = c[-1] = 2.0
    c *= (-1.0) ** np.arange(N + 1)
    dx = x[:, None] - x[None, :]
    np.fill_diagonal(dx, 1.0)
    D = np.outer(c, 1.0 / c) / dx
    np.fill_diagonal(D, 0.0)
    np.fill_diagonal(D, -D.sum(axis=1))
    w = c / 2.0  # barycentric weights (-1)^j delta_j, delta = 1/2 at the ends (scale free)
    theta = 0.5 * tau_max * (x - 1.0)
    return theta, w, D * (2.0 / tau_max)


def _lagrange_row(theta, w, t) -> np.ndarray:
    """Values ``l_j(t)`` of the Lagrange basis on the nodes (barycentric formula)."""
    diff = t - theta
    hit = np.flatnonzero(np.abs(diff) <= 1e-14 * max(1.0, abs(t)))
    if hit.size:
        row = np.zeros(theta.size)
        row[hit[0]] = 1.0
        return row
    q = w / diff
    return q / q.sum()


def collocation_matrix(A, tau, N: int) -> np.ndarray:
    """The collocation matrix ``A_N`` of the infinitesimal generator (eqs. 56-58).

    Block row 0 is ``e_j = sum_k A_k l_j(-tau_k)`` (the splicing condition), block rows
    ``i = 1..N`` are ``g_ij = l_j'(theta_i) I_n``.

    Parameters
    ----------
    A, tau
        DDE data (see :func:`rightmost_roots`).
    N : int
        Collocation degree (N + 1 nodes).

    Returns
    -------
    numpy.ndarray
        ``(n (N+1), n (N+1))`` matrix whose eigenvalues approximate the characteristic roots.
    """
    d = as_dde(A, tau)
    if d.tau_max == 0.0:
        return np.sum(d.A, axis=0)
    N = _check_N(N)
    theta, w, D = _cheb_diff(N, d.tau_max)
    n = d.nstates
    AN = np.zeros((n * (N + 1), n * (N + 1)), dtype=d.A.dtype)
    for Ak, tk in zip(d.A, d.tau):
        l = _lagrange_row(theta, w, -tk)
        AN[:n, :] += np.kron(l[None, :], Ak)  # eq. (58), e_j
    AN[n:, :] = np.kron(D[1:, :], np.eye(n))  # eq. (58), g_ij
    return AN


def _factor(Ak: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``A_k = U V`` with ``r = rank`` columns (SVD, relative tolerance 1e-13); ``(A_k, I)`` if full."""
    n = Ak.shape[0]
    u, sv, vh = np.linalg.svd(Ak)
    r = int(np.sum(sv > 1e-13 * max(float(sv[0]) if sv.size else 0.0, 1e-300)))
    if r >= n:
        return Ak, np.eye(n)
    return u[:, :r] * sv[:r], vh[:r, :]


def low_rank_factors(A, tau) -> list[tuple[np.ndarray, np.ndarray]]:
    """``A_k = U_k V_k`` (rank-revealing SVD) of the delayed matrices, for :func:`reduced_collocation_matrix`.

    Compute once when the same matrices are used at several delays or degrees.
    """
    d = as_dde(A, tau)
    return [_factor(np.asarray(Ak)) for Ak in d.A[1:]]


@functools.lru_cache(maxsize=256)
def _reduced_structure(N: int, tau: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``D_r``, ``d_c`` and the Lagrange rows ``L`` of the reduced matrix (cached, read-only)."""
    theta, w, D = _cheb_diff(N, max(tau))
    L = np.array([_lagrange_row(theta, w, -tk) for tk in tau])
    out = (np.ascontiguousarray(D[1:, 1:]), np.ascontiguousarray(D[1:, 0]), L)
    for a in out:
        a.setflags(write=False)
    return out


def reduced_collocation_matrix(A, tau, N: int, *, factors=None) -> np.ndarray:
    """A matrix with the eigenvalues of ``A_N`` (eq. 57) of size ``n + N sum_k rank(A_k)``.

    Eliminating block rows ``1..N`` of ``A_N f = lam f`` gives
    ``(sum_k c_k(lam) A_k - lam I) f_0 = 0`` with the rational functions
    ``c_k(lam) = l_0(-tau_k) + l_r(-tau_k)^T (lam I - D_r)^-1 d_c`` (all with the same
    denominator; ``D_r = D[1:, 1:]``, ``d_c = D[1:, 0]``).  With ``A_k = U_k V_k`` (rank
    ``r_k``) the realisation ``z_k = (lam I - D_r (x) I)^-1 (d_c (x) V_k f_0)`` linearises it:

        [[sum_k l_0(-tau_k) A_k,  U_k (l_r(-tau_k)^T (x) I)],
         [(d_c (x) I) V_k,        D_r (x) I              ]].

    For eq. (47) ``rank(A_1)`` is at most the number of actuators, so the matrix is much
    smaller than ``n (N + 1)``; for full-rank ``A_k`` it has the size of ``A_N``.

    ``factors`` (from :func:`low_rank_factors` of the same matrices) skips the SVDs.
    """
    d = as_dde(A, tau)
    if d.tau_max == 0.0:
        return np.sum(d.A, axis=0)
    N = _check_N(N)
    n = d.nstates
    taus = tuple(float(t) for t in d.tau)
    Dr, dc, L = _reduced_structure(N, taus)
    K1 = d.A.shape[0]
    # np.tensordot(L[:, 0], d.A, axes=1), its dot call (same rounding) without the dispatch
    top = np.dot(L[:, 0].reshape(1, K1), d.A.reshape(K1, n * n)).reshape(n, n)
    if factors is None:
        facs = [_factor(np.asarray(Ak)) for Ak in d.A[1:]]
    else:
        facs = list(factors)
        if len(facs) != K1 - 1 or any(U.shape[0] != n or V.shape[1] != n for U, V in facs):
            raise InputError("factors", len(facs), f"must hold one (U, V) pair per delayed matrix ({K1 - 1})")
    sizes = [V.shape[0] * N for _, V in facs]
    m = n + sum(sizes)
    M = np.zeros((m, m), dtype=np.result_type(d.A.dtype, float))
    M[:n, :n] = top
    off = n
    for k, (U, V) in enumerate(facs, start=1):
        r = V.shape[0]
        KL, Kc, KD = _reduced_krons(N, taus, k, r)
        M[:n, off:off + N * r] = U @ KL
        M[off:off + N * r, :n] = Kc @ V
        M[off:off + N * r, off:off + N * r] = KD
        off += N * r
    return M


@functools.lru_cache(maxsize=1024)
def _reduced_krons(N: int, tau: tuple, k: int, r: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``l_r(-tau_k)^T (x) I_r``, ``d_c (x) I_r`` and ``D_r (x) I_r`` of :func:`reduced_collocation_matrix`
    (cached, read-only: they depend on ``N``, the delays and the rank only)."""
    Dr, dc, L = _reduced_structure(N, tau)
    Ir = np.eye(r)
    out = (np.kron(L[k, 1:][None, :], Ir), np.kron(dc[:, None], Ir), np.kron(Dr, Ir))
    for a in out:
        a.setflags(write=False)
    return out


_I = np.array(1j, dtype="F")  # the imaginary unit scipy.linalg.eig combines wr + i wi with


@functools.lru_cache(maxsize=None)
def _geev_lwork(n: int) -> int:
    """The workspace ``scipy.linalg.eig`` passes to the real ``geev`` for order ``n`` (its size query)."""
    work, info = sla.get_lapack_funcs("geev_lwork", dtype=np.float64)(n, compute_vl=0, compute_vr=0)
    if info != 0:
        raise ValueError(f"Internal work array size computation failed: {info}")
    return int(work.real)


def real_eigenvalues(M: np.ndarray) -> np.ndarray:
    """Eigenvalues of a real square matrix (overwritten): ``scipy.linalg.eigvals(M, overwrite_a=True,
    check_finite=False)``, the same LAPACK ``geev`` call with the same workspace, without its per-call
    wrappers (the collocation eigenvalues of the tuning are computed ~10^5 times)."""
    M = np.asarray(M)
    if M.ndim != 2 or M.shape[0] != M.shape[1] or M.size == 0 or M.dtype != np.float64:
        return sla.eigvals(M, overwrite_a=True, check_finite=False)
    geev = sla.get_lapack_funcs("geev", dtype=np.float64)
    wr, wi, _, _, info = geev(M, lwork=_geev_lwork(M.shape[0]), compute_vl=0, compute_vr=0, overwrite_a=1)
    if info < 0:
        raise ValueError(f"illegal value in argument {-info} of internal geev")
    if info > 0:
        raise np.linalg.LinAlgError(f"eig algorithm (geev) did not converge (only eigenvalues with order >= {info} "
                                    "have converged)")
    return wr + _I * wi


def _check_N(N) -> int:
    try:
        Ni = int(N)
    except (TypeError, ValueError):
        raise InputError("N", N, "must be an integer >= 2") from None
    if Ni != N or Ni < 2:
        raise InputError("N", N, "must be an integer >= 2")
    return Ni


# --------------------------------------------------------------------------------------
# shift-invert solver exploiting the structure of A_N (n x n factorisation only)
# --------------------------------------------------------------------------------------
class _ShiftInvert:
    """Solve ``(A_N - sigma I) f = y`` with one n x n LU (Schur complement on block 0).

    Rows 1..N: ``d_c f_0 + (D_r - sigma I) F = Y`` give ``F = M (Y - d_c f_0)`` with
    ``M = (D_r - sigma I)^-1`` (N x N); row 0 then gives
    ``S f_0 = y_0 - sum_j e_j (M Y)_j`` with ``S = sum_k c_k A_k - sigma I`` (an
    approximation of ``T(sigma)``), ``c_k = l_0(-tau_k) - sum_j l_j(-tau_k) (M d_c)_j``.
    """

    def __init__(self, d: DDE, N: int, sigma: complex):
        theta, w, D = _cheb_diff(N, d.tau_max)
        self.n, self.N = d.nstates, N
        Dr = D[1:, 1:].astype(complex) - sigma * np.eye(N)
        dc = D[1:, 0]
        self.lu_r = sla.lu_factor(Dr)
        m = sla.lu_solve(self.lu_r, dc.astype(complex))
        L = np.array([_lagrange_row(theta, w, -tk) for tk in d.tau])  # (m+1, N+1)
        self.L = L
        c = L[:, 0] - L[:, 1:] @ m
        S = np.tensordot(c, d.A, axes=1).astype(complex) - sigma * np.eye(self.n)
        self.lu_s = sla.lu_factor(S)
        self.m = m
        self.A = d.A
        self.sigma = sigma

    def solve(self, y):
        n, N = self.n, self.N
        y = np.asarray(y).reshape(N + 1, n)
        MY = sla.lu_solve(self.lu_r, y[1:].astype(complex))  # (N, n)
        # sum_j e_j (MY)_j = sum_k A_k (sum_j L[k, j+1] MY_j)
        rhs = y[0] - sum(Ak @ (self.L[k, 1:] @ MY) for k, Ak in enumerate(self.A))
        f0 = sla.lu_solve(self.lu_s, rhs)
        F = MY - np.outer(self.m, f0)
        return np.concatenate([f0, F.ravel()])


def _relevant_modulus(d: DDE, count: int) -> float:
    """Largest modulus among the ``2 count`` rightmost eigenvalues of ``sum A_k`` and ``A_0``.

    These are the roots at ``tau = 0`` and the undelayed part; the rightmost roots of the DDE
    grow out of them (and out of infinity, which the a-posteriori check covers).
    """
    rho = 0.0
    for M in (np.sum(d.A, axis=0), d.A[0]):
        ev = np.linalg.eigvals(M)
        ev = ev[np.argsort(-ev.real)][: 2 * count]
        if ev.size:
            rho = max(rho, float(np.max(np.abs(ev))))
    return rho


def real_part_bound(d: DDE) -> tuple[float, np.ndarray, np.ndarray]:
    """Upper bound ``beta`` on the real part of every root, and the balanced matrices.

    With a diagonal similarity ``D`` (``scipy.linalg.matrix_balance`` of ``sum |A_k|``),
    ``lam v = sum D^-1 A_k D e^(-lam tau_k) v`` gives
    ``Re lam <= mu(A_0') + sum_k ||A_k'|| e^(-Re lam tau_k)`` (``mu`` the logarithmic
    2-norm), whose right side decreases in ``Re lam``: ``beta`` is the fixed point.
    Returns ``beta`` and the 2-norms of the balanced matrices.
    """
    absum = np.sum(np.abs(d.A), axis=0)
    try:
        _, (scale, _) = sla.matrix_balance(absum, permute=False, separate=True)
    except (ValueError, np.linalg.LinAlgError):  # pragma: no cover
        scale = np.ones(d.nstates)
    Ab = d.A * (1.0 / scale)[None, :, None] * scale[None, None, :]
    mu = float(np.max(np.linalg.eigvalsh(0.5 * (Ab[0] + Ab[0].conj().T))))
    nb = np.array([np.linalg.norm(a, 2) for a in Ab])
    mu0 = float(np.max(np.linalg.eigvalsh(0.5 * (d.A[0] + d.A[0].conj().T))))
    n0 = np.array([np.linalg.norm(a, 2) for a in d.A])
    if mu0 + n0[1:].sum() < mu + nb[1:].sum():
        mu, nb = mu0, n0

    def f(x):
        with np.errstate(over="ignore"):  # exp(-x tau) = inf for x << 0 and large tau: f = -inf
            return x - mu - float(np.sum(nb[1:] * np.exp(-x * d.tau[1:])))

    # f(mu - 1) < 0 always; at any x > max(mu + sum nb, 0), f(x) > 0 since exp(-x tau) <= 1.
    # (An upper end taken from exp(-lo tau) overflows for long delays.)
    lo = mu - 1.0
    hi = max(mu + float(np.sum(nb[1:])), 0.0) + 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f(mid) > 0:
            hi = mid
        else:
            lo = mid
    return hi, nb


def _sparse_multishift(d: DDE, N: int, k: int, sigma: complex, rho: float, count: int,
                       max_shifts: int = 40) -> tuple[np.ndarray, bool, int]:
    """Eigenvalues of ``A_N`` from shift-invert Arnoldi at several shifts, with a coverage test.

    Every shift returns the ``k`` eigenvalues nearest to it, so the disk through the farthest
    of them contains no other eigenvalue of ``A_N``.  The region that must be covered is
    the rectangle ``alpha_c <= Re <= beta``, ``0 <= Im <= H`` (both half-planes for complex
    data), where ``alpha_c`` is the real part of the ``count``-th rightmost eigenvalue found
    so far, ``beta`` the bound of :func:`real_part_bound` and ``H`` the smaller of the
    modulus bound ``sum ||A_k'|| e^(-alpha_c tau_k) + ...`` and the modulus that the collocation
    of degree N resolves (``(N - 6) / (0.8 tau_max)``, inverse of :func:`default_N`, at least
    ``1.25 rho + 1/tau_max``).  New shifts go to the rightmost uncovered point of a grid on
    the rectangle until it is covered or ``max_shifts`` is reached.

    Returns the distinct eigenvalues found, whether the rectangle is covered, and the number
    of shifts.
    """
    beta, nb = real_part_bound(d)
    H_res = max(1.25 * rho + 1.0 / d.tau_max, max(N - 6, 4) / (0.8 * d.tau_max))
    disks: list[tuple[complex, float]] = []
    vals_all = np.zeros(0, complex)
    shift = complex(sigma)
    covered = False
    nshift = 0
    for nshift in range(1, max_shifts + 1):
        vals, partial = _sparse_eigs(d, N, k, shift)
        if vals.size == 0:
            vals = np.zeros(0, complex)
            radius = 0.0
        elif partial:
            # not all k nearest converged: only the nearest converged value bounds the disk
            radius = float(np.min(np.abs(vals - shift)))
        else:
            radius = float(np.max(np.abs(vals - shift)))
        disks.append((shift, radius * (1 - 1e-9)))
        vals_all = np.concatenate([vals_all, _new_only(vals_all, vals)])
        if vals_all.size == 0:
            break
        # current count-th rightmost (counting conjugates for real data)
        re = np.sort(vals_all.real)[::-1]
        alpha_c = re[min(count, re.size) - 1] if re.size >= count else float(np.min(re)) - 1.0
        alpha_c = min(alpha_c, beta)
        H_true = float(np.sum(nb * np.exp(-alpha_c * d.tau))) + abs(alpha_c)
        H = min(H_true, H_res)
        lo_im = -H if not d.is_real else 0.0
        xs = np.linspace(alpha_c, beta, 41)
        ys = np.linspace(lo_im, H, 161)
        P = xs[None, :] + 1j * ys[:, None]
        inside = np.zeros(P.shape, bool)
        for c, r in disks:
            inside |= np.abs(P - c) <= r
        if np.all(inside):
            covered = True
            break
        # next shift: the rightmost uncovered grid point (smallest |Im| among ties)
        unc = P[~inside]
        best = np.lexsort((np.abs(unc.imag), -unc.real))[0]
        shift = complex(unc[best])
    return vals_all, covered, nshift


def _new_only(old: np.ndarray, vals: np.ndarray) -> np.ndarray:
    """Values of ``vals`` not already in ``old`` (the same eigenvalue seen from an earlier,
    overlapping disk); repeated values within one shift (multiple eigenvalues) are kept."""
    if old.size == 0:
        return vals
    d = np.min(np.abs(vals[:, None] - old[None, :]), axis=1)
    return vals[d > 1e-11 * (1 + np.abs(vals))]


def _sparse_eigs(d: DDE, N: int, k: int, sigma: complex) -> tuple[np.ndarray, bool]:
    """The ``k`` eigenvalues of ``A_N`` nearest ``sigma`` and whether ARPACK stopped early."""
    from scipy.sparse.linalg import LinearOperator, eigs

    n = d.nstates
    size = n * (N + 1)
    k = min(k, size - 2)
    si = _ShiftInvert(d, N, sigma)
    op = LinearOperator((size, size), matvec=si.solve, dtype=complex)
    _, _, D = _cheb_diff(N, d.tau_max)
    L = si.L
    Dk = np.kron(D[1:, :], np.eye(n))

    def mv(f):
        f = np.asarray(f).ravel()
        F = f.reshape(N + 1, n)
        top = sum(Ak @ (L[kk] @ F) for kk, Ak in enumerate(d.A))
        return np.concatenate([top, Dk @ f])

    Aop = LinearOperator((size, size), matvec=mv, dtype=complex)
    from scipy.sparse.linalg import ArpackNoConvergence

    try:
        vals = eigs(Aop, k=k, sigma=sigma, OPinv=op, which="LM", return_eigenvectors=False,
                    tol=1e-14, maxiter=3000)
        return np.asarray(vals), False
    except ArpackNoConvergence as exc:
        # keep the converged Ritz values; the caller treats the disk as (almost) empty
        return np.asarray(exc.eigenvalues), True


# --------------------------------------------------------------------------------------
# the public driver
# --------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class RightmostRoots:
    """Rightmost characteristic roots of a retarded DDE.

    Attributes
    ----------
    roots : numpy.ndarray
        ``(count,)`` complex roots [1/s], sorted by decreasing real part (conjugate pairs
        adjacent, positive imaginary part first).  The last root may lack its conjugate.
    residuals : numpy.ndarray
        Relative Newton residual ``||T(lam) v|| / (|lam| + sum ||A_k|| |e^(-lam tau_k)|)``.
    right_vectors : numpy.ndarray
        ``(n, count)`` right null vectors ``T(lam) v = 0``, unit 2-norm, largest entry real.
    left_vectors : numpy.ndarray
        ``(n, count)`` left null vectors ``u^H T(lam) = 0`` scaled so that
        ``u^H T'(lam) v = 1`` with ``T' = -I - sum tau_k A_k e^(-lam tau_k)``; then a
        perturbation ``dT`` moves the root by ``dlam = -u^H dT v`` (see :func:`root_derivative`).
    estimates : numpy.ndarray
        The collocation eigenvalues the roots were polished from.
    N : int
        Collocation degree finally used.
    converged : numpy.ndarray
        Bool per root: Newton residual below ``RESIDUAL_TOL`` and the collocation at this
        ``N`` resolved the root (``|estimate - root| <= RESOLVE_TOL (1 + |root|)``).
    complete : bool
        True when every root is converged and no unresolved collocation eigenvalue lies to
        the right of the last reported root (i.e. nothing to the right can be missing at this
        resolution).
    method : str
        ``"dense"``, ``"sparse"`` or ``"ode"`` (all delays zero).
    sigma : complex
        Shift used by the sparse solver (``nan`` for dense).
    """

    roots: np.ndarray
    residuals: np.ndarray
    right_vectors: np.ndarray
    left_vectors: np.ndarray
    estimates: np.ndarray
    N: int
    converged: np.ndarray
    complete: bool
    method: str
    sigma: complex = complex("nan")

    def __post_init__(self):
        c = self.roots.shape[0] if hasattr(self.roots, "shape") else len(self.roots)
        set_array(self, "roots", readonly(self.roots, name="roots", shape=(c,), dtype=complex))
        set_array(self, "residuals", readonly(self.residuals, name="residuals", shape=(c,), finite=False))
        set_array(self, "right_vectors", readonly(self.right_vectors, name="right_vectors", shape=(None, c), dtype=complex, finite=False))
        set_array(self, "left_vectors", readonly(self.left_vectors, name="left_vectors", shape=(None, c), dtype=complex, finite=False))
        set_array(self, "estimates", readonly(self.estimates, name="estimates", shape=(c,), dtype=complex, finite=False))
        set_array(self, "converged", readonly(self.converged, name="converged", shape=(c,), dtype=bool))

    @property
    def spectral_abscissa(self) -> float:
        """Real part of the rightmost root [1/s]."""
        return float(self.roots[0].real)

    @property
    def stable(self) -> bool:
        """True when the rightmost root has a negative real part."""
        return self.spectral_abscissa < 0

    @property
    def max_residual(self) -> float:
        return float(np.max(self.residuals)) if self.residuals.size else 0.0


def default_N(tau_max: float, rho: float = 0.0, *, digits: float = 6.0) -> int:
    """A-priori collocation degree for roots of modulus up to ``rho`` [1/s].

    Chebyshev interpolation of ``exp(lam theta)`` on ``[-tau_max, 0]`` converges once
    ``N`` exceeds about ``e |lam| tau_max / 4``; ``digits`` extra nodes buy the accuracy.
    Measured on ``x' = -x(t - 1)``: the collocation eigenvalue of a root of modulus ``rho``
    has relative error 1e-6 at about ``N = 0.75 rho tau_max + 5``.  The rule is
    ``N = max(10, ceil(0.8 rho tau_max + digits))`` (checked a posteriori).
    """
    return int(max(10, math.ceil(0.8 * rho * tau_max + digits)))


def rightmost_roots(
    A: Sequence,
    tau: Sequence[float],
    *,
    count: int = 10,
    N: int | None = None,
    polish: bool = True,
    sparse: bool | None = None,
    sigma: complex | None = None,
    neutral: Sequence | None = None,
) -> RightmostRoots:
    """Rightmost characteristic roots of ``x'(t) = sum_k A_k x(t - tau_k)`` (eqs. 48-58).

    Parameters
    ----------
    A : sequence of (n, n) array_like
        Coefficient matrices ``A_k`` [1/s]; ``A[0]`` multiplies ``x(t)`` (may be zero).
    tau : sequence of float
        Matching delays [s], first 0, all >= 0.
    count : int
        Number of roots returned (conjugates count separately).
    N : int, optional
        Collocation degree.  Default: the automatic rule -- start from
        :func:`default_N` with the modulus of the ``tau = 0`` eigenvalues, then raise ``N``
        (to at least ``1.25 N`` and to :func:`default_N` of the largest root found, up
        to ``N_MAX``) until all ``count`` roots are resolved and no
        unresolved eigenvalue lies to their right.  A given ``N`` is used as is (the
        ``converged`` flags still report the check).
    polish : bool
        Newton-polish every root (needed for residuals and vectors; ``False`` returns the
        collocation eigenvalues with residuals evaluated at a null vector estimate).
    sparse : bool, optional
        Use the structured shift-invert Arnoldi solver (``scipy.sparse.linalg.eigs`` with an
        ``n x n`` factorisation per shift) instead of the dense eigenvalue solver; default:
        sparse when the dense size exceeds ``SPARSE_SIZE``.  The sparse solver returns the eigenvalues
        closest to ``sigma``, from which the rightmost are taken.  The dense solver computes
        the eigenvalues of :func:`reduced_collocation_matrix` (those of ``A_N`` of eq. 57,
        size ``n + N sum rank(A_k)`` instead of ``n (N + 1)``).
    sigma : complex, optional
        Shift for the sparse solver [1/s] (default: 0).
    neutral : sequence of (n, n) array_like, optional
        Coefficients of ``x'(t - tau_k)``; accepted only if all zero (retarded DDEs only).

    Returns
    -------
    RightmostRoots

    Raises
    ------
    InputError
        Bad DDE data (see :func:`as_dde`) or bad options.
    """
    d = as_dde(A, tau, neutral=neutral)
    try:
        count_i = int(count)
    except (TypeError, ValueError):
        raise InputError("count", count, "must be a positive integer") from None
    if count_i != count or count_i < 1:
        raise InputError("count", count, "must be a positive integer")
    n = d.nstates
    norms = np.array([np.linalg.norm(a, 2) for a in d.A])
    if d.tau_max == 0.0:
        return _ode_roots(d, count_i, norms)
    if N is not None:
        N = _check_N(N)
    auto = N is None
    rho0 = _relevant_modulus(d, count_i)
    if auto:
        N = default_N(d.tau_max, rho0)
    rsum = sum(_factor(np.asarray(Ak))[1].shape[0] for Ak in d.A[1:])

    def dense_size(N):
        return n + N * rsum

    if sparse is None:
        use_sparse = dense_size(N) > SPARSE_SIZE
    else:
        use_sparse = bool(sparse)
    sig = complex(0.0 if sigma is None else sigma)
    prev = None
    while True:
        covered = True
        if use_sparse:
            k = min(max(2 * count_i + 10, 20), n * (N + 1) - 2)
            est, covered, _ = _sparse_multishift(d, N, k, sig, rho0, count_i)
            if not covered and sparse is None and dense_size(N) <= DENSE_MAX:
                log.info("rightmost_roots: shift disks do not cover the search region; dense at N = %d", N)
                use_sparse = False
                covered = True
        if not use_sparse:
            est = sla.eigvals(reduced_collocation_matrix(d, None, N), overwrite_a=True, check_finite=False)
        res = _select_and_polish(d, norms, est, count_i, N, polish)
        if not covered:
            res.complete = False
        if not auto or res.complete or N >= N_MAX:
            break
        if prev is not None and polish and prev.roots.size == res.roots.size:
            # convergence in N: the polished roots did not move when N grew (this covers
            # multiple roots, whose collocation estimates converge only like eps^(1/m))
            agree = np.abs(prev.roots - res.roots) <= AGREE_TOL * (1.0 + np.abs(res.roots))
            if np.all(agree):
                ok = res.residuals < MULTIPLE_RESIDUAL_TOL
                res.converged = ok
                res.complete = bool(np.all(ok))
                break
        prev = res
        rho = float(np.max(np.abs(res.roots))) if res.roots.size else 0.0
        N = min(N_MAX, max(int(math.ceil(1.25 * N)), default_N(d.tau_max, rho)))
        if not use_sparse and sparse is None and dense_size(N) > SPARSE_SIZE:
            use_sparse = True
    if not res.complete:
        log.warning("rightmost_roots: not all roots resolved at N = %d (max residual %.2e)", N, res.max_residual)
    return RightmostRoots(
        roots=res.roots, residuals=res.residuals, right_vectors=res.right_vectors,
        left_vectors=res.left_vectors, estimates=res.estimates, N=N, converged=res.converged,
        complete=res.complete, method="sparse" if use_sparse else "dense",
        sigma=sig if use_sparse else complex("nan"),
    )


def _ode_roots(d: DDE, count: int, norms) -> RightmostRoots:
    M = np.sum(d.A, axis=0)
    w, vl, vr = sla.eig(M, left=True, right=True)
    order = _order(w)
    order = order[:count]
    w = w[order]
    vr = vr[:, order]
    vl = vl[:, order]
    n = M.shape[0]
    U = np.zeros((n, w.size), complex)
    V = np.zeros((n, w.size), complex)
    res = np.zeros(w.size)
    for i, lam in enumerate(w):
        v = _phase(vr[:, i] / np.linalg.norm(vr[:, i]))
        V[:, i] = v
        u = vl[:, i]
        den = u.conj() @ (-v)
        U[:, i] = u / np.conj(den)
        res[i] = np.linalg.norm(char_matrix(d.A, d.tau, lam) @ v) / residual_scale(d.tau, norms, lam)
    conv = res < RESIDUAL_TOL
    return RightmostRoots(w, res, V, U, w.copy(), 0, conv, bool(np.all(conv)), "ode")


def _order(w):
    """Indices sorting by decreasing real part, conjugates adjacent (positive imag first)."""
    re = np.round(w.real, 12)
    return np.lexsort((-w.imag, -re))


def _phase(v):
    j = np.argmax(np.abs(v))
    return v * np.exp(-1j * np.angle(v[j]))


@dataclass
class _Sel:
    roots: np.ndarray
    residuals: np.ndarray
    right_vectors: np.ndarray
    left_vectors: np.ndarray
    estimates: np.ndarray
    converged: np.ndarray
    complete: bool

    @property
    def max_residual(self):
        return float(np.max(self.residuals)) if self.residuals.size else 0.0


def _select_and_polish(d: DDE, norms, est, count, N, polish) -> _Sel:
    A, tau = d.A, d.tau
    n = d.nstates
    est = est[np.isfinite(est)]
    real = d.is_real
    if real:
        # one representative per conjugate pair; (nearly) real eigenvalues become real
        isreal = np.abs(est.imag) <= 1e-9 * (1.0 + np.abs(est))
        est = np.where(isreal, est.real + 0j, est)
        cand = est[(est.imag > 0) | isreal]
    else:
        cand = est
    cand = cand[np.argsort(-cand.real, kind="stable")]
    # polish enough candidates to cover `count` roots plus a margin
    npol = min(cand.size, count + max(4, count // 2))
    found: list[list] = []  # [lam, v, residual, estimate, resolved]
    failed: list[complex] = []  # estimates whose Newton iteration did not reach a root
    for lam0 in cand[:npol]:
        lam0 = complex(lam0)
        if polish:
            p = newton_iterate(A, tau, norms, lam0, real=real and lam0.imag == 0)
            lam, v, r = p.lam, p.v, p.residual
            # a diverged Newton iteration may end at a huge (or non-finite) lam whose complex abs()
            # overflows: treat it as a failed estimate, like a large residual
            if not (max(abs(lam.real), abs(lam.imag)) < 1e150):
                failed.append(lam0)
                continue
            if real and lam.imag != 0 and abs(lam.imag) <= 1e-10 * (1 + abs(lam)) and r < MULTIPLE_RESIDUAL_TOL:
                q = newton_iterate(A, tau, norms, complex(lam.real), v0=v, real=True)
                if q.residual <= r:
                    lam, v, r = q.lam, q.v, q.residual
            if not (r < MULTIPLE_RESIDUAL_TOL) and real and lam0.imag == 0:
                # a real estimate may be one of a complex pair that a coarse collocation splits into two
                # real eigenvalues, out of reach of the real Newton iteration: retry off the real axis
                # (hypothesis seed 825: -0.371 and -0.656 at N = 14 are the pair -0.436 +- 0.206j)
                q = newton_iterate(A, tau, norms, complex(lam0.real, 1e-2 * (1.0 + abs(lam0))))
                if q.residual < MULTIPLE_RESIDUAL_TOL and max(abs(q.lam.real), abs(q.lam.imag)) < 1e150:
                    lam, v, r = q.lam, q.v, q.residual
            if not (r < MULTIPLE_RESIDUAL_TOL):
                failed.append(lam0)
                continue
            if real and lam.imag < 0:
                lam, v = lam.conjugate(), v.conj()
        else:
            lam = lam0
            _, _, vh = np.linalg.svd(char_matrix(A, tau, lam))
            v = vh[-1].conj()
            r = float(np.linalg.norm(char_matrix(A, tau, lam) @ v) / residual_scale(tau, norms, lam))
        resolved = abs(lam - lam0) <= RESOLVE_TOL * (1.0 + abs(lam))
        near0 = abs(lam0 - lam) <= CLUSTER_TOL * (1.0 + abs(lam))
        for f in found:  # deduplicate (two estimates polished onto the same root)
            if abs(lam - f[0]) <= 1e-9 * (1.0 + abs(lam)):
                if (near0 and abs(f[3] - f[0]) <= CLUSTER_TOL * (1.0 + abs(lam))
                        and not _simple_root(A, tau, norms, f[0])):
                    # two nearby estimates, one multiple (defective or semisimple) root:
                    # kept for the cluster treatment in _merge_clusters
                    continue
                if abs(lam0 - f[0]) < abs(f[3] - f[0]):
                    f[3] = lam0
                f[4] = f[4] or resolved
                break
        else:
            found.append([lam, v, r, lam0, resolved])
    items = []
    for lam, v, r, lam0, resolved in found:  # expand conjugates
        items.append((lam, v, r, lam0, resolved))
        if real and lam.imag != 0:
            items.append((lam.conjugate(), v.conj(), r, lam0.conjugate(), resolved))
    items = _merge_clusters(A, tau, norms, items, real)
    lams = np.array([it[0] for it in items], dtype=complex)
    items = [items[i] for i in _order(lams)] if items else []
    sel = items[:count]
    roots = np.array([it[0] for it in sel], dtype=complex)
    V = np.zeros((n, len(sel)), complex)
    U = np.zeros((n, len(sel)), complex)
    for i, it in enumerate(sel):
        v = _phase(it[1])
        V[:, i] = v
        U[:, i] = left_vector(A, tau, it[0], v)
    res = np.array([it[2] for it in sel], dtype=float)
    ests = np.array([it[3] for it in sel], dtype=complex)
    conv = np.array([(it[2] < (MULTIPLE_RESIDUAL_TOL if len(it) > 5 else RESIDUAL_TOL)) and it[4] for it in sel], dtype=bool)
    complete = bool(len(sel) == count and np.all(conv))
    if complete:
        # nothing unexplained to the right of the last reported root
        last = roots[-1].real - 1e-9 * (1 + abs(roots[-1]))
        if any(f.real > last for f in failed):
            complete = False
        if any((not it[4]) and (it[0].real > last or it[3].real > last) for it in items[count:]):
            complete = False
        if npol < cand.size and cand[npol].real > last:
            complete = False
    return _Sel(roots, res, V, U, ests, conv, complete)


def _simple_root(A, tau, norms, lam) -> bool:
    """True when ``lam`` is a simple root: geometric multiplicity 1 and ``u^H T' v != 0``."""
    with np.errstate(all="ignore"):
        T = char_matrix(A, tau, lam)
        U, sv, Vh = np.linalg.svd(T)
        if sv.size >= 2 and sv[-2] < 1e-8 * residual_scale(tau, norms, lam):
            return False  # semisimple multiple root
        dT = char_matrix_dlam(A, tau, lam)
        dscale = 1.0 + float(np.sum(tau * norms * np.exp(-lam.real * tau)))
        val = abs(U[:, -1].conj() @ dT @ Vh[-1].conj()) / dscale
    return bool(val > 1e-6)


def _merge_clusters(A, tau, norms, items, real):
    """Replace clusters of unresolved roots by a multiple root (the cluster mean).

    Near an m-fold root the collocation eigenvalues split into m values at distance
    ~eps^(1/m) and Newton stagnates at that distance, so the individual values are neither
    resolved nor accurate -- but the *mean* of the m collocation eigenvalues is well
    conditioned.  Items whose polished roots lie within ``CLUSTER_TOL (1 + |lam|)`` of each
    other (single linkage) form a cluster when at least one of them is unresolved; the
    members whose estimates also lie in the cluster count its multiplicity ``m``, and the
    cluster is reported as the mean of their estimates repeated ``m`` times (members
    polished from far estimates are duplicates and dropped).  The cluster is resolved when
    that mean agrees with the mean of the polished values to ``CLUSTER_TOL``.
    """
    if len(items) < 2:
        return items
    lam = np.array([it[0] for it in items], dtype=complex)
    used = np.zeros(len(items), bool)
    out = []
    for i in range(len(items)):
        if used[i]:
            continue
        grp = [i]
        used[i] = True
        k = 0
        while k < len(grp):
            g = grp[k]
            near = np.flatnonzero(~used & (np.abs(lam - lam[g]) <= CLUSTER_TOL * (1 + abs(lam[g]))))
            used[near] = True
            grp.extend(int(j) for j in near)
            k += 1
        coincide = any(abs(lam[a] - lam[b]) <= 1e-9 * (1 + abs(lam[a])) for a in grp for b in grp if a < b)
        if len(grp) == 1 or (all(items[g][4] for g in grp) and not coincide):
            out.extend(items[g] for g in grp)
            continue
        pol_mean = np.mean(lam[grp])
        members = [g for g in grp if abs(items[g][3] - pol_mean) <= CLUSTER_TOL * (1 + abs(pol_mean))]
        if not members:
            out.extend(items[g] for g in grp)
            continue
        est_mean = complex(np.mean([items[g][3] for g in members]))
        if all(items[g][4] for g in members) and coincide:
            # semisimple multiple root: the polished value is accurate
            est_mean = complex(pol_mean)
        if real and abs(est_mean.imag) <= CLUSTER_TOL * (1 + abs(est_mean)) and len(members) > 1:
            # a real multiple root (its estimates come in conjugate pairs + real ones)
            ims = np.array([items[g][3].imag for g in members])
            if abs(ims.sum()) <= 1e-9 * (1 + abs(est_mean)):
                est_mean = complex(est_mean.real, 0.0)
        mean_pol_members = np.mean(lam[members])
        resolved = abs(est_mean - mean_pol_members) <= CLUSTER_TOL * (1 + abs(est_mean))
        with np.errstate(all="ignore"):
            T = char_matrix(A, tau, est_mean)
            _, sv, vh = np.linalg.svd(T)
        v = vh[-1].conj()
        r = float(sv[-1] / residual_scale(tau, norms, est_mean))
        for g in members:
            out.append((est_mean, v, r, items[g][3], bool(resolved), len(members)))
    return out
