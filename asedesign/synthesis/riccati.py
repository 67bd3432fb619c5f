"""Riccati H-infinity synthesis (``control.hinfsyn``, slycot) with the same certificate as the LMI.

A fast alternative for regular plants (D12, D21 full rank, no imaginary-axis zeros): the
generalized plant of a wing with our weights is regular. The DGKF assumptions are checked **before**
slycot is called (:func:`check_regular`): a continuous-time plant, the partition sizes, ``(A, B2)``
stabilisable and ``(C2, A)`` detectable, ``D12`` of full column rank, ``D21`` of full row rank and no
invariant zeros of ``(A, B2, C1, D12)`` or ``(A, B1, C2, D21)`` on the imaginary axis. A plant that
fails one is refused with an :class:`~asedesign.errors.InputError` naming the broken assumption (and
pointing at :func:`~asedesign.synthesis.hinf_lmi`, which needs none of the rank conditions), instead
of reaching ``sb10ad``, which on ``D12 = D21 = 0`` iterates for minutes. The controller is certified exactly
as :func:`asedesign.synthesis.hinf_lmi` certifies its own: closed-loop poles stable and the
closed-loop H-infinity norm by the Hamiltonian method (:func:`asedesign.lti.hinf_norm`) within
``gamma (1 + 1e-3)``. A failed certificate is a failed result, never a design.
"""
from __future__ import annotations

import logging
import time

import numpy as np

from ..errors import CertificateError, InputError, MissingDependencyError, SolverError
from ..lti import as_statespace, hinf_norm, ss_arrays
from ..solvers import SolveInfo, SolverStatus
from .lmi import HinfResult, closed_loop, loop_shift_d22

__all__ = ["hinf_riccati", "check_regular", "central_controller"]

log = logging.getLogger(__name__)

CERT_RTOL = 1e-3

#: Relative tolerance of the rank and imaginary-axis tests of :func:`check_regular` [-].
REGULAR_RTOL = 1e-9

_LMI_HINT = "; hinf_lmi (the LMI synthesis) needs no rank condition on D12, D21"


def _rank(M: np.ndarray, scale: float) -> int:
    if M.size == 0:
        return 0
    s = np.linalg.svd(M, compute_uv=False)
    return int(np.sum(s > REGULAR_RTOL * max(scale, np.finfo(float).tiny)))


def _uncontrollable_mode(A: np.ndarray, B: np.ndarray, modes: np.ndarray, scale: float):
    """The first of ``modes`` at which ``[A - lam I, B]`` loses row rank (PBH), else None."""
    n = A.shape[0]
    for lam in modes:
        M = np.hstack([A - lam * np.eye(n), B])
        if np.linalg.svd(M, compute_uv=False)[-1] <= REGULAR_RTOL * scale:
            return lam
    return None


def _imaginary_zero(A, B, C, D, scale: float):
    """An invariant zero of ``(A, B, C, D)`` on the imaginary axis (D of full column rank), else None.

    With ``D^+`` the pseudo-inverse, ``[A - s I, B; C, D] [x; u] = 0`` gives ``u = -D^+ C x``, so the
    zeros are the eigenvalues ``s`` of ``A_z = A - B D^+ C`` whose eigenvectors ``C_z = (I - D D^+) C``
    cannot see (PBH test on the pair ``(A_z, C_z)``)."""
    Dp = np.linalg.pinv(D)
    Az = A - B @ Dp @ C
    Cz = C - D @ (Dp @ C)
    scale = max(scale, float(np.linalg.norm(Az, 2)))
    ev = np.linalg.eigvals(Az)
    axis = ev[np.abs(ev.real) <= 1e-8 * np.maximum(1.0, np.abs(ev))]
    lam = _uncontrollable_mode(Az.conj().T, Cz.conj().T, axis.conj(), scale)
    return None if lam is None else np.conj(lam)


def check_regular(P, nmeas: int, ncon: int) -> None:
    """Refuse a generalized plant the Riccati (DGKF) synthesis cannot solve; return None if regular.

    Parameters
    ----------
    P : control.StateSpace or (A, B, C, D)
        Generalized plant in the ``control.hinfsyn`` partition (last ``nmeas`` outputs measured,
        last ``ncon`` inputs controls).
    nmeas, ncon : int
        Measurements and controls [-].

    Raises
    ------
    InputError
        Discrete time; bad partition sizes; ``(A, B2)`` not stabilisable or ``(C2, A)`` not
        detectable; ``D12`` without full column rank or ``D21`` without full row rank; an invariant
        zero of ``(A, B2, C1, D12)`` or ``(A, B1, C2, D21)`` on the imaginary axis. Each names the
        assumption and the value that breaks it.
    """
    dt = getattr(P, "dt", 0)
    if dt not in (0, None) and dt is not False:
        raise InputError("P", f"dt = {dt}", "must be a continuous-time plant (dt = 0): hinf_riccati solves the "
                         "continuous-time Riccati equations")
    A, B, C, D = ss_arrays(P)
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    for name, v, top in (("nmeas", nmeas, p), ("ncon", ncon, m)):
        if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or not 1 <= v < top:
            raise InputError(name, v, f"must be an integer in 1..{top - 1} (at least one "
                             f"{'performance output' if name == 'nmeas' else 'disturbance'} must remain)")
    if n == 0:
        raise InputError("P", "static plant", "must have at least one state")
    nw, nz = m - ncon, p - nmeas
    B1, B2, C1, C2 = B[:, :nw], B[:, nw:], C[:nz], C[nz:]
    D12, D21 = D[:nz, nw:], D[nz:, :nw]
    scale = max(float(np.linalg.norm(np.block([[A, B], [C, D]]), 2)), 1.0)
    if _rank(D12, scale) < ncon:
        raise InputError("P.D12", f"rank {_rank(D12, scale)} (||D12|| = {np.linalg.norm(D12, 2):.3g})",
                         f"must have full column rank {ncon} (every control penalised directly){_LMI_HINT}")
    if _rank(D21, scale) < nmeas:
        raise InputError("P.D21", f"rank {_rank(D21, scale)} (||D21|| = {np.linalg.norm(D21, 2):.3g})",
                         f"must have full row rank {nmeas} (noise on every measurement){_LMI_HINT}")
    ev = np.linalg.eigvals(A)
    unstable = ev[ev.real >= -1e-9 * scale]
    lam = _uncontrollable_mode(A, B2, unstable, scale)
    if lam is not None:
        raise InputError("P", f"mode {lam:.6g} rad/s", "(A, B2) must be stabilisable: this closed right-half-plane "
                         "mode cannot be controlled")
    lam = _uncontrollable_mode(A.T, C2.T, unstable, scale)
    if lam is not None:
        raise InputError("P", f"mode {lam:.6g} rad/s", "(C2, A) must be detectable: this closed right-half-plane "
                         "mode cannot be observed")
    z = _imaginary_zero(A, B2, C1, D12, scale)
    if z is not None:
        raise InputError("P", f"zero {z:.6g} rad/s", "[A - jwI, B2; C1, D12] must have full column rank for every w "
                         f"(an invariant zero of the control channel is on the imaginary axis){_LMI_HINT}")
    z = _imaginary_zero(A.T, C2.T, B1.T, D21.T, scale)
    if z is not None:
        raise InputError("P", f"zero {z:.6g} rad/s", "[A - jwI, B1; C2, D21] must have full row rank for every w "
                         f"(an invariant zero of the measurement channel is on the imaginary axis){_LMI_HINT}")


def hinf_riccati(P, nmeas: int, ncon: int) -> HinfResult:
    """Full-order H-infinity controller by the Riccati (DGKF) formulas, certified.

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant, ``control.hinfsyn`` partition (last ``nmeas`` outputs, last ``ncon`` inputs).

    Returns
    -------
    HinfResult
        ``gamma_opt`` = ``gamma`` = the gamma reported by slycot's gamma iteration.

    Raises
    ------
    InputError
        The plant breaks a DGKF assumption (:func:`check_regular`), checked before slycot runs.
    MissingDependencyError
        slycot (the Fortran backend of ``control.hinfsyn``) is not installed.
    SolverError
        hinfsyn failed (e.g. a singular plant).
    CertificateError
        The controller does not pass the certificate.
    """
    import control

    check_regular(P, nmeas, ncon)  # refuse before sb10ad, which can iterate for minutes on a singular plant
    try:  # control.hinfsyn needs slycot; without it, say so in one line instead of "can't find sb10ad"
        import slycot  # noqa: F401
    except ImportError:
        raise MissingDependencyError("slycot", "the Riccati H-infinity synthesis (control.hinfsyn)",
                                     '[design] synthesis = "lmi" in the problem file, or asedesign synthesize --lmi') from None
    t0 = time.perf_counter()
    try:
        K, _, gam, _ = control.hinfsyn(P, nmeas, ncon)
    except Exception as exc:  # slycot raises its own error types
        info = SolveInfo("hinfsyn", SolverStatus.FAILED, type(exc).__name__, None, time.perf_counter() - t0, str(exc))
        raise SolverError(f"hinfsyn failed: {exc}", info) from None
    gam = float(gam)
    return _certified(P, (K.A, K.B, K.C, K.D), nmeas, ncon, gam, solver="hinfsyn", t0=t0, what="Riccati controller",
                      describe=lambda cl, n: f"gamma={gam:.6g}, certified ||T_zw||_inf={cl:.6g}, order {n}")


def _certified(P, K, nmeas: int, ncon: int, gamma: float, *, solver: str, t0: float, what: str, describe,
               gamma_opt: float | None = None, source: str = "") -> HinfResult:
    """The certificate of both Riccati routes: closed-loop poles of ``F_l(P, K)`` stable and its
    Hamiltonian-method norm within ``gamma (1 + CERT_RTOL)``; the result, or a :class:`CertificateError`
    carrying it. ``K = (Ak, Bk, Ck, Dk)``; ``describe(cl, order)`` is the message."""
    Acl, Bcl, Ccl, Dcl = closed_loop(P, K, nmeas, ncon)
    poles = np.linalg.eigvals(Acl)
    cl = hinf_norm((Acl, Bcl, Ccl, Dcl)).value if np.max(poles.real) < 0 else float("inf")
    elapsed = time.perf_counter() - t0
    ok = bool(np.isfinite(cl) and cl <= gamma * (1 + CERT_RTOL))
    status = SolverStatus.OPTIMAL if ok else SolverStatus.CERTIFICATE_FAILED
    Kss = as_statespace(*K, inputs=list(P.output_labels)[-nmeas:], outputs=list(P.input_labels)[-ncon:], name="K")
    msg = describe(cl, Kss.nstates)
    info = SolveInfo(solver, status, "ok" if ok else "certificate_failed", None, elapsed, msg)
    extra = {"source": source, "gamma_upper": cl} if source else {}
    res = HinfResult(Kss if ok else None, float(gamma if gamma_opt is None else gamma_opt), float(gamma), cl, poles,
                     status, info, None, elapsed, Kss.nstates, message=msg,
                     rejected_controller=None if ok else Kss, **extra)
    if not ok:
        exc = CertificateError(f"{what} failed its certificate: {msg}")
        exc.result = res
        raise exc
    return res


def central_controller(P, nmeas: int, ncon: int, gamma: float, *, gamma_opt: float | None = None) -> HinfResult:
    """The central (Glover-Doyle) H-infinity controller at a given level ``gamma``, certified.

    At ``gamma`` above the optimum the suboptimal controllers form a family; the central one (the
    free parameter ``Q = 0``, slycot ``sb10fd``) is the unique member built from the stabilising
    solutions of the two Riccati equations at ``gamma``, so it depends continuously on the plant --
    unlike a controller reconstructed from an LMI solution, which is whichever point of the
    suboptimal set the solver stops at (``docs/pipeline.md``, "Reproducibility"). ``D22 != 0`` is
    removed before and restored after (``K = K0 (I + D22 K0)^-1``). The certificate is that of
    :func:`hinf_riccati`: closed-loop poles stable and the Hamiltonian-method norm within
    ``gamma (1 + 1e-3)``.

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant, ``control.hinfsyn`` partition; must be regular (:func:`check_regular`).
    nmeas, ncon : int
        Measurements and controls [-].
    gamma : float
        Level (> the optimum) [same units as the plant's gain].
    gamma_opt : float, optional
        The optimum if known (e.g. :func:`~asedesign.synthesis.hinf_lmi`'s), recorded in the result;
        default ``gamma``.

    Returns
    -------
    HinfResult
        ``source = "central"``.

    Raises
    ------
    InputError
        ``gamma`` not a finite number > 0; the plant breaks a DGKF assumption.
    MissingDependencyError
        slycot is not installed.
    SolverError
        ``sb10fd`` fails (``gamma`` at or below the optimum, or a Riccati equation without a
        stabilising solution).
    CertificateError
        The controller does not pass the certificate.
    """
    if isinstance(gamma, bool) or not isinstance(gamma, (int, float, np.floating)) or not (np.isfinite(gamma) and gamma > 0):
        raise InputError("gamma", gamma, "must be a finite number > 0")
    check_regular(P, nmeas, ncon)
    try:
        import slycot
    except ImportError:
        raise MissingDependencyError("slycot", "the central H-infinity controller (sb10fd)",
                                     'lmi_controller = "lmi" in the [design] section') from None
    A, B, C, D = ss_arrays(P)
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    D0 = D.copy()
    D22 = D[p - nmeas:, m - ncon:].copy()
    D0[p - nmeas:, m - ncon:] = 0.0
    t0 = time.perf_counter()
    try:
        Ak, Bk, Ck, Dk, rcond = slycot.sb10fd(n, m, p, ncon, nmeas, float(gamma), A, B, C, D0)
        K = loop_shift_d22((Ak, Bk, Ck, Dk), D22)
    except Exception as exc:  # slycot raises its own error types; a singular I + Dk D22 a LinAlgError
        info = SolveInfo("sb10fd", SolverStatus.FAILED, type(exc).__name__, None, time.perf_counter() - t0, str(exc))
        raise SolverError(f"central controller at gamma = {float(gamma):.6g} failed (sb10fd): {exc}", info) from None
    return _certified(P, K, nmeas, ncon, float(gamma), solver="sb10fd", t0=t0, what="central controller",
                      gamma_opt=gamma_opt, source="central",
                      describe=lambda cl, order: (f"central controller at gamma={float(gamma):.6g}: certified "
                                                  f"||T_zw||_inf={cl:.6g}, order {order}, Riccati rcond X "
                                                  f"{rcond[2]:.2g}, Y {rcond[3]:.2g}"))
