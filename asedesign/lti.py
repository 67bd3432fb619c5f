"""Small LTI utilities shared by synthesis, reduction, delay and tuning.

* :func:`hinf_norm` -- the H-infinity norm of a stable continuous-time system by the
  Hamiltonian level-set iteration of Boyd & Balakrishnan (1990) / Bruinsma & Steinbuch
  (1990). It is the independent certificate used on every synthesized or reduced design.
* :func:`freqresp_sigma_max` -- largest singular value of ``G(j omega)`` on a grid.
* :func:`ss_arrays` / :func:`as_statespace` -- convert to and from ``control.StateSpace``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .errors import InputError

__all__ = ["HinfNorm", "hinf_norm", "freqresp_sigma_max", "ss_arrays", "as_statespace", "is_stable", "StateSpaceModel"]


def ss_arrays(sys) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(A, B, C, D)`` float arrays of a ``control.StateSpace`` (or a 4-tuple).

    Raises
    ------
    InputError
        If the matrices are non-finite or of inconsistent sizes.
    """
    if isinstance(sys, (tuple, list)) and len(sys) == 4:
        A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in sys)
    else:
        try:
            A, B, C, D = (np.atleast_2d(np.asarray(getattr(sys, m), dtype=float)) for m in "ABCD")
        except AttributeError:
            raise InputError("sys", type(sys).__name__, "must be a control.StateSpace or an (A, B, C, D) tuple") from None
    n = A.shape[0] if A.size else 0
    if A.size == 0:
        A = np.zeros((0, 0))
        B = np.zeros((0, D.shape[1]))
        C = np.zeros((D.shape[0], 0))
    if A.shape != (n, n):
        raise InputError("sys.A", A.shape, "must be square")
    if B.shape[0] != n or C.shape[1] != n or D.shape != (C.shape[0], B.shape[1]):
        raise InputError("sys", (A.shape, B.shape, C.shape, D.shape), "A, B, C, D sizes are inconsistent")
    for name, m in zip("ABCD", (A, B, C, D)):
        if not np.all(np.isfinite(m)):
            raise InputError(f"sys.{name}", "non-finite entries", "all entries must be finite")
    return A, B, C, D


def as_statespace(A, B, C, D, *, inputs=None, outputs=None, states=None, name=None):
    """Build a ``control.StateSpace`` with optional signal names."""
    import control

    kw = {}
    if inputs is not None:
        kw["inputs"] = list(inputs)
    if outputs is not None:
        kw["outputs"] = list(outputs)
    if states is not None:
        kw["states"] = list(states)
    if name is not None:
        kw["name"] = name
    return control.ss(np.asarray(A, float), np.asarray(B, float), np.asarray(C, float), np.asarray(D, float), **kw)


def is_stable(A, *, margin: float = 0.0) -> bool:
    """True when every eigenvalue of ``A`` has real part < ``-margin``."""
    A = np.atleast_2d(np.asarray(A, dtype=float))
    if A.size == 0:
        return True
    return bool(np.max(np.linalg.eigvals(A).real) < -margin)


def freqresp_sigma_max(A, B, C, D, omega) -> np.ndarray:
    """Largest singular value of ``C (j w I - A)^-1 B + D`` for each ``w`` in ``omega`` [rad/s].

    One Hessenberg reduction, then the solves and singular values of all frequencies as stacked
    (batched) LAPACK calls, up to 256 frequencies at a time (the same per-frequency computation as a
    loop over ``omega``, without its Python overhead).
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    n = A.shape[0]
    out = np.empty(omega.size)
    if n == 0:
        out[:] = np.linalg.norm(D, 2) if D.size else 0.0
        return out
    if B.shape[1] == 0 or C.shape[0] == 0:
        out[:] = 0.0
        return out
    # Hessenberg form makes each solve O(n^2).
    H, Q = sla.hessenberg(A, calc_q=True)
    Bt = Q.T @ B
    Ct = C @ Q
    eye = np.eye(n)
    for k in range(0, omega.size, 256):
        w = omega[k:k + 256]
        X = np.linalg.solve(1j * w[:, None, None] * eye - H, np.broadcast_to(Bt, (w.size,) + Bt.shape))
        G = np.matmul(Ct, X) + D
        out[k:k + w.size] = np.linalg.svd(G, compute_uv=False)[:, 0]
    return out


@dataclass(frozen=True)
class HinfNorm:
    """H-infinity norm of a stable system.

    Attributes
    ----------
    value : float
        ``||G||_inf`` (``inf`` for an unstable system).
    peak_omega : float
        Frequency of the peak [rad/s] (``inf`` if the peak is at infinity, i.e. from D).
    iterations : int
        Level-set iterations used.
    """

    value: float
    peak_omega: float
    iterations: int


def _imag_axis_eigs(Hm, scale: float) -> np.ndarray:
    ev = np.linalg.eigvals(Hm) if isinstance(Hm, np.ndarray) else sla.eigvals(*Hm)  # matrix or pencil (M, N)
    ev = ev[np.isfinite(ev)]
    tol = 1e-8 * max(1.0, scale)
    mask = np.abs(ev.real) < tol + 1e-6 * np.abs(ev)
    w = np.abs(ev[mask].imag)
    return np.sort(w)


def hinf_norm(sys, *, rtol: float = 1e-9, max_iter: int = 100) -> HinfNorm:
    """H-infinity norm by the Hamiltonian level-set method (Bruinsma & Steinbuch 1990).

    Parameters
    ----------
    sys : control.StateSpace or (A, B, C, D)
        Continuous-time system.
    rtol : float, optional
        Relative accuracy of the returned norm.

    Returns
    -------
    HinfNorm
        ``value`` is ``inf`` when ``A`` has an eigenvalue with real part >= 0.
    """
    A, B, C, D = ss_arrays(sys)
    n = A.shape[0]
    dnorm = np.linalg.norm(D, 2) if D.size else 0.0
    if n == 0 or B.shape[1] == 0 or C.shape[0] == 0:
        return HinfNorm(float(dnorm), float("inf"), 0)
    poles = np.linalg.eigvals(A)
    if np.max(poles.real) >= 0:
        return HinfNorm(float("inf"), float(abs(poles[np.argmax(poles.real)].imag)), 0)
    # Initial lower bound: D and the response at the pole frequencies (Bruinsma-Steinbuch).
    cand = [0.0]
    p = poles[np.argmax(np.abs(poles.imag / poles.real))] if np.any(poles.imag != 0) else poles[np.argmax(-poles.real)]
    cand.append(abs(p.imag) if p.imag != 0 else abs(p))
    cand.extend(np.abs(poles))
    cand = np.unique(np.asarray(cand))
    sig = freqresp_sigma_max(A, B, C, D, cand)
    i = int(np.argmax(sig))
    glb, wpk = float(sig[i]), float(cand[i])
    if dnorm > glb:
        glb, wpk = dnorm, float("inf")
    if glb == 0.0:
        return HinfNorm(0.0, 0.0, 0)
    scale = np.max(np.abs(poles))
    m, p_ = B.shape[1], C.shape[0]
    it = 0
    for it in range(1, max_iter + 1):
        gam = (1.0 + 2.0 * rtol) * glb
        R = D.T @ D - gam**2 * np.eye(m)
        S = D @ D.T - gam**2 * np.eye(p_)
        Ri = np.linalg.solve(R, np.eye(m))
        Si = np.linalg.solve(S, np.eye(p_))
        Hm = np.block(
            [
                [A - B @ Ri @ D.T @ C, -gam * B @ Ri @ B.T],
                [gam * C.T @ Si @ C, -A.T + C.T @ D @ Ri @ B.T],
            ]
        )
        if np.linalg.cond(R) > 1e6:  # gam ~ sigma_max(D): R^-1 ruins the Hamiltonian; use the extended pencil
            Z = np.zeros
            Hm = (np.block([[A, Z((n, n)), B, Z((n, p_))], [Z((n, n)), -A.T, Z((n, m)), -C.T],
                            [C, Z((p_, n)), D, -gam * np.eye(p_)], [Z((m, n)), B.T, -gam * np.eye(m), D.T]]),
                  sla.block_diag(np.eye(2 * n), Z((m + p_, m + p_))))
        w = _imag_axis_eigs(Hm, scale)
        if w.size == 0:
            break
        w = np.unique(w)
        if w.size == 1:
            mids = w
        else:
            mids = 0.5 * (w[:-1] + w[1:])
        s = freqresp_sigma_max(A, B, C, D, mids)
        j = int(np.argmax(s))
        if s[j] <= glb * (1.0 + rtol):
            break
        glb, wpk = float(s[j]), float(mids[j])
    return HinfNorm(float(glb), wpk, it)


# ---------------------------------------------------------------------------------------------
# A frozen, named state-space model that converts to and from control.StateSpace.
# ---------------------------------------------------------------------------------------------

from ._arrays import readonly, set_array  # noqa: E402


def _names(given, prefix: str, n: int, what: str) -> tuple[str, ...]:
    if given is None:
        return tuple(f"{prefix}[{i}]" for i in range(n))
    names = tuple(str(s) for s in given)
    if len(names) != n:
        raise InputError(what, names, f"must hold {n} names")
    if len(set(names)) != n:
        raise InputError(what, names, "names must be unique")
    return names


@dataclass(frozen=True, eq=False)
class StateSpaceModel:
    """A continuous-time LTI model ``x' = A x + B u, y = C x + D u`` with signal names.

    Attributes
    ----------
    A, B, C, D : numpy.ndarray
        Read-only system matrices.
    states, inputs, outputs : tuple of str
        Signal names (python-control's ``states``, ``inputs``, ``outputs``).
    name : str
        Model name.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple = None
    inputs: tuple = None
    outputs: tuple = None
    name: str = "sys"

    def __post_init__(self):
        A = readonly(np.atleast_2d(self.A) if np.size(self.A) else np.zeros((0, 0)), name=f"{self.name}.A")
        n = A.shape[0]
        if A.shape != (n, n):
            raise InputError(f"{self.name}.A", A.shape, "must be square")
        D = readonly(np.atleast_2d(self.D), name=f"{self.name}.D")
        p, m = D.shape
        B = readonly(np.reshape(self.B, (n, m)) if np.size(self.B) == n * m else self.B, name=f"{self.name}.B", shape=(n, m))
        C = readonly(np.reshape(self.C, (p, n)) if np.size(self.C) == n * p else self.C, name=f"{self.name}.C", shape=(p, n))
        for k, v in (("A", A), ("B", B), ("C", C), ("D", D)):
            set_array(self, k, v)
        object.__setattr__(self, "states", _names(self.states, "x", n, f"{self.name}.states"))
        object.__setattr__(self, "inputs", _names(self.inputs, "u", m, f"{self.name}.inputs"))
        object.__setattr__(self, "outputs", _names(self.outputs, "y", p, f"{self.name}.outputs"))

    @property
    def nstates(self) -> int:
        return self.A.shape[0]

    @property
    def ninputs(self) -> int:
        return self.B.shape[1]

    @property
    def noutputs(self) -> int:
        return self.C.shape[0]

    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A`` sorted by decreasing real part [rad/s]."""
        ev = np.linalg.eigvals(self.A) if self.nstates else np.zeros(0, complex)
        return ev[np.argsort(-ev.real, kind="stable")]

    def to_statespace(self):
        """Convert to ``control.StateSpace`` with the signal names."""
        return as_statespace(self.A, self.B, self.C, self.D, inputs=self.inputs, outputs=self.outputs,
                             states=self.states, name=self.name)

    @classmethod
    def from_statespace(cls, sys, *, name: str | None = None) -> "StateSpaceModel":
        """Build from a ``control.StateSpace`` keeping its signal names."""
        A, B, C, D = ss_arrays(sys)

        def labels(attr):
            idx = getattr(sys, attr, None)
            if isinstance(idx, dict):
                return tuple(sorted(idx, key=idx.get))
            return None

        return cls(A, B, C, D, states=labels("state_index"), inputs=labels("input_index"),
                   outputs=labels("output_index"), name=name or getattr(sys, "name", "sys") or "sys")

    def select(self, *, inputs=None, outputs=None) -> "StateSpaceModel":
        """Sub-model with the named (or indexed) inputs and outputs."""
        def idx(sel, names):
            if sel is None:
                return list(range(len(names)))
            out = []
            for s in sel:
                if isinstance(s, str):
                    if s not in names:
                        raise InputError("signal", s, f"is not one of {list(names)}")
                    out.append(names.index(s))
                else:
                    out.append(int(s))
            return out

        iu, iy = idx(inputs, self.inputs), idx(outputs, self.outputs)
        return StateSpaceModel(self.A, self.B[:, iu], self.C[iy, :], self.D[np.ix_(iy, iu)], states=self.states,
                               inputs=[self.inputs[i] for i in iu], outputs=[self.outputs[i] for i in iy],
                               name=self.name)
