"""Full-order H-infinity output-feedback synthesis by LMIs (cvxpy + Clarabel), certified.

Method (details and choices in ``docs/synthesis.md``):

1. **Checks and scaling.** Partition sizes and finiteness are checked; the plant is
   state-balanced (diagonal similarity, powers of two), its frequency axis is normalised
   (``s = omega0 s~``; the H-infinity norm is invariant), the control inputs and measurements are
   compressed to an orthonormal basis of ``range [B2; D12]`` and ``range [C2 D21]^T`` (controls or
   measurements with no effect are dropped; the controller is mapped back afterwards).
   ``(A, B2)`` stabilisable and ``(C2, A)`` detectable are checked by the PBH test.
2. **gamma minimisation** (Gahinet & Apkarian 1994; Iwasaki & Skelton 1994, projected form) in
   the Lyapunov variables ``R, S`` and ``gamma``::

       [N_R 0; 0 I]' [A R + R A', R C1', B1; C1 R, -g I, D11; B1', D11', -g I] [N_R 0; 0 I] < 0
       [N_S 0; 0 I]' [A'S + S A, S B1, C1'; B1' S, -g I, D11'; C1, D11, -g I] [N_S 0; 0 I] < 0
       [R I; I S] >= 0,        R <= beta I,  S <= beta I

   with ``N_R`` a basis of ``ker [B2' D12']`` and ``N_S`` of ``ker [C2 D21]``. No rank or
   imaginary-axis-zero assumption is needed. ``D22`` is removed by a loop shift.
   A solver point is accepted only if it satisfies the LMIs (checked in numpy); a stalled
   Clarabel run is retried with a relaxed reduced gap tolerance.
3. **gamma normalisation, conditioning, verification.** An observer-based (LQG) controller,
   certified on the original plant, gives an upper bound ``lqg_gamma`` that normalises ``w, z`` so
   the SDP sees gamma ~ 1. The SDP minimises ``gamma + lam t`` with ``R, S <= t I``, ``t <= beta``
   (``lam = conditioning``, a well-conditioned near-optimal point). Its point is verified in numpy:
   ``(a R, a S)`` with the coupling made exact, gamma raised until the LMIs hold (``gamma_lmi``).
4. **Refinement.** When the bound on ``R, S`` is active and its multiplier predicts a relative gain
   above ``refine_tol``, the gamma minimisation is re-solved in the coordinates that balance the
   previous ``(R, S)``, up to ``refine`` times (``gamma_sequence``); a bound cut by the retries of a
   numerical failure is tried again at its requested value there, and kept when it pays (AC7, AC18).
5. **Reconstruction** at ``gamma_b = (1 + backoff) gamma_lmi`` in balanced, gamma-normalised
   coordinates: the closed-form Iwasaki-Skelton formula and the closed-form (eliminated)
   change-of-variables form from ``(a Sigma, a Sigma)`` (no further SDP; accepted when certified and
   not ill-conditioned); else the same closed forms built at raised levels ``f gamma_b`` (``f`` up to 2,
   certified against ``gamma_b`` itself, only well-conditioned candidates certified); else the
   closed-form back-off, the verified point moved towards a strictly
   feasible point built from the LQG closed loop (no SDP either); else one controller SDP at the
   fixed closed-loop Lyapunov matrix; else (last resorts) the projected back-off, the less extreme
   levels and the change-of-variables LMI of Scherer, Gahinet & Chilali (1997). A certified candidate
   refused only for its fast controller poles is delivered when the SDP fallback is no slower; a
   certified reconstruction more than 0.1 % worse than the LQG cross-check controller is replaced by it;
   when the LQG norm is more than 10 % below the LMI level, no SDP reconstruction is tried and the LQG
   controller is delivered if the closed-form ones give nothing.
6. **Certificate.** On the original (unscaled, ``D22`` included) plant: closed-loop poles in the open
   left half-plane and ``||T_zw||_inf`` by the Hamiltonian level-set method of
   :func:`asedesign.lti.hinf_norm` (never below ``sigma_max`` sampled on a frequency grid and refined
   around its local maxima) must be ``<= gamma_b (1 + 1e-3)``. Otherwise the result has status
   ``CERTIFICATE_FAILED`` and no controller. ``gamma_opt = min(gamma_lmi, certified norms of the
   delivered controller, the LQG controller and the certified candidates refused as ill-conditioned)``;
   ``attained`` says whether the infimum is attained within the bounds.
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.linalg as sla

from .._arrays import readonly, set_array
from ..errors import CertificateError, InputError, SolverError
from ..lti import as_statespace, freqresp_sigma_max, hinf_norm, ss_arrays
from ..solvers import SolveInfo, SolverStatus, check_sdp_solver, solve_cvxpy
from .minimal import minimal_plant

__all__ = ["HinfResult", "hinf_lmi", "closed_loop", "loop_shift_d22"]

log = logging.getLogger(__name__)

CERT_RTOL = 1e-3  # certified norm may exceed the reported gamma by at most this fraction
SLOW_FRACTION = 1e-5  # direct-path closed loops: max Re pole below -min(this omega0, 0.1 x slowest stable decay)
DIRECT_SPEED = 1e8  # direct-path controllers: poles at most this times the plant's frequency scale
LADDER = (1.003, 1.06, 1.3, 2.0)  # raised construction levels of _direct_ladder (x gamma_b)
LQG_FIRST = 0.1  # LQG norm more than this fraction below the LMI level: no SDP reconstruction (_reconstruct)
MINIMAL_STATES = 20  # hinf_lmi(minimal=None): plants above this many states are solved on their minimal realisation


@dataclass(frozen=True, eq=False)
class HinfResult:
    """Outcome of :func:`hinf_lmi`.

    Attributes
    ----------
    controller : control.StateSpace or None
        The certified full-order controller ``u = K y`` (inputs = measurements, outputs = controls);
        ``None`` when the result failed (``status`` not ok).
    gamma_opt : float
        Best certified value of the optimum: ``min(gamma_lmi, gamma_upper)`` (see Notes).
    gamma : float
        Bound the delivered controller is certified for (``gamma_b = (1 + backoff) gamma_lmi``).
    closed_loop_hinf : float
        ``||T_zw||_inf`` of the closed loop on the original plant, computed independently.
    closed_loop_poles : numpy.ndarray
        Closed-loop poles [rad/s].
    status : SolverStatus
        ``OPTIMAL`` (or ``OPTIMAL_INACCURATE``) when certified; ``CERTIFICATE_FAILED``,
        ``INFEASIBLE``, ``NUMERICAL_ERROR``, ... otherwise.
    info : SolveInfo
        Solver report of the gamma minimisation (``message`` holds the failure reason).
    backoff_info : SolveInfo or None
        Solver report of the back-off (conditioning) solve.
    solve_s : float
        Total wall time of the synthesis [s] (both solves, reconstruction and certificate).
    order : int
        Controller order.
    xy_bound : float
        Bound ``t`` on the Lyapunov variables ``X, Y <= t I`` reached in the back-off solve
        (balanced, gamma-normalised coordinates).
    strictness : float
        Strictness margin ``delta`` of the back-off LMI that produced the controller.
    message : str
        Human-readable summary or failure reason.
    rejected_controller : control.StateSpace or None
        A reconstructed controller that failed its certificate (for diagnosis only; never a design).
    n_solves : int
        Number of SDP solves made (gamma minimisation, refinements, back-off solves).
    gamma_lmi : float
        Verified value of the gamma-minimisation LMI (best level): the LMIs hold exactly, checked in
        numpy, at this gamma (it is never below the infimum).
    gamma_upper : float
        Best certified closed-loop norm of a controller exhibited (the delivered one, the LQG
        cross-check controller, a certified candidate not delivered because it is ill-conditioned;
        the norm of the latter is evaluated only when a level test puts it below both the others and
        ``gamma_lmi``, the only case where it changes ``gamma_opt``): an upper bound of the optimum.
    lqg_gamma : float
        Certified closed-loop norm of the observer-based (LQG, Riccati) cross-check controller
        (``inf`` when it does not stabilise).
    attained : bool
        False when the infimum is not attained within the bounds: an exhibited controller undercuts
        ``gamma_lmi`` or the bound multipliers still predict a gain (singular plants whose infimum
        needs growing gains); ``gamma_sequence`` and ``bound_sequence`` then show the trend.
    gamma_sequence, bound_sequence : tuple of float
        Verified gamma and ``max(||R||, ||S||)`` of each gamma level solved (refinements).
    predicted_gain : float
        Relative gamma still predicted by the bound multipliers at the last level.
    gamma_sdp_s : float
        Wall time of the gamma-minimisation SDPs (all levels) [s]; ``solve_s`` is the total.
    n_gamma_solves : int
        Number of gamma levels solved.
    source : str
        Reconstruction that delivered the controller: ``"direct"``, ``"direct-elim"`` (closed-form
        Iwasaki-Skelton / eliminated change-of-variables form at the verified point) or
        ``"direct-interior"`` (closed-form back-off towards the LQG interior point), all without a
        further SDP; ``"omega-sdp"`` (controller SDP), ``"backoff"`` (projected back-off SDP),
        ``"backoff-scg"`` (change-of-variables last resort) or ``"lqg"`` (the LQG cross-check
        controller, delivered when the reconstruction's certified norm is more than 0.1 % above it).
    nstates_removed : int
        Stable uncontrollable / unobservable states of the plant removed before the solve (the
        ``minimal`` option); the controller's order is that of the minimal plant, its certificate
        (``closed_loop_hinf``, ``closed_loop_poles``) is on the full plant.

    Notes
    -----
    ``gamma_opt = min(gamma_lmi, gamma_upper)``: never above the certified norm of an exhibited
    controller (delivered or not: IH has certified candidates at 0.034 whose controller poles at
    2e11 rad/s keep them from delivery), never below a value the LMIs certify.
    """

    controller: object
    gamma_opt: float
    gamma: float
    closed_loop_hinf: float
    closed_loop_poles: np.ndarray
    status: SolverStatus
    info: SolveInfo
    backoff_info: SolveInfo | None
    solve_s: float
    order: int
    xy_bound: float = float("nan")
    strictness: float = float("nan")
    message: str = ""
    rejected_controller: object = None
    n_solves: int = 0
    gamma_lmi: float = float("nan")
    gamma_upper: float = float("inf")
    lqg_gamma: float = float("inf")
    attained: bool = True
    gamma_sequence: tuple = ()
    bound_sequence: tuple = ()
    predicted_gain: float = float("nan")
    gamma_sdp_s: float = float("nan")
    n_gamma_solves: int = 0
    source: str = ""
    nstates_removed: int = 0

    def __post_init__(self):
        set_array(self, "closed_loop_poles",
                  readonly(self.closed_loop_poles, name="closed_loop_poles", shape=(None,), dtype=complex))

    @property
    def ok(self) -> bool:
        """True when the controller passed its certificate."""
        return self.status.ok and self.controller is not None

    def to_dict(self) -> dict:
        """JSON-able summary."""
        return {
            "gamma_opt": self.gamma_opt,
            "gamma": self.gamma,
            "closed_loop_hinf": self.closed_loop_hinf,
            "controller_order": self.order,
            "status": self.status.value,
            "solver": self.info.solver,
            "solve_s": self.solve_s,
            "xy_bound": self.xy_bound,
            "n_solves": self.n_solves,
            "gamma_lmi": self.gamma_lmi,
            "gamma_upper": self.gamma_upper,
            "lqg_gamma": self.lqg_gamma,
            "attained": self.attained,
            "gamma_sequence": list(self.gamma_sequence),
            "bound_sequence": list(self.bound_sequence),
            "predicted_gain": self.predicted_gain,
            "gamma_sdp_s": self.gamma_sdp_s,
            "n_gamma_solves": self.n_gamma_solves,
            "source": self.source,
            "nstates_removed": self.nstates_removed,
            "message": self.message,
        }


# ----------------------------------------------------------------------------------------------
# plant preparation
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class _Scaled:
    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    C2: np.ndarray
    D11: np.ndarray
    D12: np.ndarray
    D21: np.ndarray
    omega0: float
    Su: np.ndarray  # u = Su u~   (nu x nu_r)
    Sy: np.ndarray  # y~ = Sy y   (ny_r x ny)


def _partition(P, nmeas: int, ncon: int):
    A, B, C, D = ss_arrays(P)
    n = A.shape[0]
    m, p = B.shape[1], C.shape[0]
    for name, v in (("nmeas", nmeas), ("ncon", ncon)):
        if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < 1:
            raise InputError(name, v, "must be a positive integer")
    if ncon >= m:
        raise InputError("ncon", ncon, f"must be < number of plant inputs ({m}) so that at least one disturbance remains")
    if nmeas >= p:
        raise InputError("nmeas", nmeas, f"must be < number of plant outputs ({p}) so that at least one performance output remains")
    if n == 0:
        raise InputError("P", "static plant", "must have at least one state")
    nw, nz = m - ncon, p - nmeas
    return (
        A,
        B[:, :nw],
        B[:, nw:],
        C[:nz, :],
        C[nz:, :],
        D[:nz, :nw],
        D[:nz, nw:],
        D[nz:, :nw],
        D[nz:, nw:],
    )


def _balance_states(A, B, C, iters: int = 40) -> np.ndarray:
    """Diagonal state scaling d (powers of 2) balancing rows of [A B] against columns of [A; C].

    Gauss-Seidel sweeps: state ``i`` is rescaled by the power of two nearest to
    ``sqrt(row_i / col_i)``, with ``col_i, row_i`` the norms of column and row ``i`` of
    ``[T^-1 A T; C T]`` and ``[T^-1 A T, T^-1 B]`` less ``|A_ii|`` (``T = diag(d)``). The squared
    off-diagonal sums are formed once per sweep and updated in O(n) when a state is rescaled
    (the scalings are powers of two, so the products are exact).
    """
    n = A.shape[0]
    d = np.ones(n)
    A2 = A * A
    dg2 = np.diag(A2).copy()
    adg = np.sqrt(dg2)
    off = A2 - np.diag(dg2)
    cc, bb = np.sum(C * C, axis=0), np.sum(B * B, axis=1)
    for _ in range(iters):
        changed = False
        d2 = d * d
        cs, rs = off.T @ (1.0 / d2), off @ d2  # sum_k A_ki^2 / d_k^2 and sum_j A_ij^2 d_j^2 (k, j != i)
        for i in range(n):
            col = math.sqrt(d2[i] * (cs[i] + cc[i]) + dg2[i]) - adg[i]
            row = math.sqrt((rs[i] + bb[i]) / d2[i] + dg2[i]) - adg[i]
            if col == 0.0 or row == 0.0:
                continue
            f = 2.0 ** round(0.5 * math.log2(row / col))
            if f != 1.0:
                f2 = f * f
                cs += off[i, :] * ((1.0 / f2 - 1.0) / d2[i])
                rs += off[:, i] * ((f2 - 1.0) * d2[i])
                d[i] *= f
                d2[i] *= f2
                changed = True
        if not changed:
            break
    return d


def _range_basis(M: np.ndarray, rtol: float = 1e-9):
    """Orthonormal factorisation M = U S V' truncated at rtol * s_max."""
    if M.size == 0:
        return M[:, :0], np.zeros(0), M[:0, :].T
    U, s, Vt = np.linalg.svd(M, full_matrices=False)
    r = int(np.sum(s > rtol * max(s[0], np.finfo(float).tiny))) if s.size else 0
    return U[:, :r], s[:r], Vt[:r].T


def _null_basis(M: np.ndarray, rtol: float = 1e-9) -> np.ndarray:
    """Orthonormal basis of ker M (columns)."""
    ncol = M.shape[1]
    if M.shape[0] == 0:
        return np.eye(ncol)
    _, s, Vt = np.linalg.svd(M, full_matrices=True)
    r = int(np.sum(s > rtol * max(s[0] if s.size else 0.0, np.finfo(float).tiny)))
    return Vt[r:].T


def _pbh_check(A, B, *, what: str, unit: float = 1.0):
    """Raise InputError when a closed-RHP mode of A is uncontrollable from B (PBH test)."""
    n = A.shape[0]
    ev = np.linalg.eigvals(A)
    scale = max(np.linalg.norm(A, 2), np.linalg.norm(B, 2), 1e-300)
    for lam in ev[ev.real >= -1e-9 * scale]:
        M = np.hstack([A - lam * np.eye(n), B])
        smin = np.linalg.svd(M, compute_uv=False)[-1] if M.size else 0.0
        if smin <= 1e-9 * scale:
            raise InputError(
                "P",
                f"mode {lam * unit:.6g}",
                f"{what}: this closed right-half-plane mode cannot be {'controlled' if 'stabil' in what else 'observed'}",
            )


def _prepare(A, B1, B2, C1, C2, D11, D12, D21, *, balance: bool) -> _Scaled:
    n = A.shape[0]
    if balance:
        d = _balance_states(A, np.hstack([B1, B2]), np.vstack([C1, C2]))
    else:
        d = np.ones(n)
    Ti, T = 1.0 / d, d
    A = A * (T[None, :] * Ti[:, None])
    B1, B2 = Ti[:, None] * B1, Ti[:, None] * B2
    C1, C2 = C1 * T[None, :], C2 * T[None, :]
    # frequency normalisation s = omega0 s~ : A -> A/w0, B -> B/sqrt(w0), C -> C/sqrt(w0)
    w0 = float(np.linalg.norm(A, 2)) if balance else 1.0
    if not np.isfinite(w0) or w0 <= 0:
        w0 = 1.0
    rw = np.sqrt(w0)
    A = A / w0
    B1, B2, C1, C2 = B1 / rw, B2 / rw, C1 / rw, C2 / rw
    # compress controls and measurements
    Ub, sb, Vb = _range_basis(np.vstack([B2, D12]))
    if sb.size == 0:
        raise InputError("P", "B2 = 0 and D12 = 0", "the control inputs have no effect on the plant")
    Su = Vb / sb[None, :]  # u = Su u~ -> [B2; D12] Su = Ub (orthonormal columns)
    Uc, sc, Vc = _range_basis(np.hstack([C2, D21]))
    if sc.size == 0:
        raise InputError("P", "C2 = 0 and D21 = 0", "the measurements carry no information")
    Sy = (Uc / sc[None, :]).T  # y~ = Sy y -> Sy [C2 D21] = Vc' (orthonormal rows)
    B2, D12 = B2 @ Su, D12 @ Su
    C2, D21 = Sy @ C2, Sy @ D21
    return _Scaled(A, B1, B2, C1, C2, D11, D12, D21, w0, Su, Sy)


# ----------------------------------------------------------------------------------------------
# LMIs
# ----------------------------------------------------------------------------------------------
def _sym(M):
    return 0.5 * (M + M.T)


def _build_lmis(sp: _Scaled, R, S, g, eps: float, delta=None):
    import cvxpy as cp

    A, B1, B2, C1, C2, D11, D12, D21 = sp.A, sp.B1, sp.B2, sp.C1, sp.C2, sp.D11, sp.D12, sp.D21
    nw, nz = B1.shape[1], C1.shape[0]
    NR = _null_basis(np.hstack([B2.T, D12.T]))
    NS = _null_basis(np.hstack([C2, D21]))
    cons = []
    # eq. (GA-1): projection onto ker [B2' D12']
    T1 = sla.block_diag(NR, np.eye(nw))
    M1 = cp.bmat(
        [
            [A @ R + R @ A.T, R @ C1.T, B1],
            [C1 @ R, -g * np.eye(nz), D11],
            [B1.T, D11.T, -g * np.eye(nw)],
        ]
    )
    L1 = _sym(T1.T @ M1 @ T1)
    cons.append(L1 << -(eps if delta is None else delta) * np.eye(L1.shape[0]))
    # eq. (GA-2): projection onto ker [C2 D21]
    T2 = sla.block_diag(NS, np.eye(nz))
    M2 = cp.bmat(
        [
            [A.T @ S + S @ A, S @ B1, C1.T],
            [B1.T @ S, -g * np.eye(nw), D11.T],
            [C1, D11, -g * np.eye(nz)],
        ]
    )
    L2 = _sym(T2.T @ M2 @ T2)
    cons.append(L2 << -(eps if delta is None else delta) * np.eye(L2.shape[0]))
    return cons


def _point_violation(sp: _Scaled, R, S, g) -> float:
    """Largest violation of the projected LMIs and the coupling at (R, S, gamma), relative to
    ``max(1, gamma, ||R||, ||S||)`` (0 when feasible)."""
    A, B1, B2, C1, C2, D11, D12, D21 = sp.A, sp.B1, sp.B2, sp.C1, sp.C2, sp.D11, sp.D12, sp.D21
    nw, nz = B1.shape[1], C1.shape[0]
    NR = _null_basis(np.hstack([B2.T, D12.T]))
    NS = _null_basis(np.hstack([C2, D21]))
    M1 = np.block([[A @ R + R @ A.T, R @ C1.T, B1], [C1 @ R, -g * np.eye(nz), D11], [B1.T, D11.T, -g * np.eye(nw)]])
    M2 = np.block([[A.T @ S + S @ A, S @ B1, C1.T], [B1.T @ S, -g * np.eye(nw), D11.T], [C1, D11, -g * np.eye(nz)]])
    T1, T2 = sla.block_diag(NR, np.eye(nw)), sla.block_diag(NS, np.eye(nz))
    e1 = np.linalg.eigvalsh(_sym(T1.T @ M1 @ T1)).max() if T1.shape[1] else 0.0
    e2 = np.linalg.eigvalsh(_sym(T2.T @ M2 @ T2)).max() if T2.shape[1] else 0.0
    scale = max(1.0, abs(g), np.linalg.norm(R, 2), np.linalg.norm(S, 2))
    # coupling, scale-free: [R I; I S] >= 0  <=>  R > 0 and eig(R S) >= 1
    if np.linalg.eigvalsh(R).min() <= 0:
        return float("inf")
    e3 = 1e-2 * (1.0 - float(np.min(np.linalg.eigvals(R @ S).real)))  # 1e-3 below 1 -> 1e-5
    return max(e1 / scale, e2 / scale, e3, 0.0)


def _solve_gamma(sp: _Scaled, *, solver, beta, eps, options, lam: float = 0.0):
    """gamma minimisation: ``min gamma + lam t`` s.t. the projected LMIs (strict by ``eps``), the
    coupling ``[R I; I S] >= 0`` and ``R, S <= t I``, ``t <= beta``.

    ``lam > 0`` (conditioning) selects, among the near-optimal points, one with small Lyapunov
    matrices; the price in gamma is at most ``lam (beta - t)``. Returns ``(info, gamma, R, S, gain)``
    with ``gain = beta y`` (``y`` the multiplier of ``t <= beta``), the first-order gamma still to be
    gained by a larger bound (``-d gamma / d log beta``); ``gamma, R, S = None`` on failure.
    """
    import cvxpy as cp

    n = sp.A.shape[0]
    R = cp.Variable((n, n), symmetric=True)
    S = cp.Variable((n, n), symmetric=True)
    g = cp.Variable()
    t = cp.Variable()
    I = np.eye(n)
    cons = _build_lmis(sp, R, S, g, eps)
    cap = t <= beta
    cons += [cp.bmat([[R, I], [I, S]]) >> 0, g >= 0, R << t * I, S << t * I, cap]
    prob = cp.Problem(cp.Minimize(g + lam * t if lam > 0 else g), cons)
    info = solve_cvxpy(prob, solver=solver, **options)
    if not info.ok or g.value is None or R.value is None:
        return info, None, None, None, float("inf")
    Rv, Sv, gv = _sym(np.asarray(R.value)), _sym(np.asarray(S.value)), float(g.value)
    viol = _point_violation(sp, Rv, Sv, gv)
    if viol > 1e-5:
        # an "inaccurate" point that violates the LMIs (seen with relaxed tolerances) is no optimum
        msg = f"solver point violates the LMIs by {viol:.2g} (relative)"
        log.debug("gamma solve rejected: %s", msg)
        return (SolveInfo(info.solver, SolverStatus.NUMERICAL_ERROR, info.raw_status, info.iterations, info.solve_s, msg),
                None, None, None, float("inf"))
    try:
        gain = float(beta * np.asarray(cap.dual_value).item())
    except (TypeError, ValueError, AttributeError):
        gain = float("inf")
    if not np.isfinite(gain):
        gain = float("inf")
    return info, gv, Rv, Sv, max(gain, 0.0)


def _lmi_max_eigs(sp: _Scaled, R, S, g):
    """Largest eigenvalues of the two projected LMIs at ``(R, S, gamma)``, in numpy."""
    return _lmi_evaluator(sp)(R, S, g)


def _lmi_evaluator(sp: _Scaled):
    """``f(R, S, gamma) -> (max eig LMI 1, max eig LMI 2)`` with the projections computed once."""
    A, B1, B2, C1, C2, D11, D12, D21 = sp.A, sp.B1, sp.B2, sp.C1, sp.C2, sp.D11, sp.D12, sp.D21
    nw, nz = B1.shape[1], C1.shape[0]
    T1 = sla.block_diag(_null_basis(np.hstack([B2.T, D12.T])), np.eye(nw))
    T2 = sla.block_diag(_null_basis(np.hstack([C2, D21])), np.eye(nz))
    # M = G X H' + H X G' + K - g E, projected: T' M T
    n = A.shape[0]
    G1 = T1.T @ np.vstack([A, C1, np.zeros((nw, n))])
    H1 = T1.T @ np.vstack([np.eye(n), np.zeros((nz + nw, n))])
    G2 = T2.T @ np.vstack([A.T, B1.T, np.zeros((nz, n))])
    H2 = T2.T @ np.vstack([np.eye(n), np.zeros((nw + nz, n))])
    K1 = T1.T @ np.block([[np.zeros((A.shape[0], A.shape[0] + nz)), B1], [np.zeros((nz, A.shape[0] + nz)), D11],
                          [B1.T, D11.T, np.zeros((nw, nw))]]) @ T1
    K2 = T2.T @ np.block([[np.zeros((A.shape[0], A.shape[0] + nw)), C1.T], [np.zeros((nw, A.shape[0] + nw)), D11.T],
                          [C1, D11, np.zeros((nz, nz))]]) @ T2
    E1 = T1.T @ sla.block_diag(np.zeros((A.shape[0], A.shape[0])), np.eye(nz + nw)) @ T1
    E2 = T2.T @ sla.block_diag(np.zeros((A.shape[0], A.shape[0])), np.eye(nw + nz)) @ T2

    def f(R, S, g):
        X1 = G1 @ R @ H1.T
        X2 = G2 @ S @ H2.T
        e1 = float(np.linalg.eigvalsh(_sym(X1 + X1.T + K1 - g * E1)).max()) if T1.shape[1] else -np.inf
        e2 = float(np.linalg.eigvalsh(_sym(X2 + X2.T + K2 - g * E2)).max()) if T2.shape[1] else -np.inf
        return e1, e2

    return f


def _verified_gamma(sp: _Scaled, R, S, g):
    """Smallest ``gamma' >= a g`` at which ``(a R, a S)`` satisfies the LMIs exactly in numpy.

    ``a = max(1, 1 / sigma_min)``, ``sigma^2 = eig(R S)``, makes the coupling hold
    (``eig(a R a S) >= 1``); the gamma blocks are then made negative by raising gamma (search on a
    geometric grid of relative steps from 1e-10, then bisection). Returns ``(gamma', T, a sigma)``
    with ``T`` the balancing transform (``T^-1 R T^-T = T' S T = Sigma``), or ``(inf, None, None)``
    when no raise up to 10 % restores feasibility (a violation gamma cannot repair).
    """
    T, sig = _balancing_transform(R, S)
    if T is None:
        return float("inf"), None, None
    a = max(1.0, 1.0 / float(sig.min()))
    sig = a * sig
    ev = _lmi_evaluator(_transform(sp, T))
    D = np.diag(sig)
    g0 = a * max(g, 0.0)

    def ok(gg):
        return max(ev(D, D, gg)) < 0.0

    if ok(g0):
        return g0, T, sig
    lo, hi, step = g0, None, 1e-10
    while step <= 0.1:
        cand = g0 * (1.0 + step) + step * 1e-6
        if ok(cand):
            hi = cand
            break
        lo, step = cand, step * 10.0
    if hi is None:
        return float("inf"), None, None
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return hi, T, sig


def _lqg_bound(sp: _Scaled, full, D22, nmeas, ncon):
    """An observer-based (LQG, Riccati) controller on the scaled plant, certified on the original one.

    Cheap (two Riccati equations); its certified closed-loop norm is an upper bound of the optimum
    that the LMI result is checked against, it sets the gamma normalisation of the SDP, and its closed
    loop gives the interior point of the closed-form back-off (:func:`_interior_point`).
    Returns ``(norm, Omega)`` (``Omega = [Ak Bk; Ck Dk]`` in the coordinates of ``sp``, no ``D22``)
    or ``(inf, None)``.
    """
    A, B1, B2, C1, C2, D12, D21 = sp.A, sp.B1, sp.B2, sp.C1, sp.C2, sp.D12, sp.D21
    n, e = A.shape[0], 1e-6
    try:
        X = sla.solve_continuous_are(A, B2, C1.T @ C1 + e * np.eye(n), D12.T @ D12 + e * np.eye(B2.shape[1]),
                                     s=C1.T @ D12)
        F = -np.linalg.solve(D12.T @ D12 + e * np.eye(B2.shape[1]), B2.T @ X + D12.T @ C1)
        V = D21 @ D21.T + e * np.eye(C2.shape[0])
        Y = sla.solve_continuous_are(A.T, C2.T, B1 @ B1.T + e * np.eye(n), V, s=B1 @ D21.T)
        Lg = -(Y @ C2.T + B1 @ D21.T) @ np.linalg.inv(V)
        Om = np.block([[A + B2 @ F + Lg @ C2, -Lg], [F, np.zeros((F.shape[0], C2.shape[0]))]])
        K = _unscale_controller(sp, Om, D22)
        Acl, Bcl, Ccl, Dcl = _loop_arrays(full, nmeas, ncon, K)  # closed_loop's arithmetic, on arrays
        poles = np.linalg.eigvals(Acl)
        if not np.all(np.isfinite(poles)) or np.max(poles.real) >= 0:
            return float("inf"), None
        return _certified_norm(Acl, Bcl, Ccl, Dcl, poles), Om
    except (np.linalg.LinAlgError, ValueError, InputError):
        return float("inf"), None


def _solve_backoff(sp: _Scaled, gamma_b, *, solver, delta, coupling, options, wk=1.0):
    """Change-of-variables LMI (Scherer, Gahinet & Chilali 1997) at gamma_b, conditioned.

    Minimises ``t + tk`` with ``X, Y <= t I``, ``||[Ah Bh; Ch Dh]|| <= tk``, the LMI strict by
    ``delta`` and ``[X I; I Y] >= coupling * I``.
    """
    import cvxpy as cp

    A, B1, B2, C1, C2, D11, D12, D21 = sp.A, sp.B1, sp.B2, sp.C1, sp.C2, sp.D11, sp.D12, sp.D21
    n, nw, nz = A.shape[0], B1.shape[1], C1.shape[0]
    nu, ny = B2.shape[1], C2.shape[0]
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((n, n), symmetric=True)
    Ah = cp.Variable((n, n))
    Bh = cp.Variable((n, ny))
    Ch = cp.Variable((nu, n))
    Dh = cp.Variable((nu, ny))
    t = cp.Variable()
    tk = cp.Variable()
    g = gamma_b
    M11 = A @ X + B2 @ Ch
    M21 = Ah + (A + B2 @ Dh @ C2).T
    M22 = Y @ A + Bh @ C2
    M31 = (B1 + B2 @ Dh @ D21).T
    M32 = (Y @ B1 + Bh @ D21).T
    M41 = C1 @ X + D12 @ Ch
    M42 = C1 + D12 @ Dh @ C2
    M43 = D11 + D12 @ Dh @ D21
    M = cp.bmat([
        [M11 + M11.T, M21.T, M31.T, M41.T],
        [M21, M22 + M22.T, M32.T, M42.T],
        [M31, M32, -g * np.eye(nw), M43.T],
        [M41, M42, M43, -g * np.eye(nz)],
    ])
    I = np.eye(n)
    Om = cp.bmat([[Ah, Bh], [Ch, Dh]])
    cons = [
        _sym(M) << -delta * np.eye(2 * n + nw + nz),
        cp.bmat([[X, I], [I, Y]]) >> coupling * np.eye(2 * n),
        X << t * I,
        Y << t * I,
        cp.bmat([[tk * np.eye(n + nu), Om], [Om.T, tk * np.eye(n + ny)]]) >> 0,
    ]
    if wk == 0:
        cons = cons[:-1]
    prob = cp.Problem(cp.Minimize(t + wk * tk if wk else t), cons)
    info = solve_cvxpy(prob, solver=solver, **options)
    if not info.ok or t.value is None:
        return info, None
    vals = {k: np.asarray(v.value) for k, v in dict(X=X, Y=Y, Ah=Ah, Bh=Bh, Ch=Ch, Dh=Dh).items()}
    vals["t"], vals["tk"] = float(t.value), float(tk.value) if tk.value is not None else float("nan")
    return info, vals


def _reconstruct_scg(sp: _Scaled, v):
    """Controller from the change-of-variables solution (SCG 1997), balanced factorisation."""
    A, B2, C2 = sp.A, sp.B2, sp.C2
    X, Y = _sym(v["X"]), _sym(v["Y"])
    Ah, Bh, Ch, Dh = v["Ah"], v["Bh"], v["Ch"], v["Dh"]
    # V U' = I - Y X ; balanced: SVD of I - Y X = W s Z'  -> V = W s^1/2, U = Z s^1/2
    W, sv, Zt = np.linalg.svd(np.eye(A.shape[0]) - Y @ X)
    if sv.min() <= 1e-13 * max(sv.max(), 1.0):
        raise np.linalg.LinAlgError(f"I - XY is singular (sigma_min {sv.min():.3g})")
    rs = np.sqrt(sv)
    V = W * rs[None, :]
    U = Zt.T * rs[None, :]
    Vi = (W / rs[None, :]).T          # V^-1
    UiT = Zt.T / rs[None, :]          # U^-T
    DK = Dh
    CK = (Ch - DK @ C2 @ X) @ UiT
    BK = Vi @ (Bh - Y @ B2 @ DK)
    AK = Vi @ (Ah - V @ BK @ C2 @ X - Y @ B2 @ CK @ U.T - Y @ (A + B2 @ DK @ C2) @ X) @ UiT
    return np.block([[AK, BK], [CK, DK]])


# ----------------------------------------------------------------------------------------------
# reconstruction
# ----------------------------------------------------------------------------------------------
def _solve_backoff_projected(sp: _Scaled, gamma_b, *, solver, delta, coupling, options):
    """Projected LMIs at gamma_b, strict by delta, [R I; I S] >= coupling I, min t (R, S <= t I)."""
    import cvxpy as cp

    n = sp.A.shape[0]
    R = cp.Variable((n, n), symmetric=True)
    S = cp.Variable((n, n), symmetric=True)
    t = cp.Variable()
    I = np.eye(n)
    cons = _build_lmis(sp, R, S, gamma_b, delta)
    cons += [cp.bmat([[R, I], [I, S]]) >> coupling * np.eye(2 * n), R << t * I, S << t * I]
    prob = cp.Problem(cp.Minimize(t), cons)
    info = solve_cvxpy(prob, solver=solver, **options)
    if not info.ok or t.value is None:
        return info, None
    return info, {"R": np.asarray(R.value), "S": np.asarray(S.value), "t": float(t.value)}


def _brl_data(sp: _Scaled, P, gamma):
    """Theta, Gamma, Lambda of the bounded-real inequality Theta + Gamma Om Lambda + (.)' < 0."""
    A, B1, B2, C1, C2, D11, D12, D21 = sp.A, sp.B1, sp.B2, sp.C1, sp.C2, sp.D11, sp.D12, sp.D21
    n, nw, nz = A.shape[0], B1.shape[1], C1.shape[0]
    nu, ny = B2.shape[1], C2.shape[0]
    Z = np.zeros
    A0 = sla.block_diag(A, Z((n, n)))
    Bw0 = np.vstack([B1, Z((n, nw))])
    Cz0 = np.hstack([C1, Z((nz, n))])
    B0 = np.block([[Z((n, n)), B2], [np.eye(n), Z((n, nu))]])
    C0 = np.block([[Z((n, n)), np.eye(n)], [C2, Z((ny, n))]])
    PA = P @ A0
    Theta = np.block([
        [PA + PA.T, P @ Bw0, Cz0.T],
        [Bw0.T @ P, -gamma * np.eye(nw), D11.T],
        [Cz0, D11, -gamma * np.eye(nz)],
    ])
    Gam = np.vstack([P @ B0, Z((nw, n + nu)), np.hstack([Z((nz, n)), D12])])
    Lam = np.hstack([C0, np.vstack([Z((n, nw)), D21]), Z((n + ny, nz))])
    return _sym(Theta), Gam, Lam


def _projected_prep(sp: _Scaled, R, S):
    """The parts of :func:`_reconstruct_projected` that do not depend on ``gamma_b``: ``Theta`` at
    ``gamma = 0`` and the mask of its ``-gamma I`` diagonal (``Theta(g) = Theta(0) - g diag(e)``, bitwise
    the matrix built at ``g``), ``Gamma``, ``Lambda``, the QR factors of ``Gamma`` and ``Gamma Gamma'``.
    Made once per point for the candidates of one level built at several ``gamma_b`` (:func:`_direct_ladder`)."""
    T, sig = _balancing_transform(R, S)
    if T is None:
        raise np.linalg.LinAlgError("R or S not positive definite")
    if sig.min() < 1.0 - 1e-6:
        raise np.linalg.LinAlgError(f"coupling [R I; I S] >= 0 violated (sigma_min {sig.min():.6g})")
    sig = np.maximum(sig, 1.0)
    spT = _transform(sp, T)
    off = np.sqrt(sig**2 - 1.0)
    P = np.block([[np.diag(sig), np.diag(off)], [np.diag(off), np.diag(sig)]])
    Theta0, Gam, Lam = _brl_data(spT, P, 0.0)
    e = np.r_[np.zeros(P.shape[0]), np.ones(sp.B1.shape[1] + sp.C1.shape[0])]
    Q, Rg = np.linalg.qr(Gam, mode="complete")
    return Theta0, np.diag(e), Gam, Lam, Q, Rg, Gam @ Gam.T


def _reconstruct_projected(sp: _Scaled, R, S, gamma_b, prep=None):
    """Controllers from (R, S) by the Iwasaki-Skelton formula; list of (max eig / gamma, Omega).

    In the coordinates balancing (R, S) to Sigma, the closed-loop Lyapunov matrix is
    P = [Sigma, (Sigma^2 - I)^1/2; (Sigma^2 - I)^1/2, Sigma] (its inverse has R upper left), and
    Omega = -mu Gamma' Phi Lambda' (Lambda Phi Lambda')^-1, Phi = (mu Gamma Gamma' - Theta)^-1
    solves Theta + Gamma Omega Lambda + (.)' < 0 for every admissible mu. ``prep``: the result of
    :func:`_projected_prep` for ``(sp, R, S)`` (made here when not given).
    """
    Theta0, E, Gam, Lam, Q, Rg, GG = prep if prep is not None else _projected_prep(sp, R, S)
    Theta = Theta0 - gamma_b * E
    r = Gam.shape[1]
    Th = Q.T @ Theta @ Q
    T11, T12, T22 = Th[:r, :r], Th[:r, r:], Th[r:, r:]
    if T22.size and np.linalg.eigvalsh(T22).max() >= 0:
        raise np.linalg.LinAlgError("Theta not negative on ker Gamma'")
    Sc = T11 - T12 @ np.linalg.solve(T22, T12.T) if T22.size else T11
    Rr = Rg[:r, :r]
    M = np.linalg.solve(Rr, np.linalg.solve(Rr, Sc).T)
    mu0 = max(float(np.linalg.eigvalsh(_sym(M)).max()), 1e-9)
    out = []
    for f in (2.0, 10.0, 1.25, 100.0):
        mu = f * mu0
        try:
            Phi = _sym(np.linalg.inv(_sym(mu * GG - Theta)))
            LPL = _sym(Lam @ Phi @ Lam.T)
            Om = -mu * np.linalg.solve(LPL, Lam @ Phi @ Gam).T
        except np.linalg.LinAlgError:
            continue
        if not np.all(np.isfinite(Om)):
            continue
        GOL = Gam @ Om @ Lam
        out.append((float(np.linalg.eigvalsh(_sym(Theta + GOL + GOL.T)).max()) / gamma_b, Om))
    out.sort(key=lambda c: c[0])
    return out


def _loewner_min(Phi0, G, H):
    """``K`` making ``Phi0 + G K + K' G' + K' H K`` (``H >= 0``) as negative as possible, in closed form.

    ``K = -(H + e I)^-1 G'`` gives ``Phi0 - G M (H + 2 e I) M G'`` (``M = (H + e I)^-1``): the Loewner
    minimum ``Phi0 - G H^-1 G'`` for ``e -> 0`` when ``H > 0``, and a gain ``~ 1/e`` along ``ker H``
    (singular ``D12``/``D21``), whose limit is the projected LMI. ``e`` is scanned on a geometric grid;
    among the values reaching at least half the most negative largest eigenvalue the largest ``e``
    (smallest gain) is taken. Returns ``(largest eigenvalue, K)``.
    """
    m = G.shape[1]
    hs = float(np.linalg.norm(H, 2)) if H.size else 0.0
    gs = float(np.linalg.norm(G, 2)) if G.size else 0.0
    ref = max(hs, gs**2 / max(float(np.linalg.norm(Phi0, 2)), 1e-300), 1e-300)
    es = np.logspace(-16, 2, 19) * ref
    cands = _loewner_batch(Phi0, G, H, es) if m else None
    if cands is None:  # one of the shifted matrices exactly singular (or no gain): one value at a time
        cands = []
        for e in es:
            try:
                Mi = np.linalg.inv(H + e * np.eye(m))
            except np.linalg.LinAlgError:
                continue
            K = -Mi @ G.T
            if np.all(np.isfinite(K)):
                cands.append((float(np.linalg.eigvalsh(_sym(Phi0 + G @ K + K.T @ G.T + K.T @ H @ K)).max()), e, K))
    try:
        K = -np.linalg.pinv(H) @ G.T
        if np.all(np.isfinite(K)):
            cands.append((float(np.linalg.eigvalsh(_sym(Phi0 + G @ K + K.T @ G.T + K.T @ H @ K)).max()), 0.0, K))
    except np.linalg.LinAlgError:
        pass
    if not cands:
        raise np.linalg.LinAlgError("no finite gain")
    lmin = min(c[0] for c in cands)
    if lmin < 0:
        lam, _e, K = max((c for c in cands if c[0] <= 0.5 * lmin), key=lambda c: c[1])
    else:
        lam, _e, K = min(cands, key=lambda c: c[0])
    return lam, K


def _loewner_batch(Phi0, G, H, es):
    """The candidates ``(largest eigenvalue, e, K)`` of :func:`_loewner_min` for every shift ``e`` of
    ``es`` as stacked LAPACK calls (the same per-matrix computations as a loop); ``None`` when one of the
    shifted matrices is exactly singular (the caller then loops, skipping it)."""
    m = G.shape[1]
    try:
        Mi = np.linalg.inv(H[None] + es[:, None, None] * np.eye(m)[None])
    except np.linalg.LinAlgError:
        return None
    Ks = -np.matmul(Mi, G.T)
    GK = np.matmul(G, Ks)
    KT = np.swapaxes(Ks, 1, 2)
    Ph = Phi0[None] + GK + np.swapaxes(GK, 1, 2) + np.matmul(np.matmul(KT, H), Ks)
    lams = np.linalg.eigvalsh(0.5 * (Ph + np.swapaxes(Ph, 1, 2)))[:, -1]
    return [(float(lams[i]), es[i], Ks[i]) for i in range(es.size) if np.all(np.isfinite(Ks[i]))]


def _reconstruct_eliminated(sp: _Scaled, X, Y, gamma_b):
    """Controller from ``(X, Y) = (R, S)`` without an SDP: the change-of-variables LMI (Scherer,
    Gahinet & Chilali 1997) at fixed ``X, Y`` solved block by block in closed form.

    The variable ``Ah`` enters only the off-diagonal block coupling the two state blocks, so (projection
    lemma) it is eliminated exactly: with ``Q33 = [-g I, M43'; M43, -g I]`` and the crosses ``M13, M23``
    of the two state blocks with ``[w; z]``, ``Ah = M23 Q33^-1 M13' - (A + B2 Dh C2)'`` makes the Schur
    complement block-diagonal, ``diag(Phi_X(Ch), Phi_Y(Bh))``. Each block is a convex quadratic in its
    gain (``Phi_X = A X + X A' + B2 Ch + (.)' - c(Ch) Q33^-1 c(Ch)'``), minimised by
    :func:`_loewner_min`; its infimum is negative exactly when the projected LMI at ``R`` (resp. ``S``)
    holds. ``Dh = -D12^+ D11 D21^+`` (0 when ``D11 = 0``). Returns ``(Omega, (lam_X, lam_Y))``.
    """
    A, B1, B2, C1, C2, D11, D12, D21 = sp.A, sp.B1, sp.B2, sp.C1, sp.C2, sp.D11, sp.D12, sp.D21
    nw, nz, nu, ny = B1.shape[1], C1.shape[0], B2.shape[1], C2.shape[0]
    g = gamma_b
    Dh = -np.linalg.pinv(D12) @ D11 @ np.linalg.pinv(D21) if np.any(D11) else np.zeros((nu, ny))
    M43 = D11 + D12 @ Dh @ D21
    Q33 = np.block([[-g * np.eye(nw), M43.T], [M43, -g * np.eye(nz)]])
    if np.linalg.eigvalsh(Q33).max() >= 0:
        raise np.linalg.LinAlgError("||D11 + D12 Dh D21|| >= gamma")
    W = -np.linalg.inv(Q33)
    Bw = B1 + B2 @ Dh @ D21
    Cz = C1 + D12 @ Dh @ C2
    # X block: cross [Bw, (C1 X + D12 Ch)'] = c0 + Ch' Dt
    c0 = np.hstack([Bw, (C1 @ X).T])
    Dt = np.hstack([np.zeros((nu, nw)), D12.T])
    lx, Ch = _loewner_min(_sym(A @ X + X @ A.T + c0 @ W @ c0.T), B2 + c0 @ W @ Dt.T, _sym(Dt @ W @ Dt.T))
    # Y block: cross [Y B1 + Bh D21, Cz'] = c0 + Bh Et
    c0 = np.hstack([Y @ B1, Cz.T])
    Et = np.hstack([D21, np.zeros((ny, nz))])
    ly, BhT = _loewner_min(_sym(A.T @ Y + Y @ A + c0 @ W @ c0.T), C2.T + c0 @ W @ Et.T, _sym(Et @ W @ Et.T))
    Bh = BhT.T
    M13 = np.hstack([Bw, (C1 @ X + D12 @ Ch).T])
    M23 = np.hstack([Y @ B1 + Bh @ D21, Cz.T])
    Ah = M23 @ np.linalg.solve(Q33, M13.T) - (A + B2 @ Dh @ C2).T
    Om = _reconstruct_scg(sp, {"X": X, "Y": Y, "Ah": Ah, "Bh": Bh, "Ch": Ch, "Dh": Dh})
    return Om, (lx, ly)


def _balancing_transform(R, S):
    """T with T^-1 R T^-T = T' S T = Sigma (diagonal); None if R, S are not positive definite."""
    R, S = _sym(R), _sym(S)
    n = R.shape[0]
    sc = max(np.linalg.norm(R, 2), np.linalg.norm(S, 2), 1e-300)
    try:
        Lr = np.linalg.cholesky(R + 1e-12 * sc * np.eye(n))
        Ls = np.linalg.cholesky(S + 1e-12 * sc * np.eye(n))
    except np.linalg.LinAlgError:
        return None, None
    _, sig, Vt = np.linalg.svd(Ls.T @ Lr)  # singular values = sqrt(eig(R S))
    sig = np.maximum(sig, 1e-300)
    T = Lr @ Vt.T / np.sqrt(sig)[None, :]
    if not np.all(np.isfinite(T)) or np.linalg.cond(T) > 1e12:
        return None, None
    return T, sig


def _normalize_gamma(sp: _Scaled, g0: float) -> _Scaled:
    """Scale w and z by 1/sqrt(g0) so that T_zw -> T_zw / g0 (the controller is unchanged)."""
    r = 1.0 / np.sqrt(g0)
    return _Scaled(sp.A, sp.B1 * r, sp.B2, sp.C1 * r, sp.C2, sp.D11 * r * r, sp.D12 * r, sp.D21 * r,
                   sp.omega0, sp.Su, sp.Sy)


def _transform(sp: _Scaled, T) -> _Scaled:
    Ti = np.linalg.inv(T)
    return _Scaled(Ti @ sp.A @ T, Ti @ sp.B1, Ti @ sp.B2, sp.C1 @ T, sp.C2 @ T, sp.D11, sp.D12, sp.D21,
                   sp.omega0, sp.Su, sp.Sy)


def _unscale_controller(sp: _Scaled, Om, D22):
    n = sp.A.shape[0]
    nur = sp.B2.shape[1]
    Ak, Bk, Ck, Dk = Om[:n, :n], Om[:n, n:], Om[n:, :n], Om[n:, n:]
    w0, rw = sp.omega0, np.sqrt(sp.omega0)
    Ak = w0 * Ak
    Bk = rw * Bk @ sp.Sy
    Ck = rw * sp.Su @ Ck
    Dk = sp.Su @ Dk @ sp.Sy
    del nur
    return loop_shift_d22((Ak, Bk, Ck, Dk), D22)


def loop_shift_d22(K0, D22):
    """``K = K0 (I + D22 K0)^-1`` as matrices ``(Ak, Bk, Ck, Dk)``: the controller for a plant with
    ``D22`` from ``K0``, designed for the same plant with ``D22 = 0`` (``u = K0 (y - D22 u)``);
    ``K0`` itself when ``D22 = 0``.

    Raises
    ------
    numpy.linalg.LinAlgError
        ``I + Dk D22`` singular (condition number above 1e12): the shift is ill-posed.
    """
    Ak, Bk, Ck, Dk = K0
    if not np.any(D22 != 0):
        return Ak, Bk, Ck, Dk
    Zm = np.eye(Dk.shape[0]) + Dk @ D22
    if np.linalg.cond(Zm) > 1e12:
        raise np.linalg.LinAlgError("I + Dk D22 is singular: the loop shift for D22 != 0 is ill-posed")
    Z = np.linalg.inv(Zm)
    return Ak - Bk @ D22 @ Z @ Ck, Bk @ (np.eye(D22.shape[0]) - D22 @ Z @ Dk), Z @ Ck, Z @ Dk


def closed_loop(P, K, nmeas: int, ncon: int):
    """Lower LFT ``F_l(P, K)`` (``w -> z``) for a plant with ``D22`` and controller ``u = K y``.

    Parameters
    ----------
    P : control.StateSpace or (A, B, C, D)
        Generalized plant in the ``hinfsyn`` partition convention.
    K : control.StateSpace or (A, B, C, D)
        Controller (``nmeas`` inputs, ``ncon`` outputs).

    Returns
    -------
    tuple of numpy.ndarray
        ``(A, B, C, D)`` of the closed loop.
    """
    from ..reduction.controller import lower_lft  # the one implementation of the LFT

    parts = _partition(P, nmeas, ncon)  # validates the partition sizes
    cl = lower_lft(_parts_to_ss(parts), K, nmeas=nmeas, ncon=ncon)
    return tuple(np.atleast_2d(np.asarray(m, dtype=float)) for m in (cl.A, cl.B, cl.C, cl.D))



@dataclass(frozen=True, eq=False)
class _Level:
    """One solved gamma level (normalised units: gamma / g0)."""

    sp: _Scaled          # the plant in the coordinates of the solve
    g: float             # solver optimum
    gv: float            # verified value (the LMIs hold exactly at (a R, a S, gv))
    R: np.ndarray
    S: np.ndarray
    T: np.ndarray | None  # balancing transform of (R, S)
    sig: np.ndarray | None
    gain: float          # beta y: first-order gamma still to be gained by a larger bound
    bound: float         # max(||R||, ||S||)
    info: SolveInfo


@dataclass(eq=False)
class _Ctx:
    """What the reconstruction needs (mutable record of the solves made)."""

    full: tuple
    D22: np.ndarray
    nmeas: int
    ncon: int
    g0: float            # gamma normalisation: the SDPs see gamma / g0
    solver: str
    opts: dict
    backoff: float
    floor: float         # gamma_floor / g0
    margin: float
    backoff_margin: float
    slow_limit: float    # direct path: closed-loop max Re pole must be below this [rad/s]
    fast_limit: float    # direct path: controller poles at most this fast [rad/s]
    om_lqg: np.ndarray | None = None  # LQG controller in scaled coordinates (interior point)
    lqg: float = float("inf")  # its certified norm (original units)
    reserve: object = None  # certified direct candidate refused only for its controller speed
    refused_cl: float = float("inf")  # best certified norm of a candidate refused as ill-conditioned
    pending: list = field(default_factory=list)  # refused candidates certified by one level test (_tentative)
    prep: dict = field(default_factory=dict)  # gamma-free parts of the projected formula, per (level, a)
    nsolve: int = 0
    t_gamma: float = 0.0
    binfo: SolveInfo | None = None
    last_reason: str = "no reconstruction tried"


@dataclass(frozen=True, eq=False)
class _Cand:
    ok: bool
    cl: float            # certified norm (original units)
    gb: float            # certified bound (original units)
    poles: np.ndarray
    K: tuple
    delta: float
    theta: float
    source: str
    loop: tuple | None = None  # closed loop (A, B, C, D) when ``cl`` is only the bound checked (_tentative)


def _better(c, best):
    return c is not None and (best is None or (c.ok and not best.ok) or (c.ok == best.ok and c.cl < best.cl))


def _certify(ctx: _Ctx, Om, sp_l: _Scaled, gb_n: float, theta: float, delta: float, source: str,
             conditioned: bool = False, screen: bool = False):
    """Controller from Omega (coordinates of ``sp_l``), closed loop on the original plant, certificate.

    ``screen``: only a candidate that :func:`_conditioned` would accept is certified; any other is
    dropped (``None``) after its poles, without the norm evaluation, and counts nowhere.
    ``conditioned``: the candidate goes through :func:`_conditioned` next. One that it will refuse
    (nearly marginal or too fast) counts only through "is its norm below X" (as the reserve, or in
    ``gamma_upper``): it is certified by one level test (:func:`_tentative`), its norm evaluated later
    only where it matters (:func:`_exact`, :func:`_pending_upper`).
    """
    try:
        K = _unscale_controller(sp_l, Om, ctx.D22)
        if screen and not _screened(ctx, K):
            ctx.last_reason = f"{source} candidates unstable or ill-conditioned (not certified)"
            return None
        Acl, Bcl, Ccl, Dcl = _loop_arrays(ctx.full, ctx.nmeas, ctx.ncon, K)
    except (np.linalg.LinAlgError, InputError) as exc:
        ctx.last_reason = f"reconstruction failed: {exc}"
        return None
    poles = np.linalg.eigvals(Acl)
    gb = gb_n * ctx.g0
    limit = gb * (1.0 + CERT_RTOL)
    if conditioned and np.max(poles.real) < 0:
        speed = float(np.max(np.abs(np.linalg.eigvals(K[0])))) if K[0].size else 0.0
        if np.max(poles.real) > ctx.slow_limit or speed > ctx.fast_limit:  # _conditioned will refuse it
            return _tentative(ctx, (Acl, Bcl, Ccl, Dcl), poles, K, gb, limit, delta, theta, source)
    try:
        cl = (_certified_norm(Acl, Bcl, Ccl, Dcl, poles, limit=limit) if np.max(poles.real) < 0
              else float("inf"))
    except np.linalg.LinAlgError as exc:
        ctx.last_reason = f"closed-loop norm evaluation failed: {exc}"
        return None
    ok = bool(np.isfinite(cl) and cl <= limit)
    if not ok:
        ctx.last_reason = (f"closed loop unstable (max Re pole {np.max(poles.real):.3g})" if not np.isfinite(cl)
                           else f"certified norm {cl:.6g} > gamma {gb:.6g} (1 + {CERT_RTOL})")
    log.debug("certificate (%s) at gamma_b %.6g: %s (norm %.6g)", source, gb, "pass" if ok else "fail", cl)
    return _Cand(ok, float(cl), float(gb), poles, K, float(delta), float(theta), source)


def _tentative(ctx: _Ctx, loop, poles, K, gb: float, limit: float, delta: float, theta: float, source: str):
    """Certificate of a stable candidate that :func:`_conditioned` will refuse (nearly marginal or too
    fast): one level test at ``limit`` (:func:`_norm_below`) instead of the norm. Such a candidate counts
    only through "is its norm below X": as the reserve (its norm is evaluated if it is delivered,
    :func:`_exact`) and in ``gamma_upper`` (evaluated in :func:`_pending_upper` only when the test says
    it is below both the best exhibited norm and the LMI value). ``cl`` is then ``limit``, an upper bound
    (ok) or, not ok, a lower bound of the norm. Measured (2026-12-22): 1.0 ms instead of 3.5-7 ms for
    the norm (HF2D10, HF2D14, HF2D_IS5, ROC9)."""
    ok = _norm_below(*loop, poles, limit)
    if not ok:
        ctx.last_reason = f"certified norm >= {limit:.6g} > gamma {gb:.6g} (1 + {CERT_RTOL}) (level test)"
    log.debug("level test (%s) at %.6g: %s", source, limit, "pass" if ok else "fail")
    return _Cand(ok, float(limit), float(gb), poles, K, float(delta), float(theta), source, loop if ok else None)


def _norm_below(A, B, C, D, poles, x: float) -> bool:
    """True when the stable system ``(A, B, C, D)`` (eigenvalues ``poles``) has ``||G||_inf < x``: ``sigma_max(D)
    < x`` and no imaginary-axis eigenvalue of the Hamiltonian at ``x`` (the level-set test of
    :func:`asedesign.lti.hinf_norm`, the same matrix or pencil and tolerance, made once)."""
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    if x == np.inf:
        return True
    if D.size and np.linalg.norm(D, 2) >= x:
        return False
    if n == 0 or m == 0 or p == 0:
        return True
    R, S = D.T @ D - x**2 * np.eye(m), D @ D.T - x**2 * np.eye(p)
    if np.linalg.cond(R) > 1e6:
        Z = np.zeros
        ev = sla.eigvals(np.block([[A, Z((n, n)), B, Z((n, p))], [Z((n, n)), -A.T, Z((n, m)), -C.T],
                                   [C, Z((p, n)), D, -x * np.eye(p)], [Z((m, n)), B.T, -x * np.eye(m), D.T]]),
                         sla.block_diag(np.eye(2 * n), Z((m + p, m + p))))
    else:
        Ri, Si = np.linalg.inv(R), np.linalg.inv(S)
        ev = np.linalg.eigvals(np.block([[A - B @ Ri @ D.T @ C, -x * B @ Ri @ B.T],
                                         [x * C.T @ Si @ C, -A.T + C.T @ D @ Ri @ B.T]]))
    ev = ev[np.isfinite(ev)]
    tol = 1e-8 * max(1.0, float(np.max(np.abs(poles))))
    w = np.unique(np.abs(ev[np.abs(ev.real) < tol + 1e-6 * np.abs(ev)].imag))
    if w.size == 0:
        return True
    # as hinf_norm: the eigenvalues taken as imaginary are crossings only if sigma_max reaches x between them
    # (the tolerance scales with the fastest pole: near-axis eigenvalues of stiff loops are taken too)
    mids = w if w.size == 1 else 0.5 * (w[:-1] + w[1:])
    return bool(np.max(freqresp_sigma_max(A, B, C, D, np.r_[mids, np.abs(poles)])) < x)


def _exact(c):
    """Candidate ``c`` with its norm evaluated (certificate against ``gamma_b (1 + CERT_RTOL)``) when only
    a level test was made (:func:`_tentative`); a refused candidate stays not ok."""
    if c is None or c.loop is None:
        return c
    limit = c.gb * (1.0 + CERT_RTOL)
    cl = _certified_norm(*c.loop, c.poles, limit=limit)
    return replace(c, ok=bool(c.ok and np.isfinite(cl) and cl <= limit), cl=float(cl), loop=None)


def _pending_upper(ctx: _Ctx, best, upper: float, g_lmi: float) -> float:
    """``upper`` lowered by the norms of the refused candidates certified by a level test only: each is
    evaluated only if the test at ``min(upper, g_lmi)`` says it is below (above the LMI value it cannot
    change ``gamma_opt`` nor ``attained``)."""
    for c in ctx.pending:
        if c.K is best.K or not _norm_below(*c.loop, c.poles, min(upper, g_lmi)):
            continue
        r = _exact(c)
        if r.ok:
            upper = min(upper, r.cl)
    return upper


def _loop_arrays(full, nmeas: int, ncon: int, K):
    """``(A, B, C, D)`` of the closed loop of the plant ``full`` with ``K = (Ak, Bk, Ck, Dk)``:
    :func:`asedesign.reduction.lower_lft_arrays` (the arithmetic of :func:`closed_loop`) on arrays only,
    no state-space objects (a certificate's fixed cost on small plants)."""
    from ..reduction.controller import lower_lft_arrays

    Kf = tuple(np.atleast_2d(np.asarray(m, dtype=float)) for m in K)
    if not all(np.all(np.isfinite(m)) for m in Kf):
        raise InputError("K", "non-finite entries", "must be finite")
    return lower_lft_arrays(full, Kf, nmeas=nmeas, ncon=ncon)


def _screened(ctx: _Ctx, K) -> bool:
    """True when the controller ``K = (Ak, Bk, Ck, Dk)`` passes the conditioning filter's tests
    (:func:`_conditioned`: poles at most ``fast_limit``, closed-loop max Re pole at most ``slow_limit``),
    checked before any norm: the controller poles first, then the closed-loop state matrix alone,
    ``[A + B2 Z Dk C2, B2 Z Ck; Bk (C2 + D22 Z Dk C2), Ak + Bk D22 Z Ck]``, ``Z = (I - Dk D22)^-1``."""
    Ak, Bk, Ck, Dk = K
    if Ak.size and np.max(np.abs(np.linalg.eigvals(Ak))) > ctx.fast_limit:
        return False
    A, B, C, _D = ctx.full
    B2, C2, D22 = B[:, B.shape[1] - ctx.ncon:], C[C.shape[0] - ctx.nmeas:], ctx.D22
    Z = np.linalg.inv(np.eye(ctx.ncon) - Dk @ D22)
    ZDC, ZC = Z @ Dk @ C2, Z @ Ck
    Acl = np.block([[A + B2 @ ZDC, B2 @ ZC], [Bk @ (C2 + D22 @ ZDC), Ak + Bk @ D22 @ ZC]])
    ev = np.linalg.eigvals(Acl)
    return bool(np.all(np.isfinite(ev)) and np.max(ev.real) <= ctx.slow_limit)


def _direct(ctx: _Ctx, lv: _Level, *, conditioned: bool = True):
    """Closed-form reconstruction from the verified gamma-level point itself (no further SDP).

    In the coordinates balancing it, ``(R, S) = (Sigma, Sigma)``; ``(a Sigma, a Sigma)`` at
    ``a gamma`` is feasible (congruence ``diag(sqrt a I, sqrt a I, I / sqrt a)``) with
    ``[aR I; I aS] > 0`` strictly; the controller is built at ``gamma_b >= a gamma``.
    """
    if lv.T is None:
        return None
    b, gv = ctx.backoff, lv.gv
    gs, spb = _scaled_level(ctx, lv)
    gb1, gb2 = gv * (1.0 + b) + ctx.floor, gv * (1.0 + 2.0 * b) + ctx.floor
    best = None
    for a, gb in ((1.0, gb1), (1.0 + 0.5 * b, gb1), (1.0 + b, gb2)):
        for Om, src in _direct_candidates(ctx, spb, a * np.diag(lv.sig), gb / gs, eliminated=a > 1.0,
                                          key=(id(lv), a)):
            c = _certify(ctx, Om, lv.sp, gb, a * float(np.max(lv.sig)), ctx.margin, src, conditioned)
            if conditioned:
                c = _conditioned(ctx, c)
            if _better(c, best):
                best = c
            if best is not None and best.ok:
                return best
    return best


def _direct_candidates(ctx: _Ctx, spb: _Scaled, X, gb_s: float, *, eliminated: bool, key=None):
    """``(Omega, source)`` from the point ``(X, X)`` at ``gb_s``, made lazily in the order they are
    certified: the two best Iwasaki-Skelton controllers, then (``eliminated``; the form needs
    ``I - X^2`` invertible) the eliminated change-of-variables one, only if those were not accepted.
    ``key`` (hashable, naming the point ``X`` of one level): the ``gamma``-free part of the Iwasaki-Skelton
    formula (:func:`_projected_prep`) is kept in ``ctx.prep`` and reused at every ``gb_s`` of that point."""
    try:
        prep = ctx.prep.get(key) if key is not None else None
        if prep is None:
            prep = _projected_prep(spb, X, X)
            if key is not None:
                ctx.prep[key] = prep
        proj = _reconstruct_projected(spb, X, X, gb_s, prep)[:2]
    except np.linalg.LinAlgError as exc:
        ctx.last_reason = f"reconstruction from the gamma-optimal point failed: {exc}"
        proj = []
    for _res, Om in proj:
        yield Om, "direct"
    if eliminated:
        try:
            Om = _reconstruct_eliminated(spb, X, X, gb_s)[0]
        except np.linalg.LinAlgError as exc:
            ctx.last_reason = f"eliminated reconstruction failed: {exc}"
            return
        yield Om, "direct-elim"


def _direct_ladder(ctx: _Ctx, lv: _Level):
    """Closed-form reconstructions from the verified point built at raised levels (no SDP).

    ``(a Sigma, a Sigma)`` (``a = 1 + b/2``, then ``a = 1``) satisfies the gamma LMIs at every
    ``gamma >= a gamma_v``, strictly in the gamma blocks when ``gamma > a gamma_v``: the Iwasaki-Skelton
    and eliminated controllers are built at ``f gamma_b`` for ``f`` in ``LADDER`` (the margin grows with
    ``f``, the controller gains shrink: singular plants, where every candidate at ``gamma_b`` has
    poles at 1e11-1e13 rad/s), but each is certified against ``gamma_b`` itself, so a delivered one is
    as good as a direct one. Only candidates that the conditioning filter accepts are certified
    (``screen``); the first that certifies is returned. Measured (2026-12-22): HF2D11, HF2D14, HF2D15,
    HF2D_IS5, HF2D_IS6, PAS, ROC2 reconstruct here instead of by an SDP.
    """
    if lv.T is None:
        return None
    b, gv = ctx.backoff, lv.gv
    gs, spb = _scaled_level(ctx, lv)
    gb = gv * (1.0 + b) + ctx.floor
    for f in LADDER:
        for a in (1.0 + 0.5 * b, 1.0):
            for Om, src in _direct_candidates(ctx, spb, a * np.diag(lv.sig), f * gb / gs, eliminated=True,
                                              key=(id(lv), a)):
                c = _certify(ctx, Om, lv.sp, gb, a * float(np.max(lv.sig)), ctx.margin, src.replace("direct", "ladder"),
                             screen=True)
                if c is not None and c.ok:
                    return c
    return None


def _conditioned(ctx: _Ctx, c):
    """``c`` unchanged, or marked not ok when certified but ill-conditioned (nearly marginal closed loop,
    or controller poles far beyond the plant's bandwidth): such a controller is left to the conditioned
    reconstructions that follow."""
    if c is None or not c.ok:
        return c
    speed = _speed(c)
    if np.max(c.poles.real) > ctx.slow_limit or speed > ctx.fast_limit:
        ctx.last_reason = (f"{c.source} reconstruction ill-conditioned (max Re pole {np.max(c.poles.real):.3g},"
                           f" controller speed {speed:.3g} rad/s)")
        log.debug("%s", ctx.last_reason)
        if np.max(c.poles.real) <= ctx.slow_limit and (ctx.reserve is None or speed < _speed(ctx.reserve)):
            ctx.reserve = c  # certified, only fast: delivered if the conditioned fallbacks are no slower
        if c.loop is None:
            ctx.refused_cl = min(ctx.refused_cl, c.cl)  # still a certified controller: an upper bound
        else:
            ctx.pending.append(c)  # level test only: its norm in _pending_upper
        return replace(c, ok=False)
    return c


def _speed(c) -> float:
    """Largest controller pole magnitude of a candidate [rad/s]."""
    return float(np.max(np.abs(np.linalg.eigvals(c.K[0])))) if c.K[0].size else 0.0


def _interior_point(sp: _Scaled, Om, *, rel: float = 0.05):
    """A strictly feasible point ``(R0, S0, g0)`` of the gamma LMIs of ``sp`` from a stabilising controller.

    The closed loop of ``sp`` (no ``D22``) with ``Omega = [Ak Bk; Ck Dk]`` has some norm ``g1``; at
    ``g0 = (1 + rel) g1`` the bounded-real Riccati equation of the closed loop, with the constant term
    raised by ``eps I``, has a stabilising solution ``P > 0`` that satisfies the closed-loop bounded-real
    LMI strictly (its Schur complement equals ``-eps I``). Its projections are the gamma LMIs at
    ``R0 = (P^-1)_11``, ``S0 = P_11``, strictly, and ``[R0 I; I S0] >= 0``. The point is checked in numpy.
    Returns ``(R0, S0, g0, margin)`` (``margin``: the largest eigenvalue of the two LMIs, negative) or
    ``None``.
    """
    A, B1, B2, C1, C2, D11, D12, D21 = sp.A, sp.B1, sp.B2, sp.C1, sp.C2, sp.D11, sp.D12, sp.D21
    n = A.shape[0]
    Ak, Bk, Ck, Dk = Om[:n, :n], Om[:n, n:], Om[n:, :n], Om[n:, n:]
    Acl = np.block([[A + B2 @ Dk @ C2, B2 @ Ck], [Bk @ C2, Ak]])
    Bcl = np.vstack([B1 + B2 @ Dk @ D21, Bk @ D21])
    Ccl = np.hstack([C1 + D12 @ Dk @ C2, D12 @ Ck])
    Dcl = D11 + D12 @ Dk @ D21
    try:
        if np.max(np.linalg.eigvals(Acl).real) >= 0:
            return None
        g1 = float(hinf_norm((Acl, Bcl, Ccl, Dcl)).value)
        g = (1.0 + rel) * max(g1, 1e-12)
        # A'P + PA + C'C/g + (PB + C'D/g)(g I - D'D/g)^-1 (B'P + D'C/g) + eps I = 0 (the LMI's Schur complement)
        Rr = -(g * np.eye(Bcl.shape[1]) - Dcl.T @ Dcl / g)
        Q = Ccl.T @ Ccl / g
    except (np.linalg.LinAlgError, ValueError):
        return None
    scale = max(float(np.linalg.norm(Q, 2)), 1e-12)
    # eps I acts like extra outputs: too large an eps and the level g is no longer above the norm (the
    # Hamiltonian gets imaginary-axis eigenvalues); the largest eps that works gives the most interior point
    for eps in scale * np.array([1e-2, 1e-3, 1e-4, 1e-6, 1e-8]):
        try:
            P = _sym(sla.solve_continuous_are(Acl, Bcl, Q + eps * np.eye(2 * n), Rr, s=Ccl.T @ Dcl / g))
            if not np.all(np.isfinite(P)) or np.linalg.eigvalsh(P).min() <= 0:
                continue
            R0, S0 = _sym(np.linalg.inv(P)[:n, :n]), P[:n, :n]
        except (np.linalg.LinAlgError, ValueError):
            continue
        e = max(_lmi_max_eigs(sp, R0, S0, g))
        if e < 0 and np.linalg.eigvalsh(R0).min() > 0 and np.min(np.linalg.eigvals(R0 @ S0).real) >= 1.0 - 1e-9:
            return R0, S0, g, e
    return None


def _direct_interior(ctx: _Ctx, lv: _Level):
    """Closed-form back-off (no SDP): the verified gamma point moved towards an interior point.

    The LMIs are affine in ``(R, S, gamma)``: with ``(Rv, Sv, gv)`` the verified level point and
    ``(R0, S0, g0)`` strictly feasible (:func:`_interior_point`, from the LQG closed loop), the point
    ``(1 - th) (Rv, Sv, gv) + th (R0, S0, g0)`` is feasible with strictness ``th`` times that of the
    interior point, at a gamma ``th (g0 - gv)`` above ``gv``. ``th`` is chosen so that this gamma lies
    a fraction ``f`` of the way from ``gv`` to the delivered bound ``gamma_b``; the controller is built
    by the Iwasaki-Skelton formula at ``gamma_b`` and certified. Like the back-off SDP it gives a
    strictly feasible point at a gamma below ``gamma_b``, without a solve; its margin (``th`` times
    the interior point's, measured 1e-5..1e-3 relative) is smaller than the SDP's.
    """
    if lv.T is None or ctx.om_lqg is None:
        return None
    ip = _interior_point(lv.sp, ctx.om_lqg)
    if ip is None:
        ctx.last_reason = "no interior point from the LQG closed loop"
        return None
    R0, S0, g0, e0 = ip
    gv = lv.gv
    gb = gv * (1.0 + ctx.backoff) + ctx.floor
    if not g0 > gv:
        return None
    T, D = lv.T, np.diag(lv.sig)
    Ti = np.linalg.inv(T)
    Rv, Sv = T @ D @ T.T, Ti.T @ D @ Ti
    gs = gv if gv > 1e3 * ctx.floor and gv > 0 else 1.0
    spn = _normalize_gamma(lv.sp, gs)  # R, S are invariant under the gamma normalisation (congruence)
    best = None
    for f in (0.5, 0.8, 0.2):
        th = min(f * (gb - gv) / (g0 - gv), 1.0)
        Rc, Sc = _sym((1.0 - th) * Rv + th * R0), _sym((1.0 - th) * Sv + th * S0)
        try:
            cands = _reconstruct_projected(spn, Rc, Sc, gb / gs)[:2]
        except np.linalg.LinAlgError as exc:
            ctx.last_reason = f"closed-form back-off reconstruction failed: {exc}"
            continue
        for _res, Om in cands:
            c = _conditioned(ctx, _certify(ctx, Om, lv.sp, gb, float(max(np.linalg.norm(Rc, 2), np.linalg.norm(Sc, 2))),
                                           th * abs(e0), "direct-interior", conditioned=True))
            if _better(c, best):
                best = c
            if best is not None and best.ok:
                return best
    return best


def _solve_omega(sp: _Scaled, sig, gamma_b, *, solver, options, om_bound: float = 1e6):
    """Controller SDP at a fixed closed-loop Lyapunov matrix: ``min s`` s.t.
    ``Theta + Gamma Omega Lambda + (.)' <= s I``, ``||Omega||_F <= om_bound``, with
    ``P = [Sigma, (Sigma^2 - I)^1/2; (Sigma^2 - I)^1/2, Sigma]`` (balanced coordinates).

    Only the ``(n + nu)(n + ny)`` controller entries are variables; used when the closed-form
    formula is numerically unusable (it is exact in theory but loses the margin when ``cond(P)``
    is large). Returns ``(info, Omega or None)``.
    """
    import cvxpy as cp

    sg = np.maximum(np.asarray(sig, float), 1.0)
    off = np.sqrt(sg**2 - 1.0)
    P = np.block([[np.diag(sg), np.diag(off)], [np.diag(off), np.diag(sg)]])
    Theta, Gam, Lam = _brl_data(sp, P, gamma_b)
    Om = cp.Variable((Gam.shape[1], Lam.shape[0]))
    s = cp.Variable()
    GOL = Gam @ Om @ Lam
    M = Theta + GOL + GOL.T
    prob = cp.Problem(cp.Minimize(s), [0.5 * (M + M.T) << s * np.eye(M.shape[0]), cp.norm(Om, "fro") <= om_bound])
    info = solve_cvxpy(prob, solver=solver, **options)
    if not info.ok or Om.value is None:
        return info, None
    return info, np.asarray(Om.value)


def _scaled_level(ctx: _Ctx, lv: _Level):
    """``(gs, spb)``: the gamma scale ``gs`` and the level's point in its balancing coordinates with
    gamma normalised by ``gs``, so that every reconstruction sees gamma / gs ~ 1."""
    gs = lv.gv if lv.gv > 1e3 * ctx.floor and lv.gv > 0 else 1.0
    return gs, _normalize_gamma(_transform(lv.sp, lv.T), gs)


def _omega_sdp(ctx: _Ctx, lv: _Level):
    """One small SDP in the controller variables at the verified point (see :func:`_solve_omega`)."""
    if lv.T is None:
        return None
    gv = lv.gv
    gs, spb = _scaled_level(ctx, lv)
    gb = gv * (1.0 + ctx.backoff) + ctx.floor
    a = 1.0 + 0.5 * ctx.backoff
    ctx.nsolve += 1
    ctx.binfo, Om = _solve_omega(spb, a * lv.sig, gb / gs, solver=ctx.solver, options=ctx.opts)
    if Om is None:
        ctx.last_reason = f"controller SDP failed ({ctx.binfo.raw_status}) {ctx.binfo.message}".strip()
        return None
    return _certify(ctx, Om, lv.sp, gb, a * float(np.max(lv.sig)), ctx.margin, "omega-sdp")


def _backoff_projected(ctx: _Ctx, lv: _Level):
    """One conditioning SDP (projected LMIs at gamma_b, strict, min t) + closed-form reconstruction."""
    if lv.T is None:
        return None
    gv = lv.gv
    gs, spb = _scaled_level(ctx, lv)
    gb = gv * (1.0 + ctx.backoff) + ctx.floor
    dl = max(ctx.backoff_margin * (gb - gv), ctx.margin)
    ctx.nsolve += 1
    ctx.binfo, pv = _solve_backoff_projected(spb, gb / gs, solver=ctx.solver, delta=dl / gs, coupling=1e-3,
                                             options=ctx.opts)
    if pv is None:
        ctx.last_reason = f"back-off solve failed ({ctx.binfo.raw_status}) {ctx.binfo.message}".strip()
        return None
    try:
        cands = _reconstruct_projected(spb, pv["R"], pv["S"], gb / gs)
    except np.linalg.LinAlgError as exc:
        ctx.last_reason = f"reconstruction failed: {exc}"
        return None
    best = None
    for _res, Om in cands[:2]:
        c = _certify(ctx, Om, lv.sp, gb, pv["t"], dl, "backoff")
        if _better(c, best):
            best = c
        if best is not None and best.ok:
            break
    return best


def _backoff_scg(ctx: _Ctx, lv: _Level):
    """Last resort: the change-of-variables LMI (SCG 1997) at gamma_b, four conditioning variants."""
    if lv.T is None:
        return None
    gv = lv.gv
    gs, spb = _scaled_level(ctx, lv)
    gb1, gb2 = gv * (1.0 + ctx.backoff) + ctx.floor, gv * (1.0 + 2.0 * ctx.backoff) + ctx.floor
    d1 = max(ctx.backoff_margin * (gb1 - gv), ctx.margin)
    d2 = max(1e-2 * ctx.backoff_margin * (gb1 - gv), ctx.margin)
    attempts = [(gb1, d1, 1e-3, 0.0), (gb1, d2, 1e-6, 1.0), (gb2, max(ctx.backoff_margin * (gb2 - gv), ctx.margin), 1e-6, 0.0)]
    best = None
    for gb, dl, cpl, wk in attempts:
        ctx.nsolve += 1
        ctx.binfo, vals = _solve_backoff(spb, gb / gs, solver=ctx.solver, delta=dl / gs, coupling=cpl,
                                         options=ctx.opts, wk=wk)
        if vals is None:
            ctx.last_reason = f"back-off solve failed ({ctx.binfo.raw_status}) {ctx.binfo.message}".strip()
            continue
        try:
            Om = _reconstruct_scg(spb, vals)
        except np.linalg.LinAlgError as exc:
            ctx.last_reason = f"reconstruction failed: {exc}"
            continue
        c = _certify(ctx, Om, lv.sp, gb, vals["t"], dl, "backoff-scg")
        if _better(c, best):
            best = c
        if best is not None and best.ok:
            break
    return best


def _gamma_level(ctx: _Ctx, sp: _Scaled, *, beta, eps, lam, opts):
    """One gamma minimisation, verified; a :class:`_Level` (``gv = inf`` when not verifiable) or the info."""
    t0 = time.perf_counter()
    info, g, R, S, gain = _solve_gamma(sp, solver=ctx.solver, beta=beta, eps=eps, options=opts, lam=lam)
    ctx.nsolve += 1
    ctx.t_gamma += time.perf_counter() - t0
    if g is None:
        return info
    g = max(g, 0.0)
    gv, T, sig = _verified_gamma(sp, R, S, g)
    if not np.isfinite(gv):
        msg = "solver point not verifiable: the LMIs stay violated when gamma is raised by 10 %"
        return SolveInfo(info.solver, SolverStatus.NUMERICAL_ERROR, info.raw_status, info.iterations, info.solve_s, msg)
    bound = max(np.linalg.norm(R, 2), np.linalg.norm(S, 2))
    return _Level(sp, g, gv, R, S, T, sig, gain, float(bound), info)


def _gamma_levels(ctx: _Ctx, sp: _Scaled, *, beta, margin, lam, refine, refine_tol):
    """gamma minimisation with retries, then the refinement passes while the bound pays.

    A numerical failure is retried with a relaxed *reduced* gap tolerance (Clarabel), then with the
    strictness 1e-6 and tighter bounds; an infeasibility report with a looser bound. Refinement:
    re-solve in the coordinates balancing the previous (R, S) while the bound multipliers predict a
    relative gain above ``refine_tol``. Returns ``(levels, info, beta_used)``; best level last.
    """
    relaxed = dict(reduced_tol_gap_rel=5e-3, reduced_tol_gap_abs=1e-9, reduced_tol_feas=1e-5)
    b, eps, opts, lv = beta, margin, ctx.opts, None
    for _ in range(5):
        lv = _gamma_level(ctx, sp, beta=b, eps=eps, lam=lam, opts=opts)
        if isinstance(lv, _Level):
            break
        if lv.status is SolverStatus.INFEASIBLE:
            b *= 100.0
        elif lv.message.startswith(("solver point violates", "solver point not")) and eps < 1e-6:
            eps = 1e-6
        elif ctx.solver == "CLARABEL" and opts is ctx.opts:
            opts = {**relaxed, **ctx.opts}
        else:
            b *= 1e-2
    if not isinstance(lv, _Level):
        return [], lv, b
    levels = [lv]
    for _ in range(refine):
        cur = levels[-1]
        if cur.bound < 0.5 * b or cur.gain <= refine_tol * max(cur.gv, ctx.floor) or cur.T is None:
            break
        spt = _transform(cur.sp, cur.T)
        nxt = None
        if b < beta:  # the bound was cut for a numerical failure: the balanced coordinates may allow it back
            nxt = _gamma_level(ctx, spt, beta=beta, eps=eps, lam=lam, opts=opts)
            if isinstance(nxt, _Level) and nxt.gv < cur.gv * (1 - 1e-4):
                b = beta
            else:
                nxt = None
        if nxt is None:
            nxt = _gamma_level(ctx, spt, beta=b, eps=eps, lam=lam, opts=opts)
        if not isinstance(nxt, _Level) or nxt.gv >= cur.gv * (1 - 1e-4):
            break
        levels.append(nxt)
        if cur.gv - nxt.gv < refine_tol * nxt.gv:
            break  # diminishing returns
    return levels, levels[-1].info, b


def _check_options(on_failure, backoff, beta, margin, gamma_floor, refine_tol, backoff_margin, conditioning):
    if on_failure not in ("raise", "return"):
        raise InputError("on_failure", on_failure, "must be 'raise' or 'return'")
    for name, v in (("backoff", backoff), ("beta", beta), ("margin", margin)):
        if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
            raise InputError(name, v, "must be a finite number > 0")
    if not (np.isfinite(gamma_floor) and gamma_floor >= 0):
        raise InputError("gamma_floor", gamma_floor, "must be finite and >= 0")
    if not (isinstance(refine_tol, (int, float)) and np.isfinite(refine_tol) and refine_tol >= 0):
        raise InputError("refine_tol", refine_tol, "must be a finite number >= 0")
    if not (np.isfinite(backoff_margin) and 0 < backoff_margin < 1):
        raise InputError("backoff_margin", backoff_margin, "must be in (0, 1)")
    if not (isinstance(conditioning, (int, float)) and np.isfinite(conditioning) and 0 <= conditioning < 1e-3):
        raise InputError("conditioning", conditioning, "must be a finite number in [0, 1e-3)")


def _check_plant(P):
    dt = getattr(P, "dt", 0)
    if dt not in (0, None) and dt is not False:
        raise InputError("P", f"dt = {dt}", "must be a continuous-time plant (dt = 0): hinf_lmi solves the"
                         " continuous-time bounded-real LMIs")


def _reconstruct(ctx: _Ctx, levels, *, direct: bool, fast: bool):
    """Controller from the best level: the closed forms first (no SDP: direct, the raised-level ladder,
    the closed-form back-off, then direct on the less extreme levels), then one change-of-variables
    back-off SDP; only if that fails too, the controller SDP and the projected back-off SDP, and the
    unconditioned direct reconstruction (last resorts; SDPs counted in ``n_solves``).

    Order measured on COMPleib (2026-12-22, session 9): once the ladder is in, the change-of-variables
    SDP is the one fallback that certifies on every plant still reaching an SDP (AC12, NN3, NN11, ROC10;
    before, the projected and controller SDPs were tried first and failed on the first three), and the
    lower levels' closed forms deliver ROC5 (7.99e-6; the change-of-variables SDP certifies only 9.45e-5).
    A less extreme level's controller whose norm exceeds the top level's ``gamma_b`` is kept and the SDP
    fallback tried, the better of the two delivered (ROC10: 0.08374 from a lower level, 0.08331 by the SDP).

    When the certified LQG norm is more than ``LQG_FIRST`` below the level (the gamma minimisation
    stopped far above the infimum: singular plants with the bound on ``R, S`` active), the SDP
    reconstructions are not tried: they are certified only near the level, and measured to stay above
    the LQG controller (AC18 11.54 vs 10.25, ROC4 28.78 vs 25.42), which is delivered instead, certified
    the same way, when the closed-form reconstructions give nothing."""
    best = None
    top = levels[-1]
    lqg_first = ctx.om_lqg is not None and ctx.lqg < (1.0 - LQG_FIRST) * top.gv * ctx.g0
    steps = [(_direct, top), (_direct_ladder, top), (_direct_interior, top)] if direct else []
    steps += [(_direct, lv) for lv in reversed(levels[:-1])] if direct else []
    steps += [(_lqg_candidate, top)] if lqg_first else [(_backoff_scg, top)]
    if fast and not lqg_first:
        # the controller SDP before the projected back-off (measured: it reconstructs HE6 and AC4, where the
        # projected back-off does not), unless its single cone of size 2n + nw + nz makes it > 3x the gamma
        # SDP by Clarabel's work per iteration (~ sum of d^3 over the PSD cones, d = m(m+1)/2)
        sp0 = top.sp
        n, nw, nz, nu, ny = sp0.A.shape[0], sp0.B1.shape[1], sp0.C1.shape[0], sp0.B2.shape[1], sp0.C2.shape[0]
        cost = lambda ms: sum((m * (m + 1) / 2) ** 3 for m in ms)  # noqa: E731
        om_first = cost([2 * n + nw + nz]) <= 3.0 * cost([2 * n, n + nz - nu + nw, n + nw - ny + nz, n, n])
        pair = [(_omega_sdp, top), (_backoff_projected, top)]
        steps += pair if om_first else pair[::-1]
    top_gb = (top.gv * (1.0 + ctx.backoff) + ctx.floor) * ctx.g0
    for step, lv in steps:
        c = step(ctx, lv)
        if _better(c, best):
            best = c
        if lv is not top and step is _direct and best is not None and best.ok and best.cl > top_gb:
            continue  # a less extreme level's controller above the top level's bound: kept, the SDP may do better
        if best is not None and best.ok:
            break
    if best is not None and best.ok:
        if ctx.reserve is not None and _speed(ctx.reserve) <= _speed(best):
            # the fallback is no better conditioned than the certified direct candidate: the latter
            r = _exact(ctx.reserve)
            if r.ok:
                return r
        return best
    if direct:  # the verified point itself, without the conditioning filter
        c = _direct(ctx, top, conditioned=False)
        if _better(c, best):
            best = c
    return _exact(best)


def _assemble(P, ctx: _Ctx, levels, best, lqg, t_start, fail):
    """HinfResult with the consistency of point 2: gamma_opt = min(verified LMI value, certified norms)."""
    g_lmi = levels[-1].gv * ctx.g0
    if best is None:
        return fail(SolverStatus.CERTIFICATE_FAILED, levels[-1].info, ctx.last_reason, g_lmi, float("nan"))
    Ak, Bk, Ck, Dk = best.K
    K = as_statespace(Ak, Bk, Ck, Dk, inputs=_names(P, "outputs", ctx.nmeas, "y"),
                      outputs=_names(P, "inputs", ctx.ncon, "u"), states=[f"xk{i}" for i in range(Ak.shape[0])],
                      name="K")
    if not best.ok:
        return fail(SolverStatus.CERTIFICATE_FAILED, levels[-1].info, ctx.last_reason, g_lmi, best.gb, rej=K,
                    cl=best.cl, poles=best.poles, theta=best.theta, res=best.delta)
    upper = _pending_upper(ctx, best, min(best.cl, lqg, ctx.refused_cl), g_lmi)
    g_opt = min(g_lmi, upper)
    seq = tuple(lv.gv * ctx.g0 for lv in levels)
    gain = levels[-1].gain / max(levels[-1].gv, ctx.floor)
    # attained: the LMI optimum is not undercut by an exhibited controller, and the bound on R, S
    # does not predict a further relative gain above 1e-3; or an exhibited controller reaches 0, the
    # least possible norm (T_zw identically 0, e.g. NN10 with B1 = 0)
    attained = bool(upper <= 0.0 or (upper >= g_lmi * (1.0 - 1e-3) and gain <= 1e-3))
    info = levels[-1].info
    status = info.status if info.ok else SolverStatus.OPTIMAL_INACCURATE
    note = "" if attained else (
        f"; infimum not attained within the bounds (gamma levels {', '.join(f'{g:.4g}' for g in seq)};"
        f" Lyapunov bound {levels[-1].bound:.3g}, predicted further gain {gain:.2g}; best exhibited"
        f" controller {upper:.6g})")
    msg = (f"gamma_opt={g_opt:.6g}, gamma={best.gb:.6g}, certified ||T_zw||_inf={best.cl:.6g}, order {Ak.shape[0]},"
           f" {best.source}" + note)
    elapsed = time.perf_counter() - t_start
    log.info("hinf_lmi: %s (%.2f s)", msg, elapsed)
    return HinfResult(K, g_opt, best.gb, best.cl, best.poles, status, info, ctx.binfo, elapsed, Ak.shape[0],
                      best.theta, best.delta, msg, None, ctx.nsolve, gamma_lmi=g_lmi, gamma_upper=upper,
                      lqg_gamma=lqg, attained=attained, gamma_sequence=seq,
                      bound_sequence=tuple(lv.bound for lv in levels), predicted_gain=gain,
                      gamma_sdp_s=ctx.t_gamma, n_gamma_solves=len(levels), source=best.source)


def _slow_limit(A, omega0: float) -> float:
    """Largest max-Re closed-loop pole the direct path accepts [rad/s, normalised like ``omega0``]:
    ``-min(SLOW_FRACTION omega0, 0.1 x the slowest stable decay of A)``."""
    ev = np.linalg.eigvals(A)
    st = ev.real[ev.real < 0]
    return -min(SLOW_FRACTION * omega0, 0.1 * float(np.min(np.abs(st)))) if st.size else -SLOW_FRACTION * omega0


def hinf_lmi(
    P,
    nmeas: int,
    ncon: int,
    *,
    solver: str = "CLARABEL",
    backoff: float = 3e-3,
    gamma_floor: float = 1e-6,
    beta: float = 1e4,
    backoff_margin: float = 0.1,
    refine: int = 6,
    refine_tol: float = 1e-3,
    fast: bool = True,
    direct: bool = True,
    margin: float = 1e-9,
    balance: bool = True,
    on_failure: str = "raise",
    solver_options: dict | None = None,
    conditioning: float = 1e-7,
    minimal: bool | None = None,
) -> HinfResult:
    """Full-order H-infinity controller by LMIs, gamma minimised directly, certified.

    Parameters
    ----------
    P : control.StateSpace
        Continuous-time generalized plant; inputs ``[w; u]`` (last ``ncon`` are controls), outputs
        ``[z; y]`` (last ``nmeas`` are measurements), as for ``control.hinfsyn``. ``D22 != 0`` is allowed.
    nmeas, ncon : int
        Numbers of measurements and controls.
    solver : str, optional
        cvxpy SDP solver (``"CLARABEL"`` default, ``"SCS"``, ``"CVXOPT"``, ``"SDPA"``, ``"MOSEK"``, ...);
        solvers without a PSD cone are refused (``InputError``).
    backoff : float, optional
        Relative back-off of the delivered bound, ``gamma_b = (1 + backoff) gamma_lmi``.
    gamma_floor : float, optional
        Absolute back-off added to ``gamma_b`` [same units as gamma]; matters only when gamma ~ 0.
    beta : float, optional
        Bound ``R, S <= beta I`` (scaled coordinates) in the gamma minimisation.
    backoff_margin : float, optional
        Strictness of the back-off LMIs as a fraction of ``gamma_b - gamma_lmi``.
    refine, refine_tol : int, float, optional
        At most ``refine`` re-solves in balanced coordinates, made while the multiplier of the bound
        predicts a relative gain above ``refine_tol``.
    fast, direct : bool, optional
        ``direct``: the closed-form reconstruction from the verified gamma point (no further SDP);
        ``fast``: the projected back-off SDP (one) as its fallback.
    margin : float, optional
        Strictness of the gamma-minimisation LMIs (normalised units).
    balance : bool, optional
        State balancing and frequency normalisation of the plant.
    on_failure : {"raise", "return"}, optional
        ``"raise"``: raise :class:`~asedesign.errors.SolverError` / :class:`~asedesign.errors.CertificateError`
        (result in ``exc.result``); ``"return"``: return the failed result (``controller is None``).
    solver_options : dict, optional
        Passed to the solver through :func:`asedesign.solvers.solve_cvxpy`.
    conditioning : float, optional
        Weight ``lam`` of ``min gamma + lam t`` (``R, S <= t I``), relative to the gamma scale: picks a
        well-conditioned near-optimal point; costs at most ``lam (beta - t)`` (relative) in gamma.
    minimal : bool or None, optional
        Solve on the minimal realisation of ``P`` when it has stable uncontrollable / unobservable
        states; ``None`` (default): only for plants of more than ``MINIMAL_STATES`` (20) states, where
        the SDP's cost (~ n^6) makes the reduction worth a second solve should it fail (on small plants
        it changes little and costs one: ROC5's minimal plant fails its certificate, the full one passes) (:func:`asedesign.synthesis.minimal.minimal_plant`: the same ``T_zw`` for every
        controller, a smaller SDP), then certify the controller on ``P`` itself; if that certificate
        disagrees or the minimal plant's synthesis fails, ``P`` is solved as it is
        (``HinfResult.nstates_removed`` says which was used).

    Returns
    -------
    HinfResult
    """
    t_start = time.perf_counter()
    _check_options(on_failure, backoff, beta, margin, gamma_floor, refine_tol, backoff_margin, conditioning)
    solver = check_sdp_solver(solver)
    _check_plant(P)
    parts = _partition(P, nmeas, ncon)
    if minimal or (minimal is None and parts[0].shape[0] > MINIMAL_STATES):
        mp = minimal_plant(P if hasattr(P, "input_labels") else _parts_to_ss(parts))  # keeps the signal names
        if mp.reduced:
            opts = dict(solver=solver, backoff=backoff, gamma_floor=gamma_floor, beta=beta, backoff_margin=backoff_margin,
                        refine=refine, refine_tol=refine_tol, fast=fast, direct=direct, margin=margin, balance=balance,
                        solver_options=solver_options, conditioning=conditioning)
            return _solve_minimal(P, mp, nmeas, ncon, opts, on_failure, t_start)
    A, B1, B2, C1, C2, D11, D12, D21, D22 = parts
    sp = _prepare(A, B1, B2, C1, C2, D11, D12, D21, balance=balance)
    # PBH on the balanced, frequency-normalised plant; modes reported in rad/s
    _pbh_check(sp.A, sp.B2, what="(A, B2) is not stabilisable", unit=sp.omega0)
    _pbh_check(sp.A.T, sp.C2.T, what="(C2, A) is not detectable", unit=sp.omega0)
    n = sp.A.shape[0]
    full = _parts_to_ss(parts)
    lqg, om_lqg = _lqg_bound(sp, full, D22, nmeas, ncon)
    g0 = lqg if np.isfinite(lqg) and lqg > 1e3 * gamma_floor else 1.0
    ctx = _Ctx(full, D22, nmeas, ncon, g0, solver, dict(solver_options or {}), backoff, gamma_floor / g0, margin,
               backoff_margin, _slow_limit(A, sp.omega0), DIRECT_SPEED * sp.omega0, om_lqg=om_lqg, lqg=lqg)

    def fail(status, info, msg, gamma_opt=float("nan"), gamma=float("nan"), rej=None, cl=float("nan"),
             poles=np.zeros(0), theta=float("nan"), res=float("nan")):
        info = SolveInfo(info.solver, status, info.raw_status, info.iterations, info.solve_s, msg)
        r = HinfResult(None, gamma_opt, gamma, cl, poles, status, info, ctx.binfo, time.perf_counter() - t_start,
                       n, theta, res, msg, rej, ctx.nsolve, gamma_lmi=gamma_opt, lqg_gamma=lqg,
                       gamma_sdp_s=ctx.t_gamma)
        log.warning("hinf_lmi failed: %s", msg)
        if on_failure == "raise":
            exc = CertificateError(msg) if status is SolverStatus.CERTIFICATE_FAILED else SolverError(msg, info)
            exc.result = r
            raise exc
        return r

    levels, info, _b = _gamma_levels(ctx, _normalize_gamma(sp, g0), beta=beta, margin=margin, lam=conditioning,
                                     refine=refine, refine_tol=refine_tol)
    if not levels:
        reason = {
            SolverStatus.INFEASIBLE: "the H-infinity LMIs are infeasible (no stabilising controller within the bounds)",
            SolverStatus.UNBOUNDED: "the LMI problem is reported unbounded",
        }.get(info.status, f"gamma minimisation failed ({info.raw_status}) {info.message}")
        return fail(info.status if not info.ok else SolverStatus.FAILED, info, reason)
    best = _reconstruct(ctx, levels, direct=direct, fast=fast)
    best = _not_worse_than_lqg(ctx, levels[-1], best, lqg)
    return _assemble(P, ctx, levels, best, lqg, t_start, fail)


def _solve_minimal(P, mp, nmeas: int, ncon: int, opts: dict, on_failure: str, t_start: float) -> HinfResult:
    """:func:`hinf_lmi` on the minimal plant ``mp.sys``, restated for ``P`` (:func:`_on_full_plant`);
    ``P`` itself if that fails."""
    r = _on_full_plant(P, hinf_lmi(mp.sys, nmeas, ncon, minimal=False, on_failure="return", **opts), mp, nmeas, ncon,
                       t_start)
    if r is not None:
        return r
    r = hinf_lmi(P, nmeas, ncon, minimal=False, on_failure=on_failure, **opts)
    return replace(r, solve_s=time.perf_counter() - t_start)


def _on_full_plant(P, r: HinfResult, mp, nmeas: int, ncon: int, t_start: float) -> HinfResult | None:
    """The result ``r`` of the minimal plant ``mp.sys`` restated for the full plant ``P``: the
    delivered controller's closed loop on ``P`` (poles, ``||T_zw||_inf`` by :func:`_certified_norm`),
    which must be stable and within the certified bound ``gamma (1 + 1e-3)``; ``None`` (solve ``P``
    itself) if it is not, or if ``r`` failed (the full plant's own scaling may do better: ROC5)."""
    note = f"; solved on the minimal realisation ({mp.nstates_full} -> {mp.nstates} states)"
    if not r.ok:
        log.info("hinf_lmi: the minimal plant failed (%s); solving the full plant", r.message)
        return None
    A, B, C, D = closed_loop(P, r.controller, nmeas, ncon)
    poles = np.linalg.eigvals(A)
    limit = r.gamma * (1.0 + 1e-3)
    cl = _certified_norm(A, B, C, D, poles, limit) if np.all(poles.real < 0) else float("inf")
    if not cl <= limit:
        log.warning("hinf_lmi: the minimal-plant controller fails on the full plant (||T_zw||_inf %.6g, bound %.6g);"
                    " solving the full plant", cl, r.gamma)
        return None
    return replace(r, closed_loop_hinf=cl, closed_loop_poles=poles, message=r.message + note,
                   solve_s=time.perf_counter() - t_start, nstates_removed=mp.nstates_full - mp.nstates,
                   gamma_upper=min(r.gamma_upper, cl), gamma_opt=min(r.gamma_opt, cl))


def _lqg_candidate(ctx: _Ctx, lv: _Level):
    """The LQG cross-check controller as a candidate, certified at its own norm (``source = "lqg"``)."""
    return _certify(ctx, ctx.om_lqg, lv.sp, ctx.lqg / ctx.g0, float("nan"), float("nan"), "lqg")


def _not_worse_than_lqg(ctx: _Ctx, lv: _Level, best, lqg: float):
    """The LQG cross-check controller instead of a certified reconstruction that is worse by more than
    0.1 % (singular plants whose optimal point does not reconstruct: AC18 11.54 vs LQG 10.25, ROC4,
    IH); certified the same way, at its own norm (``source = "lqg"``). A failed reconstruction is not
    replaced: the result then stays a certificate failure of the H-infinity design."""
    if best is None or not best.ok or ctx.om_lqg is None or not (lqg < best.cl * (1.0 - 1e-3)):
        return best
    c = _lqg_candidate(ctx, lv)
    return c if c is not None and c.ok and c.cl < best.cl else best


def _sigma_evaluator(A, B, C, D, chunk: int = 512):
    """``f(omega) = sigma_max(C (j w I - A)^-1 B + D)`` on ``omega`` [rad/s], batched over frequencies.

    One complex Schur form ``A = Z T Z^H`` (unitary ``Z``, made once and shared by every call of
    ``f``), then, ``chunk`` frequencies at a time, the triangular systems ``(j w I - T) X = Z^H B``
    by back substitution (``n`` row steps, each one vector-matrix product over all frequencies and
    inputs; backward stable like the Hessenberg-LU solve of :func:`asedesign.lti.freqresp_sigma_max`,
    O(n^2) per frequency instead of O(n^3)); ``sigma_max^2`` is the largest eigenvalue of the smaller
    Gram matrix of ``G = C Z X + D`` (relative accuracy ~ eps for the largest singular value).
    """
    n = A.shape[0]
    if n == 0 or B.shape[1] == 0 or C.shape[0] == 0:
        d = np.linalg.norm(D, 2) if D.size else 0.0
        return lambda omega: np.full(np.atleast_1d(omega).size, d)
    T, Z = sla.schur(A, output="complex")
    Bt, Ct, tdg = Z.conj().T @ B, C @ Z, np.diag(T).copy()
    m, p = B.shape[1], C.shape[0]

    def f(omega):
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        out = np.empty(omega.size)
        for k in range(0, omega.size, chunk):
            s = 1j * omega[k:k + chunk]
            ns = s.size
            X = np.empty((n, ns, m), dtype=complex)  # X[i] = row i of (s I - T)^-1 Bt, for every s
            for i in range(n - 1, -1, -1):
                r = Bt[i][None, :] + (T[i, i + 1:] @ X[i + 1:].reshape(n - i - 1, ns * m)).reshape(ns, m)
                X[i] = r / (s - tdg[i])[:, None]
            G = (Ct @ X.reshape(n, ns * m)).reshape(p, ns, m).transpose(1, 0, 2) + D[None]
            out[k:k + chunk] = _sigma_max_stack(G)
        return out

    return f


def _sigma_max_stack(G) -> np.ndarray:
    """Largest singular value of each matrix of a stack ``G`` (``k x p x m``), from the largest
    eigenvalue of the smaller Gram matrix (closed form when it is 1 x 1 or 2 x 2)."""
    Gh = np.conj(np.swapaxes(G, 1, 2))
    W = G @ Gh if G.shape[1] <= G.shape[2] else Gh @ G
    if W.shape[1] == 1:
        lam = W[:, 0, 0].real
    elif W.shape[1] == 2:
        a, c, b = W[:, 0, 0].real, W[:, 1, 1].real, W[:, 0, 1]
        lam = 0.5 * (a + c) + np.sqrt(0.25 * (a - c) ** 2 + np.abs(b) ** 2)
    else:
        lam = np.linalg.eigvalsh(W)[:, -1]
    return np.sqrt(np.maximum(lam, 0.0))


def _sigma_grid(A, B, C, D, omega, chunk: int = 512) -> np.ndarray:
    """``sigma_max`` of ``(A, B, C, D)`` on ``omega`` [rad/s] (see :func:`_sigma_evaluator`)."""
    return _sigma_evaluator(A, B, C, D, chunk)(omega)


def _certified_norm(A, B, C, D, poles, limit: float = float("inf")) -> float:
    """``||T_zw||_inf`` of a stable closed loop: the Hamiltonian level-set value, never below
    ``sigma_max`` sampled on a grid spanning the pole magnitudes and around the level-set peak, each
    of the three largest local maxima of the grid refined by a zoomed grid (the three zooms batched in
    one evaluation per level; guards the level-set method against ill-conditioned closed loops of
    near-singular designs: measured 5e-4 low on a random 2-state plant with controller poles at
    -4e3 rad/s). The grid is sampled first: once a sampled value exceeds ``limit`` the loop fails its
    certificate whatever the rest gives, and that value (a lower bound of the norm) is returned at once,
    without the level-set run or the further zooms."""
    mags = np.abs(poles)
    lo = max(float(np.min(mags[mags > 0])) if np.any(mags > 0) else 1.0, 1e-12)
    hi = max(float(np.max(mags)), lo)
    grid = np.logspace(np.log10(lo) - 2, np.log10(hi) + 1, 240)
    ev = _sigma_evaluator(A, B, C, D)
    sig = ev(np.r_[0.0, grid])
    if float(np.max(sig)) > limit:  # a sampled value already above the limit: fails, no level-set run needed
        return float(np.max(sig))
    h = hinf_norm((A, B, C, D))
    val = float(h.value)
    if val > limit:  # fails anyway: the guard below can only raise the value
        return val
    best = max(val, float(np.max(sig)))
    sig = sig[1:]
    pk = float(h.peak_omega) if np.isfinite(h.peak_omega) else 0.0
    if pk > 0:  # the grid refined around the level-set peak
        wp = pk * np.logspace(-0.02, 0.02, 21)
        sp_ = ev(wp)
        best = max(best, float(np.max(sp_)))
        order = np.argsort(np.r_[grid, wp], kind="stable")
        grid, sig = np.r_[grid, wp][order], np.r_[sig, sp_][order]
    inner = np.flatnonzero((sig[1:-1] >= sig[:-2]) & (sig[1:-1] >= sig[2:])) + 1
    wins = [(grid[k - 1], grid[k + 1]) for k in inner[np.argsort(sig[inner])[::-1][:3]]]
    for _ in range(3 if wins else 0):  # zoom: 3 x 25 points per maximum (relative width 1e-3 at the end)
        ws = [np.linspace(lo_w, hi_w, 25) for lo_w, hi_w in wins]
        sw = ev(np.concatenate(ws)).reshape(len(ws), 25)
        best = max(best, float(np.max(sw)))
        if best > limit:
            return best
        wins = []
        for w, s_w in zip(ws, sw):
            j = int(np.argmax(s_w))
            wins.append((w[max(j - 1, 0)], w[min(j + 1, w.size - 1)]))
    return best


def _parts_to_ss(parts):
    """(A, B, C, D) of the plant from its partition blocks."""
    A, B1, B2, C1, C2, D11, D12, D21, D22 = parts
    return (A, np.hstack([B1, B2]), np.vstack([C1, C2]), np.block([[D11, D12], [D21, D22]]))


def _names(P, attr, k, prefix):
    labels = getattr(P, "input_labels" if attr == "inputs" else "output_labels", None)
    if labels is not None and len(labels) >= k:
        return list(labels[-k:])
    return [f"{prefix}{i}" for i in range(k)]
