"""The delay-equation kernel: one DDE type, its characteristic matrix, Newton roots, sensitivities.

The retarded DDE (eq. 48), optionally with input and output channels::

    x'(t) = sum_k A_k x(t - tau_k) + sum_k B_k w(t - tau_k),
    z(t)  = sum_k C_k x(t - tau_k) + sum_k D_k w(t - tau_k),

has the characteristic matrix (eq. 49) and its derivatives

    T(lambda)      = -lambda I + sum_k A_k exp(-lambda tau_k),
    T'(lambda)     = -I - sum_k tau_k A_k exp(-lambda tau_k),
    dT/dp          = sum_k (dA_k/dp) exp(-lambda tau_k),
    dT/d tau_k     = -lambda A_k exp(-lambda tau_k).

A simple root ``lambda`` with ``T v = 0``, ``u^H T = 0`` moves as
``d lambda = -u^H dT v / (u^H T' v)`` (implicit-function theorem on the eigen-triple).
Everything that computes roots or their derivatives -- :mod:`asedesign.delay.roots`
(collocation, eqs. 54-58), :mod:`asedesign.delay.critical` (crossings) and the tuning
(:mod:`asedesign.tuning`) -- uses the functions of this module; there is no second copy.

Two ways to make a :class:`DDE`:

* ``DDE(A, tau, B, C, D)`` keeps the terms as given (repeated delays allowed, e.g. a
  closed loop at ``tau = 0`` written as ``A_0 + A_1 e^0``); the tuning's scenarios are these.
* :func:`as_dde` additionally merges repeated delays and sorts them (the form the collocation
  of :func:`asedesign.delay.rightmost_roots` needs).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._arrays import readonly, set_array
from ..errors import InputError

__all__ = [
    "DDE",
    "RESIDUAL_TOL",
    "ClusterRoots",
    "NewtonRoot",
    "as_dde",
    "char_matrix",
    "char_matrix_dlam",
    "characteristic_matrix",
    "characteristic_matrix_derivative",
    "cluster_roots",
    "delay_sensitivity",
    "left_vector",
    "newton_iterate",
    "newton_root",
    "null_vectors",
    "residual_scale",
    "root_derivative",
    "root_sensitivity",
]

#: relative Newton residual below which a root counts as polished
RESIDUAL_TOL = 1e-12


# --------------------------------------------------------------------------------------
# the DDE type
# --------------------------------------------------------------------------------------
def _checked_arrays(A, tau) -> tuple[np.ndarray, np.ndarray]:
    """``(A (K+1, n, n), tau (K+1,))`` after the shape, finiteness and sign checks (no merging)."""
    try:
        Arr = np.asarray(A)
        if not np.iscomplexobj(Arr):
            Arr = np.asarray(Arr, dtype=float)
    except (TypeError, ValueError):
        raise InputError("A", A, "must be a sequence of equal-size square matrices") from None
    if Arr.ndim != 3 or Arr.shape[1] != Arr.shape[2] or Arr.shape[1] == 0 or Arr.shape[0] == 0:
        raise InputError("A", f"array of shape {Arr.shape}", "must have shape (K+1, n, n) with n >= 1")
    if not np.isfinite(Arr).all():
        raise InputError("A", "non-finite entries", "all entries must be finite")
    try:
        t = np.atleast_1d(np.asarray(tau, dtype=float))
    except (TypeError, ValueError):
        raise InputError("tau", tau, "must be a sequence of real delays [s]") from None
    if t.shape != (Arr.shape[0],):
        raise InputError("tau", tau, f"must have one delay per matrix ({Arr.shape[0]})")
    if not np.isfinite(t).all() or (t < 0).any():
        raise InputError("tau", tau, "delays must be finite and >= 0 [s]")
    return Arr, t


@dataclass(frozen=True, eq=False)
class DDE:
    """A linear retarded DDE with optional input/output channels (eq. 48, and eq. 47 with performance channels).

    Attributes
    ----------
    A : numpy.ndarray, shape (K+1, n, n)
        State matrices, one per delay [1/s]; ``A[0]`` multiplies ``x(t)``.
    tau : numpy.ndarray, shape (K+1,)
        Delays [s], ``>= 0`` (repeated delays are kept as given; :func:`as_dde` merges them).
    B : numpy.ndarray, shape (K+1, n, nw)
        Input matrices per delay (``nw = 0``: no input channel). A 2-D array is the undelayed term.
    C : numpy.ndarray, shape (K+1, nz, n)
        Output matrices per delay.
    D : numpy.ndarray, shape (K+1, nz, nw)
        Feedthrough per delay.
    """

    A: np.ndarray
    tau: np.ndarray
    B: np.ndarray | None = None
    C: np.ndarray | None = None
    D: np.ndarray | None = None

    def __post_init__(self):
        A, tau = _checked_arrays(self.A, self.tau)
        K1, n = A.shape[0], A.shape[1]
        set_array(self, "A", readonly(A, name="A", dtype=A.dtype))
        set_array(self, "tau", readonly(tau, name="tau"))
        B = np.zeros((K1, n, 0)) if self.B is None else np.asarray(self.B, dtype=float)
        C = np.zeros((K1, 0, n)) if self.C is None else np.asarray(self.C, dtype=float)
        if B.ndim == 2:
            B = np.concatenate([B[None], np.zeros((K1 - 1,) + B.shape)])
        if C.ndim == 2:
            C = np.concatenate([C[None], np.zeros((K1 - 1,) + C.shape)])
        set_array(self, "B", readonly(B, name="B", shape=(K1, n, None)))
        set_array(self, "C", readonly(C, name="C", shape=(K1, None, n)))
        nz, nw = C.shape[1], B.shape[2]
        D = np.zeros((K1, nz, nw)) if self.D is None else np.asarray(self.D, dtype=float)
        if D.size == 0:
            D = np.zeros((K1, nz, nw))
        if D.ndim == 2:
            D = np.concatenate([D[None], np.zeros((K1 - 1,) + D.shape)])
        set_array(self, "D", readonly(D, name="D", shape=(K1, nz, nw)))

    @property
    def nstates(self) -> int:
        return int(self.A.shape[1])

    @property
    def tau_max(self) -> float:
        """Largest delay [s]."""
        return float(self.tau.max())

    @property
    def is_real(self) -> bool:
        return not np.iscomplexobj(self.A)

    def at(self, s: complex):
        """``(A(s), B(s), C(s), D(s))`` with ``X(s) = sum_k X_k e^{-s tau_k}``."""
        e = np.exp(-self.tau * s)
        return tuple(_wsum(e, X) for X in (self.A, self.B, self.C, self.D))


def _wsum(e: np.ndarray, X: np.ndarray) -> np.ndarray:
    out = e[0] * X[0]
    for k in range(1, e.size):
        out = out + e[k] * X[k]
    return out


def as_dde(A, tau=None, *, neutral=None) -> DDE:
    """A :class:`DDE` with repeated delays merged (matrices added) and delays sorted.

    Parameters
    ----------
    A : sequence of (n, n) array_like, or DDE
        Coefficient matrices ``A_k`` [1/s] (a single 2-D array is refused: one matrix per delay).
        A :class:`DDE` is returned as is when its delays are already distinct and sorted.
    tau : sequence of float
        Matching delays [s]; ``tau[0]`` must be 0, all ``>= 0`` and finite.
    neutral : sequence of (n, n) array_like, optional
        Coefficients of ``x'(t - tau_k)``.  Only retarded DDEs are supported: any non-zero
        entry is refused.

    Raises
    ------
    InputError
        Negative, non-finite or mismatched delays, non-square or mismatched matrices,
        non-zero neutral terms.
    """
    if isinstance(A, DDE):
        if neutral is None and np.all(np.diff(A.tau) > 0) and A.tau[0] == 0.0:
            return A
        A, tau = list(A.A), list(A.tau)
    if neutral is None and isinstance(A, np.ndarray):
        fast = _merged_stack(A, tau)
        if fast is not None:
            return fast
    if isinstance(A, np.ndarray) and A.ndim == 2:
        raise InputError("A", f"array of shape {A.shape}", "must be a sequence of square matrices (one per delay)")
    try:
        mats = [np.atleast_2d(np.asarray(a)) for a in A]
    except TypeError:
        raise InputError("A", type(A).__name__, "must be a sequence of square matrices") from None
    if len(mats) == 0:
        raise InputError("A", A, "must contain at least one matrix")
    for k, a in enumerate(mats):
        if a.ndim != 2 or a.shape[0] != a.shape[1] or a.shape[0] == 0:
            raise InputError(f"A[{k}]", f"array of shape {a.shape}", "must be a non-empty square matrix")
        if a.shape != mats[0].shape:
            raise InputError(f"A[{k}]", f"array of shape {a.shape}", f"must have the shape of A[0] {mats[0].shape}")
        if not np.issubdtype(a.dtype, np.number):
            raise InputError(f"A[{k}]", a.dtype, "must be numeric")
        if not np.all(np.isfinite(a)):
            raise InputError(f"A[{k}]", "matrix with non-finite entries", "all entries must be finite")
    try:
        t = np.asarray(tau, dtype=float).ravel()
    except (TypeError, ValueError):
        raise InputError("tau", tau, "must be a sequence of real delays [s]") from None
    if t.size != len(mats):
        raise InputError("tau", tau, f"must have one delay per matrix ({len(mats)})")
    if not np.all(np.isfinite(t)):
        raise InputError("tau", tau, "delays must be finite")
    if np.any(t < 0):
        raise InputError("tau", tau, "delays must be >= 0 (retarded DDE)")
    if t[0] != 0.0:
        raise InputError("tau", tau, "the first delay must be 0 (A[0] multiplies x(t)); pass a zero matrix if absent")
    for k, b in enumerate(neutral or ()):
        b = np.asarray(b)
        if b.size and np.any(b != 0):
            raise InputError(f"neutral[{k}]", "non-zero matrix",
                             "neutral-type DDEs (terms in x'(t - tau)) are not supported; only retarded DDEs")
    dtype = complex if any(np.iscomplexobj(a) for a in mats) else float
    uniq = np.unique(t)
    out = np.zeros((uniq.size,) + mats[0].shape, dtype=dtype)
    for a, tk in zip(mats, t):
        out[int(np.searchsorted(uniq, tk))] += a
    return DDE(out, uniq)


def _merged_stack(A: np.ndarray, tau):
    """:func:`as_dde` of a real stack ``A (K+1, n, n)`` whose checks all pass, else ``None`` (the general path
    then raises the error). Same values as the general path (``0 + A_k`` summed per delay in order)."""
    if A.ndim != 3 or A.dtype != np.float64 or A.shape[0] == 0 or A.shape[1] != A.shape[2] or A.shape[1] == 0:
        return None
    try:
        t = np.asarray(tau, dtype=float).ravel()
    except (TypeError, ValueError):
        return None
    if t.size != A.shape[0] or t[0] != 0.0 or not np.isfinite(t).all() or (t < 0).any() or not np.isfinite(A).all():
        return None
    if t.size == 1 or (t[1:] > t[:-1]).all():  # distinct sorted delays: np.unique(t) is t, out[k] = 0 + A_k
        out = np.zeros(A.shape)
        out += A
        return _trusted_dde(out, t.copy())
    uniq = np.unique(t)
    out = np.zeros((uniq.size,) + A.shape[1:])
    for a, tk in zip(A, t):
        out[int(np.searchsorted(uniq, tk))] += a
    return _trusted_dde(out, uniq)


def _trusted_dde(A: np.ndarray, tau: np.ndarray) -> DDE:
    """A :class:`DDE` without channels from fresh, already checked arrays (no copies, no re-checks)."""
    d = object.__new__(DDE)
    K1, n = A.shape[0], A.shape[1]
    arrays = {"A": A, "tau": tau, "B": np.zeros((K1, n, 0)), "C": np.zeros((K1, 0, n)), "D": np.zeros((K1, 0, 0))}
    for name, arr in arrays.items():
        arr.setflags(write=False)
        set_array(d, name, arr)
    return d


def _arrays(A, tau) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(A, DDE):
        return A.A, A.tau
    return _checked_arrays(A, tau)


# --------------------------------------------------------------------------------------
# characteristic matrix
# --------------------------------------------------------------------------------------
def _weighted(e: np.ndarray, A: np.ndarray) -> np.ndarray:
    """``sum_k e_k A_k`` as complex ``(n, n)``: the ``dot`` of ``np.tensordot(e, A, axes=1)`` (same rounding)."""
    n = A.shape[1]
    T = np.dot(e.reshape(1, e.shape[0]), A.reshape(A.shape[0], n * n)).reshape(n, n)
    return T.astype(complex, copy=False)


def char_matrix(A: np.ndarray, tau: np.ndarray, lam: complex) -> np.ndarray:
    """``T(lam)`` (eq. 49) of checked arrays ``A (K+1, n, n)``, ``tau (K+1,)`` (no input checks)."""
    T = _weighted(np.exp(-lam * tau), A)
    T.reshape(-1)[:: T.shape[0] + 1] -= lam
    return T


def char_matrix_dlam(A: np.ndarray, tau: np.ndarray, lam: complex) -> np.ndarray:
    """``T'(lam) = -I - sum_k tau_k A_k exp(-lam tau_k)`` of checked arrays (no input checks)."""
    T = _weighted(-tau * np.exp(-lam * tau), A)
    T.reshape(-1)[:: T.shape[0] + 1] -= 1.0
    return T


def characteristic_matrix(A, tau, lam) -> np.ndarray:
    """The characteristic matrix ``T(lam) = -lam I + sum_k A_k exp(-lam tau_k)`` (eq. 49).

    Parameters
    ----------
    A : sequence of (n, n) array_like
        Coefficient matrices [1/s].
    tau : sequence of float
        Delays [s] (first 0).
    lam : complex
        Point of the complex plane [1/s].

    Returns
    -------
    numpy.ndarray
        ``(n, n)`` complex matrix.
    """
    d = as_dde(A, tau)
    return char_matrix(d.A, d.tau, complex(lam))


def characteristic_matrix_derivative(A, tau, lam) -> np.ndarray:
    """``dT/dlam = -I - sum_k tau_k A_k exp(-lam tau_k)`` of :func:`characteristic_matrix`."""
    d = as_dde(A, tau)
    return char_matrix_dlam(d.A, d.tau, complex(lam))


def residual_scale(tau, norms, lam) -> float:
    """Normwise scale ``|lam| + sum ||A_k|| |exp(-lam tau_k)|`` of ``T(lam)`` for relative residuals."""
    return abs(lam) + float(np.sum(norms * np.exp(-lam.real * tau)))


def null_vectors(T: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Left/right approximate null vectors ``u, v`` of a square matrix and its smallest singular value.

    ``u^H T = s v^H`` and ``T v = s u`` (unit vectors, SVD), ``s = 0`` at an exact root.
    """
    U, S, Vh = np.linalg.svd(T)
    return U[:, -1], Vh[-1].conj(), float(S[-1])


def left_vector(A, tau, lam, v) -> np.ndarray:
    """Left null vector ``u`` of ``T(lam)`` (checked arrays), scaled so that ``u^H T'(lam) v = 1``."""
    U = np.linalg.svd(char_matrix(A, tau, lam))[0]
    u = U[:, -1]
    den = u.conj() @ (char_matrix_dlam(A, tau, lam) @ v)
    if abs(den) > 0:
        u = u / np.conj(den)
    return u


# --------------------------------------------------------------------------------------
# Newton polishing with a bordered system
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class NewtonRoot:
    """A Newton-polished characteristic root.

    Attributes
    ----------
    lam : complex
        The root [1/s].
    v : numpy.ndarray
        Right null vector (unit 2-norm).
    residual : float
        Relative residual ``||T(lam) v|| / (|lam| + sum ||A_k|| |exp(-lam tau_k)|)``.
    iterations : int
        Newton steps taken.
    ok : bool
        ``residual < RESIDUAL_TOL``.
    """

    lam: complex
    v: np.ndarray
    residual: float
    iterations: int
    ok: bool


def newton_root(A, tau, lam0, *, v0=None, tol=1e-15, maxiter=40, real=False, norms=None) -> NewtonRoot:
    """Polish an approximate root by Newton's method on the bordered system.

    Unknowns ``(v, lam)``; equations ``T(lam) v = 0`` and ``c^H v = 1`` with ``c`` the
    starting vector.  The Jacobian is ``[[T(lam), T'(lam) v], [c^H, 0]]``.  Quadratic at
    simple roots, linear at multiple ones (accuracy about ``eps^(1/m)`` there).

    Parameters
    ----------
    A, tau
        DDE data (merged by :func:`as_dde`).
    lam0 : complex
        Starting value [1/s].
    v0 : array_like, optional
        Starting vector; default the right singular vector of the smallest singular value of
        ``T(lam0)``.
    tol : float
        Stop when the relative Newton step is below ``tol``.
    maxiter : int
        Maximum Newton steps.
    real : bool
        Iterate in real arithmetic (for a real root of a real DDE).
    norms : array_like, optional
        ``||A_k||_2`` of the merged matrices (for the residual scale; computed if not given --
        pass them when polishing many roots of one DDE).

    Returns
    -------
    NewtonRoot
    """
    d = as_dde(A, tau)
    if norms is None:
        norms = np.array([np.linalg.norm(a, 2) for a in d.A])
    else:
        norms = np.asarray(norms, dtype=float).ravel()
        if norms.shape != (d.A.shape[0],):
            raise InputError("norms", norms, f"must hold one 2-norm per merged matrix ({d.A.shape[0]})")
    return newton_iterate(d.A, d.tau, norms, complex(lam0), v0=v0, tol=tol, maxiter=maxiter, real=real)


def newton_iterate(A, tau, norms, lam, *, v0=None, tol=1e-15, maxiter=40, real=False) -> NewtonRoot:
    """:func:`newton_root` on checked, merged arrays with precomputed ``norms`` (no input checks)."""
    with np.errstate(all="ignore"):
        return _newton(A, tau, norms, complex(lam), v0, tol, maxiter, real)


def _vnorm(x: np.ndarray) -> float:
    """``np.linalg.norm(x)`` of a 1-D array, without its dispatch (the same dot products, same rounding)."""
    if np.iscomplexobj(x):
        xr, xi = x.real, x.imag
        return np.sqrt(xr.dot(xr) + xi.dot(xi))
    return np.sqrt(x.dot(x))


def _newton(A, tau, norms, lam, v0, tol, maxiter, real) -> NewtonRoot:
    n = A.shape[1]
    if real:
        lam = complex(lam.real, 0.0)
    if v0 is None:
        _, _, vh = np.linalg.svd(char_matrix(A, tau, lam))
        v = vh[-1].conj()
    else:
        v = np.asarray(v0, dtype=complex).ravel()
    if real:
        # a real null vector: take the real part of the best unit vector
        v = v * np.exp(-1j * np.angle(v[np.argmax(np.abs(v))]))
        v = v.real.astype(complex)
    v = v / _vnorm(v)
    c = v.copy()
    cc = c.conj()
    J = np.zeros((n + 1, n + 1), dtype=complex)
    J[n, :n] = cc  # the bordering row (J[n, n] = 0) is the same at every step
    rhs = np.zeros(n + 1, dtype=complex)
    it = 0
    best = None
    solve, isfinite = np.linalg.solve, np.isfinite
    for it in range(1, maxiter + 1):
        T = char_matrix(A, tau, lam)
        J[:n, :n] = T
        J[:n, n] = char_matrix_dlam(A, tau, lam) @ v
        rhs[:n] = -(T @ v)
        rhs[n] = 1.0 - cc @ v
        try:
            dx = solve(J, rhs)
        except np.linalg.LinAlgError:
            break
        if real:
            dx = dx.real.astype(complex)
        v = v + dx[:n]
        lam = lam + dx[n]
        if not isfinite(v).all() or not isfinite(lam):
            break
        step = abs(dx[n]) / (1.0 + abs(lam)) + _vnorm(dx[:n]) / max(_vnorm(v), 1e-300)
        if step < tol:
            break
        if it > 6 and best is not None and step > 0.5 * best and step < 1e-11:
            break  # stagnation at rounding level
        best = step if best is None else min(best, step)
    finite_v = bool(isfinite(v).all())
    nv = _vnorm(v) if finite_v else np.nan
    vn = v / nv if finite_v and nv > 0 else v
    if isfinite(lam) and isfinite(vn).all():
        res = float(_vnorm(char_matrix(A, tau, lam) @ vn) / residual_scale(tau, norms, lam))
    else:
        res = np.inf
    if real:
        lam = complex(lam.real, 0.0)
    return NewtonRoot(complex(lam), vn, res, it, bool(res < RESIDUAL_TOL))


# --------------------------------------------------------------------------------------
# root and delay sensitivities
# --------------------------------------------------------------------------------------
def root_derivative(A, tau, lam, u, v, *, dA=None, dtau=None) -> complex:
    """First-order change of a simple root along one direction: ``dlam = -u^H dT v / (u^H T'(lam) v)``.

    Parameters
    ----------
    A, tau
        DDE data (merged by :func:`as_dde`).
    lam : complex
        A (simple) characteristic root [1/s].
    u, v : array_like
        Left and right null vectors of ``T(lam)`` (e.g. ``RightmostRoots.left_vectors[:, i]``
        and ``right_vectors[:, i]``; any scaling).
    dA : sequence of (n, n) array_like, optional
        Perturbations of the matrices ``A_k`` (same length as the merged ``A``).
    dtau : sequence of float, optional
        Perturbations of the delays [s] (``dtau[0]`` is ignored).

    Returns
    -------
    complex
        ``dlam`` [1/s] for the given perturbation direction.
    """
    d = as_dde(A, tau)
    lam = complex(lam)
    u = np.asarray(u, dtype=complex)
    v = np.asarray(v, dtype=complex)
    n = d.nstates
    dT = np.zeros((n, n), dtype=complex)
    e = np.exp(-lam * d.tau)
    if dA is not None:
        if len(dA) != d.A.shape[0]:
            raise InputError("dA", len(dA), f"must have one matrix per delay ({d.A.shape[0]}) after merging")
        for k, M in enumerate(dA):
            dT += e[k] * np.asarray(M)
    if dtau is not None:
        if len(dtau) != d.tau.size:
            raise InputError("dtau", dtau, f"must have one entry per delay ({d.tau.size})")
        for k in range(1, d.tau.size):
            dT += (-lam * e[k] * float(dtau[k])) * d.A[k]
    den = u.conj() @ (char_matrix_dlam(d.A, d.tau, lam) @ v)
    return complex(-(u.conj() @ (dT @ v)) / den)


def _stacked_dA(dA, A: np.ndarray) -> np.ndarray:
    dA = np.asarray(dA, dtype=float)
    if dA.ndim == 3:
        dA = dA[None]
    if dA.ndim != 4 or dA.shape[1:] != A.shape:
        raise InputError("dA", f"array of shape {dA.shape}",
                         f"must have shape (n_p, {A.shape[0]}, {A.shape[1]}, {A.shape[2]})")
    return dA


def root_sensitivity(A, tau, lam: complex, dA, *, u=None, v=None) -> np.ndarray:
    """Derivatives ``d lambda / d p_i`` of a simple root for every parameter at once.

    Parameters
    ----------
    A, tau : DDE or arrays
        The DDE at the current parameters (terms as given, repeated delays allowed).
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
        ``-u^H (dT/dp_i) v / (u^H T'(lambda) v)``. Entries are huge (``~1/|u^H T' v|``)
        near a multiple root, ``inf`` at an exactly defective one.
    """
    A, tau = _arrays(A, tau)
    dA = _stacked_dA(dA, A)
    if u is None or v is None:
        u, v, _ = null_vectors(char_matrix(A, tau, lam))
    u = np.asarray(u, dtype=complex).ravel()
    v = np.asarray(v, dtype=complex).ravel()
    e = np.exp(-tau * lam)
    den = u.conj() @ char_matrix_dlam(A, tau, lam) @ v
    uv = np.einsum("a,b->ab", u.conj(), v)  # u^H (sum_k dA_ik e_k) v for all i at once
    num = np.einsum("ikab,ab,k->i", dA, uv, e)
    if den == 0:
        return np.full(dA.shape[0], np.inf + 0j)
    return -num / den


def delay_sensitivity(A, tau, lam: complex, *, u=None, v=None) -> np.ndarray:
    """``d lambda / d tau_k`` for each delay (``dT/d tau_k = -lambda A_k e^{-tau_k lambda}``).

    Returns
    -------
    numpy.ndarray of complex, shape (K+1,)
        [1/s^2].
    """
    A, tau = _arrays(A, tau)
    if u is None or v is None:
        u, v, _ = null_vectors(char_matrix(A, tau, lam))
    u = np.asarray(u, dtype=complex).ravel()
    v = np.asarray(v, dtype=complex).ravel()
    den = u.conj() @ char_matrix_dlam(A, tau, lam) @ v
    e = np.exp(-tau * lam)
    num = np.array([-lam * e[k] * (u.conj() @ A[k] @ v) for k in range(A.shape[0])])
    return -num / den


# --------------------------------------------------------------------------------------
# clusters of (nearly) multiple roots from contour moments
# --------------------------------------------------------------------------------------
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


def _power_sums(A, tau, dA, center, radius, m, n_points):
    """``s_k = (1/2 pi i) oint (z - c)^k tr(T^-1 T') dz`` (k = 0..m) and their parameter derivatives."""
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
    return ps, dps


def cluster_roots(A, tau, dA, center: complex, radius: float, m: int, *, n_points: int = 64) -> ClusterRoots:
    """Roots in ``|z - center| < radius`` from the power sums of ``det T`` (no Newton).

    The shifted power sums ``s_k = sum_j (lambda_j - c)^k`` (trapezoidal rule on the circle)
    give the coefficients of the local polynomial ``P(w) = prod_j (w - (lambda_j - c))`` by
    Newton's identities, which is rooted. Their derivatives follow from
    ``d s_k / d p = -(k / 2 pi i) oint (z - c)^(k-1) tr(T^{-1} dT/dp) dz``. Unlike separately
    Newton-polished roots, the symmetric functions of the cluster (its mean, the common real
    part of a nearly double conjugate pair) come out to working precision instead of ``eps^(1/m)``.

    Parameters
    ----------
    A, tau : DDE or arrays
    dA : array_like, shape (n_p, K+1, n, n)
    center : complex
    radius : float
        No root may lie near the circle.
    m : int
        Expected number of roots inside.
    n_points : int, optional
        Quadrature nodes.
    """
    A, tau = _arrays(A, tau)
    dA = _stacked_dA(dA, A)
    npar = dA.shape[0]
    ps, dps = _power_sums(A, tau, dA, center, radius, m, n_points)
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
