"""First-order sensitivity of a characteristic root of a retarded DDE.

For ``x'(t) = sum_k A_k(p) x(t - tau_k)`` the characteristic matrix is

    T(lambda; p) = -lambda I + sum_k A_k(p) exp(-tau_k lambda)            # eq. (49)

and a simple root ``lambda`` with right and left null vectors ``T v = 0``, ``u^H T = 0``
moves with a parameter ``p`` as (implicit-function theorem on the eigen-triple)

    d lambda / d p = - u^H (dT/dp) v / (u^H T'(lambda) v),
    T'(lambda)     = -I - sum_k tau_k A_k exp(-tau_k lambda),
    dT/dp          = sum_k (dA_k/dp) exp(-tau_k lambda),
    dT/d tau_k     = -lambda A_k exp(-tau_k lambda).

The denominator ``u^H T' v`` vanishes at a multiple (non-semisimple) root: the
derivative is then unbounded, which is exactly why the spectral abscissa is
non-Lipschitz at the optima of :mod:`asedesign.tuning.nonsmooth`.

The null vectors are taken from the SVD of ``T(lambda)`` (smallest singular triplet),
which fixes the convention ``u^H T = 0`` independently of any eigen-solver.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = [
    "ClusterRoots",
    "ClusterSensitivity",
    "PolishedRoot",
    "as_dde",
    "char_matrix",
    "char_matrix_dlam",
    "cluster_roots",
    "cluster_sensitivity",
    "delay_sensitivity",
    "null_vectors",
    "polish_root",
    "root_sensitivity",
]

log = logging.getLogger(__name__)


def as_dde(A, tau) -> tuple[np.ndarray, np.ndarray]:
    """Validate a DDE ``x' = sum_k A_k x(t - tau_k)``.

    Parameters
    ----------
    A : sequence of (n, n) array_like
        Coefficient matrices ``A_0 .. A_K`` (a 3-d array is accepted).
    tau : sequence of float
        Delays [s], one per matrix, all ``>= 0`` (``tau[0] = 0`` for the undelayed term).

    Returns
    -------
    (A, tau) : (numpy.ndarray of shape (K+1, n, n), numpy.ndarray of shape (K+1,))
    """
    try:
        Arr = np.asarray(A, dtype=float)
    except (TypeError, ValueError):
        raise InputError("A", A, "must be a sequence of equal-size square real matrices") from None
    if Arr.ndim == 2:
        Arr = Arr[None]
    if Arr.ndim != 3 or Arr.shape[1] != Arr.shape[2] or Arr.shape[1] == 0:
        raise InputError("A", f"array of shape {Arr.shape}", "must have shape (K+1, n, n) with n >= 1")
    if not np.all(np.isfinite(Arr)):
        raise InputError("A", "non-finite entries", "all entries must be finite")
    t = np.atleast_1d(np.asarray(tau, dtype=float))
    if t.shape != (Arr.shape[0],):
        raise InputError("tau", tau, f"must have one delay per matrix ({Arr.shape[0]})")
    if not np.all(np.isfinite(t)) or np.any(t < 0):
        raise InputError("tau", tau, "delays must be finite and >= 0")
    return Arr, t


def char_matrix(A: np.ndarray, tau: np.ndarray, lam: complex) -> np.ndarray:
    """``T(lambda) = -lambda I + sum_k A_k exp(-tau_k lambda)`` (eq. 49); arrays from :func:`as_dde`."""
    n = A.shape[1]
    e = np.exp(-tau * lam)
    out = -lam * np.eye(n) + e[0] * A[0]
    for k in range(1, e.size):
        out += e[k] * A[k]
    return out


def char_matrix_dlam(A: np.ndarray, tau: np.ndarray, lam: complex) -> np.ndarray:
    """``T'(lambda) = -I - sum_k tau_k A_k exp(-tau_k lambda)``."""
    n = A.shape[1]
    e = -tau * np.exp(-tau * lam)
    out = -np.eye(n) + e[0] * A[0]
    for k in range(1, e.size):
        out += e[k] * A[k]
    return out


def null_vectors(T: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Left/right approximate null vectors of a square matrix from its SVD.

    Returns
    -------
    u, v : numpy.ndarray
        Unit vectors with ``u^H T = s v^H`` and ``T v = s u`` for the smallest singular
        value ``s``.
    s : float
        Smallest singular value (0 at an exact root).
    """
    U, S, Vh = np.linalg.svd(T)
    return U[:, -1], Vh[-1].conj(), float(S[-1])


@dataclass(frozen=True)
class PolishedRoot:
    """A Newton-polished characteristic root.

    Attributes
    ----------
    root : complex
        The root [1/s].
    residual : float
        Relative residual ``||T v|| / (|lambda| + sum ||A_k|| |e^(-lambda tau_k)|)``.
    iterations : int
        Newton steps taken.
    converged : bool
        Whether the residual is below the delay module's ``RESIDUAL_TOL``.
    """

    root: complex
    residual: float
    iterations: int
    converged: bool


def polish_root(A, tau, lam0: complex, *, tol: float = 1e-13, max_iter: int = 50) -> PolishedRoot:
    """Newton-polish an approximate root with the delay module's bordered Newton method.

    A thin wrapper of :func:`asedesign.delay.newton_root` (unknowns ``(v, lambda)``,
    equations ``T(lambda) v = 0``, ``c^H v = 1``), so that the tuning and the delay module
    polish roots with one implementation. Convergence is quadratic at simple roots and
    linear at multiple ones (accuracy about ``eps^(1/m)`` there; clusters are treated by
    :func:`cluster_roots` instead).

    Parameters
    ----------
    A, tau : see :func:`as_dde`
    lam0 : complex
        Start [1/s].
    tol : float, optional
        Relative step tolerance.
    max_iter : int, optional
        Maximum Newton steps.

    Returns
    -------
    PolishedRoot
        ``residual`` is the delay module's relative residual
        ``||T v|| / (|lambda| + sum ||A_k|| |e^(-lambda tau_k)|)``.
    """
    from ..delay.roots import newton_root

    A, tau = as_dde(A, tau)
    r = newton_root(A, tau, complex(lam0), tol=tol, maxiter=max_iter)
    return PolishedRoot(complex(r.lam), float(r.residual), int(r.iterations), bool(r.ok))


def root_sensitivity(A, tau, lam: complex, dA, *, u=None, v=None) -> np.ndarray:
    """Derivatives ``d lambda / d p_i`` of a simple root for each parameter ``p_i``.

    Parameters
    ----------
    A, tau : see :func:`as_dde`
        The DDE at the current parameters.
    lam : complex
        A (simple) characteristic root [1/s].
    dA : array_like of shape (n_p, K+1, n, n)
        ``dA[i, k] = d A_k / d p_i``.
    u, v : array_like, optional
        Left (``u^H T = 0``) and right (``T v = 0``) null vectors; from the SVD of
        ``T(lam)`` if not given.

    Returns
    -------
    numpy.ndarray of complex, shape (n_p,)
        ``d lambda / d p_i = -u^H (dT/dp_i) v / (u^H T'(lambda) v)``. Entries are huge
        (``~1/|u^H T' v|``) near a multiple root.
    """
    A, tau = as_dde(A, tau)
    dA = np.asarray(dA, dtype=float)
    if dA.ndim == 3:
        dA = dA[None]
    if dA.ndim != 4 or dA.shape[1:] != A.shape:
        raise InputError("dA", f"array of shape {dA.shape}", f"must have shape (n_p, {A.shape[0]}, {A.shape[1]}, {A.shape[2]})")
    if u is None or v is None:
        u, v, _ = null_vectors(char_matrix(A, tau, lam))
    u = np.asarray(u, dtype=complex).ravel()
    v = np.asarray(v, dtype=complex).ravel()
    e = np.exp(-tau * lam)
    den = u.conj() @ char_matrix_dlam(A, tau, lam) @ v
    # u^H (sum_k dA_ik e_k) v for all i at once
    uv = np.einsum("a,b->ab", u.conj(), v)  # (n, n)
    num = np.einsum("ikab,ab,k->i", dA, uv, e)
    if den == 0:
        return np.full(dA.shape[0], np.inf + 0j)
    return -num / den


def delay_sensitivity(A, tau, lam: complex, *, u=None, v=None) -> np.ndarray:
    """``d lambda / d tau_k`` for each delay (``dT/d tau_k = -lambda A_k e^{-tau_k lambda}``).

    Returns
    -------
    numpy.ndarray of complex, shape (K+1,)
    """
    A, tau = as_dde(A, tau)
    if u is None or v is None:
        u, v, _ = null_vectors(char_matrix(A, tau, lam))
    u = np.asarray(u, dtype=complex).ravel()
    v = np.asarray(v, dtype=complex).ravel()
    den = u.conj() @ char_matrix_dlam(A, tau, lam) @ v
    e = np.exp(-tau * lam)
    num = np.array([-lam * e[k] * (u.conj() @ A[k] @ v) for k in range(A.shape[0])])
    return -num / den


@dataclass(frozen=True)
class ClusterSensitivity:
    """Contour-integral data of the roots inside a circle.

    Attributes
    ----------
    count : float
        Number of roots inside (argument principle; close to an integer when resolved).
    root_sum : complex
        Sum of the roots inside [1/s].
    sum_gradient : numpy.ndarray of complex
        ``d (sum of roots) / d p_i`` -- smooth in ``p`` even where the roots coalesce.
    """

    count: float
    root_sum: complex
    sum_gradient: np.ndarray


def cluster_sensitivity(A, tau, dA, center: complex, radius: float, *, n_points: int = 64) -> ClusterSensitivity:
    """Root count, root sum and its gradient inside ``|z - center| < radius``.

    With ``f(z) = det T(z)`` the argument principle gives ``count = (1/2 pi i) oint
    tr(T^{-1} T') dz`` and ``sum = (1/2 pi i) oint z tr(T^{-1} T') dz``; differentiating
    the latter and integrating by parts gives

        d sum / d p = -(1/2 pi i) oint tr(T(z)^{-1} dT/dp(z)) dz,

    which stays bounded at a multiple root, unlike the individual ``d lambda/dp``. The
    trapezoidal rule on the circle converges geometrically.

    Parameters
    ----------
    A, tau : see :func:`as_dde`
    dA : array_like, shape (n_p, K+1, n, n)
    center : complex
        Circle centre [1/s].
    radius : float
        Circle radius [1/s]; no root may lie on the circle.
    n_points : int, optional
        Quadrature nodes.
    """
    A, tau = as_dde(A, tau)
    dA = np.asarray(dA, dtype=float)
    if dA.ndim == 3:
        dA = dA[None]
    th = 2 * np.pi * np.arange(n_points) / n_points
    z = center + radius * np.exp(1j * th)
    dz = 1j * radius * np.exp(1j * th) * (2 * np.pi / n_points)
    cnt = 0.0 + 0j
    ssum = 0.0 + 0j
    grad = np.zeros(dA.shape[0], dtype=complex)
    for zk, dzk in zip(z, dz):
        T = char_matrix(A, tau, zk)
        Ti = np.linalg.inv(T)
        tr = np.trace(Ti @ char_matrix_dlam(A, tau, zk))
        cnt += tr * dzk
        ssum += zk * tr * dzk
        e = np.exp(-tau * zk)
        dT = np.einsum("ikab,k->iab", dA, e)
        grad -= np.einsum("ab,iba->i", Ti, dT) * dzk
    f = 1.0 / (2j * np.pi)
    return ClusterSensitivity(float((cnt * f).real), complex(ssum * f), grad * f)


@dataclass(frozen=True, eq=False)
class ClusterRoots:
    """Roots of a cluster computed from contour moments, with their gradients.

    Attributes
    ----------
    roots : numpy.ndarray of complex, shape (m,)
        The ``m`` roots inside the circle [1/s].
    gradients : numpy.ndarray of complex, shape (m, n_p)
        ``d lambda_j / d p_i`` (unbounded only where roots coincide exactly).
    count : float
        Argument-principle count (equals ``m`` when the circle is well placed).
    """

    roots: np.ndarray
    gradients: np.ndarray
    count: float


def cluster_roots(A, tau, dA, center: complex, radius: float, m: int, *, n_points: int = 64) -> ClusterRoots:
    """Roots in ``|z - center| < radius`` from the power sums of ``det T`` (no Newton).

    The shifted power sums ``s_k = sum_j (lambda_j - c)^k = (1/2 pi i) oint (z - c)^k
    tr(T^{-1} T') dz`` are computed by the trapezoidal rule, converted to the
    coefficients of the local polynomial ``P(w) = prod_j (w - (lambda_j - c))`` by
    Newton's identities and rooted. Their derivatives follow from
    ``d s_k / d p = -(k / 2 pi i) oint (z - c)^(k-1) tr(T^{-1} dT/dp) dz``. Unlike
    separately Newton-polished roots, the symmetric functions of the cluster (its mean,
    and the common real part of a nearly-double conjugate pair) come out to working
    precision, so the spectral abscissa is evaluated without ``eps^(1/m)`` noise on the
    side of a coalescence where the roots form a conjugate pair.

    Parameters
    ----------
    A, tau : see :func:`as_dde`
    dA : array_like, shape (n_p, K+1, n, n)
    center : complex
    radius : float
        No root may lie near the circle.
    m : int
        Expected number of roots inside.
    n_points : int, optional
        Quadrature nodes.
    """
    A, tau = as_dde(A, tau)
    dA = np.asarray(dA, dtype=float)
    if dA.ndim == 3:
        dA = dA[None]
    npar = dA.shape[0]
    th = 2 * np.pi * (np.arange(n_points) + 0.5) / n_points
    w = radius * np.exp(1j * th)
    z = center + w
    dz = 1j * w * (2 * np.pi / n_points) / (2j * np.pi)
    ps = np.zeros(m + 1, dtype=complex)  # ps[k] = s_k (ps[0] = count)
    dps = np.zeros((m + 1, npar), dtype=complex)
    for zk, wk, dzk in zip(z, w, dz):
        Ti = np.linalg.inv(char_matrix(A, tau, zk))
        tr = np.trace(Ti @ char_matrix_dlam(A, tau, zk))
        dT = np.einsum("ikab,k->iab", dA, np.exp(-tau * zk))
        trp = np.einsum("ab,iba->i", Ti, dT)
        powers = wk ** np.arange(m + 1)
        ps += powers * tr * dzk
        for k in range(1, m + 1):
            dps[k] -= k * powers[k - 1] * trp * dzk
    # Newton's identities: k e_k = sum_{i=1..k} (-1)^(i-1) e_{k-i} s_i
    e = np.zeros(m + 1, dtype=complex)
    de = np.zeros((m + 1, npar), dtype=complex)
    e[0] = 1.0
    for k in range(1, m + 1):
        acc, dacc = 0.0 + 0j, np.zeros(npar, dtype=complex)
        for i in range(1, k + 1):
            sgn = (-1) ** (i - 1)
            acc += sgn * e[k - i] * ps[i]
            dacc += sgn * (de[k - i] * ps[i] + e[k - i] * dps[i])
        e[k], de[k] = acc / k, dacc / k
    coef = np.array([(-1) ** k * e[k] for k in range(m + 1)])  # highest power first
    dcoef = np.array([(-1) ** k * de[k] for k in range(m + 1)])
    if np.all(np.isreal(A)) and abs(center.imag) <= 1e-14 * (1 + abs(center)):
        # real DDE + circle symmetric about the real axis -> real polynomial
        coef, dcoef = coef.real + 0j, dcoef.real + 0j
    wr = np.roots(coef) if m > 1 else np.array([-coef[1] / coef[0]])
    dP = np.polyder(coef)
    grads = np.empty((m, npar), dtype=complex)
    for j, wj in enumerate(wr):
        pw = wj ** np.arange(m, -1, -1)
        grads[j] = -(pw @ dcoef) / np.polyval(dP, wj)
    return ClusterRoots(center + wr, grads, float(ps[0].real))
