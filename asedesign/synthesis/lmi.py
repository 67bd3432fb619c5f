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
3. **Refinement.** When the bound on ``R, S`` is active (singular problems whose infimum needs
   unbounded Lyapunov matrices) and its multipliers predict a relative gain above ``refine_tol``
   (``beta tr(Z_R + Z_S)``), the gamma minimisation is re-solved in the state coordinates that
   balance the previous ``(R, S)`` (``T^-1 R T^-T = T' S T = Sigma``), up to ``refine`` times.
4. **Back-off and reconstruction** at ``gamma_b = (1 + backoff) gamma_opt``, in the coordinates
   balancing ``(R, S)`` and with ``w, z`` normalised by ``gamma_opt`` (target ~1). Direct path
   (no second SDP): ``(a Sigma, a Sigma)``, ``a = 1 + backoff/2``, is feasible at ``a gamma_opt``
   with a strict coupling; the closed-form reconstruction below from it, accepted when certified
   and not ill-conditioned (closed-loop decay, controller poles within ``DIRECT_SPEED omega0``). Fast path: the
   projected LMIs strict by a fraction of the back-off with ``[R I; I S] >= c I`` and
   ``min t: R, S <= t I``, then the closed-form Iwasaki-Skelton solution of the bounded-real
   inequality with ``P = [Sigma, (Sigma^2 - I)^1/2; (Sigma^2 - I)^1/2, Sigma]``. Fallback: the
   change-of-variables LMI of Scherer, Gahinet & Chilali (1997), conditioned the same way, with
   the explicit inversion through the balanced factorisation ``V U' = I - Y X`` (SVD). If nothing
   certifies, the less extreme gamma level is used and the back-off doubled; last, the gamma
   minimisation is re-solved with a larger strictness margin and reconstructed directly.
5. **Certificate.** On the original (unscaled, ``D22`` included) plant: closed-loop poles in the open
   left half-plane and ``||T_zw||_inf`` by the Hamiltonian level-set method of
   :func:`asedesign.lti.hinf_norm` (never below ``sigma_max`` sampled on a frequency grid) must be
   ``<= gamma_b (1 + 1e-3)``. Otherwise the result has status
   ``CERTIFICATE_FAILED`` and no controller.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .._arrays import readonly, set_array
from ..errors import CertificateError, InputError, SolverError
from ..lti import as_statespace, hinf_norm, ss_arrays
from ..solvers import SolveInfo, SolverStatus, solve_cvxpy

__all__ = ["HinfResult", "hinf_lmi", "closed_loop"]

log = logging.getLogger(__name__)

CERT_RTOL = 1e-3  # certified norm may exceed the reported gamma by at most this fraction
DIRECT_SPEED = 1e4  # direct-path controllers: poles at most this times the plant's frequency scale


@dataclass(frozen=True, eq=False)
class HinfResult:
    """Outcome of :func:`hinf_lmi`.

    Attributes
    ----------
    controller : control.StateSpace or None
        The certified full-order controller ``u = K y`` (inputs = measurements, outputs = controls);
        ``None`` when the result failed (``status`` not ok).
    gamma_opt : float
        Optimum of the gamma-minimisation LMI (with the bound ``beta`` on ``R, S``).
    gamma : float
        Bound the delivered controller is certified for (``gamma_b = (1 + backoff) gamma_opt``).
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
    """Diagonal state scaling d (powers of 2) balancing rows of [A B] against columns of [A; C]."""
    n = A.shape[0]
    d = np.ones(n)
    for _ in range(iters):
        changed = False
        for i in range(n):
            As = A * (d[None, :] / d[:, None])  # T^-1 A T with T = diag(d)
            col = np.linalg.norm(np.r_[As[:, i], C[:, i] * d[i]]) - abs(As[i, i])
            row = np.linalg.norm(np.r_[As[i, :], B[i, :] / d[i]]) - abs(As[i, i])
            if col == 0.0 or row == 0.0:
                continue
            f = 2.0 ** np.round(0.5 * np.log2(row / col))
            if f != 1.0 and abs(np.log2(f)) >= 1:
                d[i] *= f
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


def _solve_gamma(sp: _Scaled, *, solver, beta, eps, options):
    import cvxpy as cp

    n = sp.A.shape[0]
    R = cp.Variable((n, n), symmetric=True)
    S = cp.Variable((n, n), symmetric=True)
    g = cp.Variable()
    I = np.eye(n)
    cons = _build_lmis(sp, R, S, g, eps)
    bounds = [R << beta * I, S << beta * I]
    cons += [cp.bmat([[R, I], [I, S]]) >> 0, g >= 0] + bounds
    prob = cp.Problem(cp.Minimize(g), cons)
    info = solve_cvxpy(prob, solver=solver, **options)
    if not info.ok or g.value is None:
        return info, None, None, None, float("inf")
    Rv, Sv, gv = _sym(np.asarray(R.value)), _sym(np.asarray(S.value)), float(g.value)
    viol = _point_violation(sp, Rv, Sv, gv)
    if viol > 1e-5:
        # an "inaccurate" point that violates the LMIs (seen with relaxed tolerances) is no optimum
        msg = f"solver point violates the LMIs by {viol:.2g} (relative)"
        log.debug("gamma solve rejected: %s", msg)
        return (SolveInfo(info.solver, SolverStatus.NUMERICAL_ERROR, info.raw_status, info.iterations, info.solve_s, msg),
                None, None, None, float("inf"))
    # sensitivity of the optimum to the bound: d gamma / d log(beta) = -beta tr(Z_R + Z_S) with
    # Z the multipliers of R, S <= beta I; estimates the gamma still to be gained by a larger bound
    try:
        gain = float(beta * sum(np.trace(np.asarray(c.dual_value)) for c in bounds))
    except (TypeError, ValueError):
        gain = float("inf")
    if not np.isfinite(gain):
        gain = float("inf")
    return info, float(g.value), np.asarray(R.value), np.asarray(S.value), max(gain, 0.0)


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


def _reconstruct_projected(sp: _Scaled, R, S, gamma_b):
    """Controllers from (R, S) by the Iwasaki-Skelton formula; list of (max eig / gamma, Omega).

    In the coordinates balancing (R, S) to Sigma, the closed-loop Lyapunov matrix is
    P = [Sigma, (Sigma^2 - I)^1/2; (Sigma^2 - I)^1/2, Sigma] (its inverse has R upper left), and
    Omega = -mu Gamma' Phi Lambda' (Lambda Phi Lambda')^-1, Phi = (mu Gamma Gamma' - Theta)^-1
    solves Theta + Gamma Omega Lambda + (.)' < 0 for every admissible mu.
    """
    T, sig = _balancing_transform(R, S)
    if T is None:
        raise np.linalg.LinAlgError("R or S not positive definite")
    if sig.min() < 1.0 - 1e-6:
        raise np.linalg.LinAlgError(f"coupling [R I; I S] >= 0 violated (sigma_min {sig.min():.6g})")
    sig = np.maximum(sig, 1.0)
    spT = _transform(sp, T)
    off = np.sqrt(sig**2 - 1.0)
    P = np.block([[np.diag(sig), np.diag(off)], [np.diag(off), np.diag(sig)]])
    Theta, Gam, Lam = _brl_data(spT, P, gamma_b)
    Q, Rg = np.linalg.qr(Gam, mode="complete")
    r = Gam.shape[1]
    Th = Q.T @ Theta @ Q
    T11, T12, T22 = Th[:r, :r], Th[:r, r:], Th[r:, r:]
    if T22.size and np.linalg.eigvalsh(T22).max() >= 0:
        raise np.linalg.LinAlgError("Theta not negative on ker Gamma'")
    Sc = T11 - T12 @ np.linalg.solve(T22, T12.T) if T22.size else T11
    Rr = Rg[:r, :r]
    M = np.linalg.solve(Rr, np.linalg.solve(Rr, Sc).T)
    mu0 = max(float(np.linalg.eigvalsh(_sym(M)).max()), 1e-9)
    GG = Gam @ Gam.T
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
    if np.any(D22 != 0):  # loop shift: K = K0 (I + D22 K0)^-1
        nu = Dk.shape[0]
        Zm = np.eye(nu) + Dk @ D22
        if np.linalg.cond(Zm) > 1e12:
            raise np.linalg.LinAlgError("I + Dk D22 is singular: the loop shift for D22 != 0 is ill-posed")
        Z = np.linalg.inv(Zm)
        Ak = Ak - Bk @ D22 @ Z @ Ck
        Bk = Bk @ (np.eye(D22.shape[0]) - D22 @ Z @ Dk)
        Ck = Z @ Ck
        Dk = Z @ Dk
    return Ak, Bk, Ck, Dk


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


# ----------------------------------------------------------------------------------------------
# public entry point
# ----------------------------------------------------------------------------------------------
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
) -> HinfResult:
    """Full-order H-infinity controller by LMIs, gamma minimised directly, certified.

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant; inputs ``[w; u]`` (last ``ncon`` are controls), outputs ``[z; y]`` (last
        ``nmeas`` are measurements), as for ``control.hinfsyn``. ``D22 != 0`` is allowed.
    nmeas, ncon : int
        Numbers of measurements and controls.
    solver : str, optional
        cvxpy conic solver (``"CLARABEL"`` default, ``"SCS"``, ...).
    backoff : float, optional
        Relative gamma back-off of the conditioning solve, ``gamma_b = (1 + backoff) gamma_opt``.
    gamma_floor : float, optional
        Absolute back-off added to ``gamma_b`` [same units as gamma]; matters only when
        ``gamma_opt`` is ~0.
    beta : float, optional
        Bound ``R, S <= beta I`` (scaled coordinates) in the gamma minimisation.
    refine : int, optional
        Maximum number of re-solves of the gamma minimisation in balanced coordinates when the
        bound ``beta`` is active.
    refine_tol : float, optional
        A re-solve is made only when the multipliers of ``R, S <= beta I`` predict a relative gain
        in gamma above ``refine_tol``; refinement stops when a re-solve gains less than that.
    direct : bool, optional
        Try first the closed-form reconstruction from the gamma-optimal point itself, scaled by
        ``1 + backoff/2`` (no second SDP); the back-off solves are the fallback.
    fast : bool, optional
        Try first the projected back-off with the closed-form (Iwasaki-Skelton) reconstruction,
        which is much cheaper than the change-of-variables LMI; the latter is the fallback.
    backoff_margin : float, optional
        Strictness of the projected LMIs in the back-off solve, as a fraction of
        ``gamma_b - gamma_opt``.
    margin : float, optional
        Strictness margin of the LMIs relative to the (normalised) problem scale.
    balance : bool, optional
        State balancing and frequency normalisation of the plant.
    on_failure : {"raise", "return"}, optional
        ``"raise"``: raise :class:`~asedesign.errors.SolverError` (infeasible or failed solves) or
        :class:`~asedesign.errors.CertificateError` (failed certificate), with the result in
        ``exc.result``; ``"return"``: return the failed :class:`HinfResult` (``controller is None``).
    solver_options : dict, optional
        Passed to the solver through :func:`asedesign.solvers.solve_cvxpy`.

    Returns
    -------
    HinfResult
    """
    t_start = time.perf_counter()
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
    opts = dict(solver_options or {})
    parts = _partition(P, nmeas, ncon)
    A, B1, B2, C1, C2, D11, D12, D21, D22 = parts
    sp = _prepare(A, B1, B2, C1, C2, D11, D12, D21, balance=balance)
    # PBH on the balanced, frequency-normalised plant; modes reported in rad/s
    _pbh_check(sp.A, sp.B2, what="(A, B2) is not stabilisable", unit=sp.omega0)
    _pbh_check(sp.A.T, sp.C2.T, what="(C2, A) is not detectable", unit=sp.omega0)
    n = sp.A.shape[0]

    def fail(status, info, msg, gamma_opt=float("nan"), gamma=float("nan"), binfo=None, rej=None,
             cl=float("nan"), poles=np.zeros(0), theta=float("nan"), res=float("nan")):
        info = SolveInfo(info.solver, status, info.raw_status, info.iterations, info.solve_s, msg)
        r = HinfResult(None, gamma_opt, gamma, cl, poles, status, info, binfo,
                       time.perf_counter() - t_start, n, theta, res, msg, rej, nsolve)
        log.warning("hinf_lmi failed: %s", msg)
        if on_failure == "raise":
            exc = CertificateError(msg) if status is SolverStatus.CERTIFICATE_FAILED else SolverError(msg, info)
            exc.result = r
            raise exc
        return r

    # ---- gamma minimisation -----------------------------------------------------------------
    # retries on solver failure with a tighter bound; when the bound on R, S is active the
    # problem is re-solved in the coordinates balancing the previous (R, S) (the bound then
    # applies to the balanced Gramian-like values, which extends the search).
    info, g_opt, R1, S1, gain = None, None, None, None, float("inf")
    sp_g = sp
    nsolve = 0
    # a numerical failure is retried with a tighter bound, an infeasibility report with a looser one
    # (Clarabel: a numerical failure is first retried with a relaxed "reduced" gap tolerance: it
    # stalls near the optimum on some singular plants, e.g. HE5 at a relative gap of 4e-3; the
    # primal objective is then still an attained LMI value, and the certificate is unchanged)
    b = beta
    relaxed = dict(reduced_tol_gap_rel=5e-3, reduced_tol_gap_abs=1e-9, reduced_tol_feas=1e-5)
    opts_g = opts
    eps_g = margin
    for _ in range(5):
        info, g_opt, R1, S1, gain = _solve_gamma(sp_g, solver=solver, beta=b, eps=eps_g, options=opts_g)
        nsolve += 1
        if g_opt is not None:
            break
        if info.status is SolverStatus.INFEASIBLE:
            b = b * 100.0
        elif info.message.startswith("solver point violates") and eps_g < 1e-6:
            eps_g = 1e-6  # "optimal" but R or S not definite (FS, gamma ~ 1e5): a strict margin
        elif solver.upper() == "CLARABEL" and opts_g is opts:
            opts_g = {**relaxed, **opts}
        else:
            b = b * 1e-2
    levels = []  # (scaled plant, gamma optimum, R, S), best gamma last
    if g_opt is not None:
        levels.append((sp_g, g_opt, R1, S1))
        for _ in range(refine):
            # re-solve only when the bound is active AND its multipliers say that a larger bound
            # still gains more than refine_tol (relative) in gamma
            if max(np.linalg.norm(R1, 2), np.linalg.norm(S1, 2)) < 0.5 * b:
                break
            if gain <= refine_tol * max(g_opt, gamma_floor):
                break
            T, _sig = _balancing_transform(R1, S1)
            if T is None:
                break
            sp_t = _transform(sp_g, T)
            info2, g2, R2_, S2_, gain2 = _solve_gamma(sp_t, solver=solver, beta=b, eps=eps_g, options=opts_g)
            nsolve += 1
            if g2 is None or g2 >= g_opt * (1 - 1e-4):
                break
            improved = g_opt - g2
            sp_g, info, g_opt, R1, S1, gain = sp_t, info2, g2, R2_, S2_, gain2
            levels.append((sp_g, g_opt, R1, S1))
            if improved < refine_tol * g_opt:
                break  # diminishing returns
    if g_opt is None:
        reason = {
            SolverStatus.INFEASIBLE: "the H-infinity LMIs are infeasible (no stabilising controller within the bounds)",
            SolverStatus.UNBOUNDED: "the LMI problem is reported unbounded",
        }.get(info.status, f"gamma minimisation failed ({info.raw_status}) {info.message}")
        return fail(info.status if not info.ok else SolverStatus.FAILED, info, reason)
    g_opt = max(g_opt, 0.0)
    gamma_b = g_opt * (1.0 + backoff) + gamma_floor
    # ---- back-off / conditioning, reconstruction, certificate ----------------------------------
    # from the best gamma level down to the less extreme ones when the back-off solve fails
    best, binfo, theta = None, None, float("nan")
    last_reason = "back-off solve failed"
    full = _parts_to_ss(parts)
    def _certify(Om, sp_l, gb, tval, dl):
        nonlocal last_reason
        try:
            Ak, Bk, Ck, Dk = _unscale_controller(sp_l, Om, D22)
            Acl, Bcl, Ccl, Dcl = closed_loop(full, (Ak, Bk, Ck, Dk), nmeas, ncon)
        except (np.linalg.LinAlgError, InputError) as exc:
            last_reason = f"reconstruction failed: {exc}"
            return None
        poles = np.linalg.eigvals(Acl)
        try:
            cl = _certified_norm(Acl, Bcl, Ccl, Dcl, poles) if np.max(poles.real) < 0 else float("inf")
        except np.linalg.LinAlgError as exc:
            last_reason = f"closed-loop norm evaluation failed: {exc}"
            return None
        ok = bool(np.isfinite(cl) and cl <= gb * (1.0 + CERT_RTOL))
        if not ok:
            last_reason = (
                f"closed loop unstable (max Re pole {np.max(poles.real):.3g})"
                if not np.isfinite(cl)
                else f"certified norm {cl:.6g} > gamma {gb:.6g} (1 + {CERT_RTOL})"
            )
        log.debug("certificate at gamma_b %.6g: %s (norm %.6g)", gb, "pass" if ok else "fail", cl)
        return (ok, cl, gb, poles, (Ak, Bk, Ck, Dk), dl, tval)

    # a direct-path closed loop must not be slower than the slowest stable open-loop pole (half its
    # decay rate), nor than 1e-4 of the plant's frequency scale
    ev_ol = np.linalg.eigvals(A)
    stable_re = ev_ol.real[ev_ol.real < 0]
    slow_limit = -min(1e-4 * sp.omega0, 0.5 * float(np.min(np.abs(stable_re)))) if stable_re.size else -1e-4 * sp.omega0

    # ... and its controller poles must stay within DIRECT_SPEED times the plant's frequency scale
    fast_limit = DIRECT_SPEED * sp.omega0

    def _direct(spb, sp_l, sig, g_l, g0, gb1, gb2, conditioned=True):
        """Closed-form reconstruction from the gamma-level point itself (no further SDP).

        In the coordinates balancing it, (R, S) = (Sigma, Sigma); (a Sigma, a Sigma) at a gamma_l is
        feasible for the projected LMIs (congruence diag(sqrt a I, sqrt a I, I / sqrt a)) with
        [aR I; I aS] > 0 strictly; the controller is built at gamma_b >= a gamma_l.
        """
        nonlocal last_reason
        best_d = None
        for a, gb in ((1.0, gb1), (1.0 + 0.5 * backoff, gb1), (1.0 + backoff, gb2)):
            try:
                cands = _reconstruct_projected(spb, a * np.diag(sig), a * np.diag(sig), gb / g0)
            except np.linalg.LinAlgError as exc:
                last_reason = f"reconstruction from the gamma-optimal point failed: {exc}"
                continue
            for _res, Om in cands[:2]:
                c = _certify(Om, sp_l, gb, a * float(np.max(sig)) / g0, margin)
                if c is not None and c[0]:
                    speed = float(np.max(np.abs(np.linalg.eigvals(c[4][0])))) if c[4][0].size else 0.0
                    log.debug("direct a=%.4g: controller speed %.3g rad/s (limit %.3g)", a, speed, fast_limit)
                    if conditioned and (np.max(c[3].real) > slow_limit or speed > fast_limit):
                        # certified but ill-conditioned (nearly marginal closed loop, or controller
                        # poles far beyond the plant's bandwidth): left to the conditioned back-off
                        last_reason = (f"direct reconstruction ill-conditioned (max Re pole {np.max(c[3].real):.3g},"
                                       f" controller speed {speed:.3g} rad/s)")
                        c = (False,) + c[1:]
                if c is not None and (best_d is None or (c[0] and not best_d[0]) or (c[0] == best_d[0] and c[1] < best_d[1])):
                    best_d = c
                if best_d is not None and best_d[0]:
                    return best_d
        return best_d

    for sp_l, g_l, R_l, S_l in reversed(levels):
        g_l = max(g_l, 0.0)
        log.debug("reconstruction at the gamma level %.6g", g_l)
        T, _sig = _balancing_transform(R_l, S_l)
        spb = _transform(sp_l, T) if T is not None else sp_l
        g0 = g_l if g_l > 1e3 * gamma_floor and g_l > 0 else 1.0
        spb = _normalize_gamma(spb, g0)
        gb1 = g_l * (1.0 + backoff) + gamma_floor
        gb2 = g_l * (1.0 + 2.0 * backoff) + gamma_floor
        # (gamma_b, strictness, coupling margin, weight of the controller-norm bound)
        d1 = max(backoff_margin * (gb1 - g_l), margin)
        d2 = max(1e-2 * backoff_margin * (gb1 - g_l), margin)
        attempts = [
            (gb1, d1, 1e-3, 0.0),
            (gb1, d2, 1e-6, 1.0),
            (gb1, d2, 1e-6, 0.0),
            (gb2, max(backoff_margin * (gb2 - g_l), margin), 1e-6, 0.0),
        ]
        if direct and T is not None:
            c = _direct(spb, sp_l, _sig, g_l, g0, gb1, gb2)
            if c is not None and (best is None or (c[0] and not best[0]) or (c[0] == best[0] and c[1] < best[1])):
                best = c
        if best is not None and best[0]:
            break
        for dl, cpl in ((d1, 1e-3), (d2, 1e-6)) if fast else ():
            # fast path: projected back-off + closed-form reconstruction
            nsolve += 1
            binfo, pv = _solve_backoff_projected(spb, gb1 / g0, solver=solver, delta=dl / g0, coupling=cpl,
                                                 options=opts)
            if pv is None:
                last_reason = f"back-off solve failed ({binfo.raw_status}) {binfo.message}".strip()
                continue
            try:
                cands = _reconstruct_projected(spb, pv["R"], pv["S"], gb1 / g0)
            except np.linalg.LinAlgError as exc:
                cands = []
                last_reason = f"reconstruction failed: {exc}"
            for _res, Om in cands[:2]:
                c = _certify(Om, sp_l, gb1, pv["t"], dl)
                if c is not None and (best is None or (c[0] and not best[0]) or (c[0] == best[0] and c[1] < best[1])):
                    best = c
                if best is not None and best[0]:
                    break
            if best is not None and best[0]:
                break
        if best is not None and best[0]:
            break
        for gb, dl, cpl, wk in attempts:
            nsolve += 1
            binfo, vals = _solve_backoff(spb, gb / g0, solver=solver, delta=dl / g0, coupling=cpl,
                                         options=opts, wk=wk)
            if vals is None:
                last_reason = f"back-off solve failed ({binfo.raw_status}) {binfo.message}".strip()
                continue
            theta = vals["t"]
            try:
                Om = _reconstruct_scg(spb, vals)
                Ak, Bk, Ck, Dk = _unscale_controller(sp_l, Om, D22)
                Acl, Bcl, Ccl, Dcl = closed_loop(full, (Ak, Bk, Ck, Dk), nmeas, ncon)
            except (np.linalg.LinAlgError, InputError) as exc:
                last_reason = f"reconstruction failed: {exc}"
                continue
            poles = np.linalg.eigvals(Acl)
            try:
                cl = _certified_norm(Acl, Bcl, Ccl, Dcl, poles) if np.max(poles.real) < 0 else float("inf")
            except np.linalg.LinAlgError as exc:
                last_reason = f"closed-loop norm evaluation failed: {exc}"
                continue
            ok = bool(np.isfinite(cl) and cl <= gb * (1.0 + CERT_RTOL))
            cand = (ok, cl, gb, poles, (Ak, Bk, Ck, Dk), dl, theta)
            if best is None or (ok and not best[0]) or (ok == best[0] and cl < best[1]):
                best = cand
            if ok:
                break
            last_reason = (
                f"closed loop unstable (max Re pole {np.max(poles.real):.3g})"
                if not np.isfinite(cl)
                else f"certified norm {cl:.6g} > gamma {gb:.6g} (1 + {CERT_RTOL})"
            )
        if best is not None and best[0]:
            break
        # last resort at this level: closed-form reconstruction from the gamma-level (R, S)
        try:
            cands = _reconstruct_projected(sp_l, R_l, S_l, gb2)
        except np.linalg.LinAlgError as exc:
            cands = []
            last_reason = f"{last_reason}; reconstruction from the gamma-optimal point failed: {exc}"
        for _res, Om in cands[:2]:
            c = _certify(Om, sp_l, gb2, float("nan"), margin)
            if c is not None and (best is None or (c[0] and not best[0]) or (c[0] == best[0] and c[1] < best[1])):
                best = c
            if best[0] if best is not None else False:
                break
        if best is not None and best[0]:
            break
    if not (best is not None and best[0]) and direct:
        # last resort: a strictly feasible gamma-level point, the gamma minimisation re-solved with
        # a larger strictness margin (relative to gamma); gamma_opt stays the optimum found above,
        # so the delivered bound shows the price
        for m2 in (1e-6, 1e-4):
            info3, g3, R3, S3, _g = _solve_gamma(sp_g, solver=solver, beta=b, eps=m2 * max(g_opt, 1.0), options=opts_g)
            nsolve += 1
            if g3 is None:
                continue
            T3, sig3 = _balancing_transform(R3, S3)
            if T3 is None:
                continue
            g0 = g3 if g3 > 1e3 * gamma_floor and g3 > 0 else 1.0
            spb = _normalize_gamma(_transform(sp_g, T3), g0)
            c = _direct(spb, sp_g, sig3, g3, g0, g3 * (1.0 + backoff) + gamma_floor, g3 * (1.0 + 2.0 * backoff) + gamma_floor,
                        conditioned=False)
            if c is not None and (best is None or (c[0] and not best[0]) or (c[0] == best[0] and c[1] < best[1])):
                best = c
            if best is not None and best[0]:
                break
    elapsed = time.perf_counter() - t_start
    if best is None:
        return fail(SolverStatus.CERTIFICATE_FAILED, info, last_reason, g_opt, gamma_b, binfo, theta=theta)
    ok, cl, gamma_b, poles, (Ak, Bk, Ck, Dk), f, theta = best
    K = as_statespace(
        Ak, Bk, Ck, Dk,
        inputs=_names(P, "outputs", nmeas, "y"),
        outputs=_names(P, "inputs", ncon, "u"),
        states=[f"xk{i}" for i in range(Ak.shape[0])],
        name="K",
    )
    if not ok:
        return fail(SolverStatus.CERTIFICATE_FAILED, info, last_reason, g_opt, gamma_b, binfo, rej=K,
                    cl=cl, poles=poles, theta=theta, res=f)
    status = info.status if info.ok else SolverStatus.OPTIMAL_INACCURATE
    msg = f"gamma_opt={g_opt:.6g}, gamma={gamma_b:.6g}, certified ||T_zw||_inf={cl:.6g}, order {Ak.shape[0]}"
    log.info("hinf_lmi: %s (%.2f s)", msg, elapsed)
    return HinfResult(K, g_opt, gamma_b, float(cl), poles, status, info, binfo, elapsed,
                      Ak.shape[0], float(theta), float(f), msg, None, nsolve)


def _certified_norm(A, B, C, D, poles) -> float:
    """``||T_zw||_inf`` of a stable closed loop: the Hamiltonian level-set value, never below
    ``sigma_max`` sampled around its peak and on a grid spanning the pole magnitudes (guards the
    level-set method against ill-conditioned closed loops of near-singular designs)."""
    from ..lti import freqresp_sigma_max

    h = hinf_norm((A, B, C, D))
    val = float(h.value)
    mags = np.abs(poles)
    lo = max(float(np.min(mags[mags > 0])) if np.any(mags > 0) else 1.0, 1e-12)
    hi = max(float(np.max(mags)), lo)
    grid = np.r_[0.0, np.logspace(np.log10(lo) - 2, np.log10(hi) + 1, 120)]
    pk = float(h.peak_omega) if np.isfinite(h.peak_omega) else 0.0
    if pk > 0:
        grid = np.r_[grid, pk * np.logspace(-0.02, 0.02, 21)]
    sig = freqresp_sigma_max(A, B, C, D, grid)
    return max(val, float(np.max(sig)))


def _parts_to_ss(parts):
    """(A, B, C, D) of the plant from its partition blocks."""
    A, B1, B2, C1, C2, D11, D12, D21, D22 = parts
    return (A, np.hstack([B1, B2]), np.vstack([C1, C2]), np.block([[D11, D12], [D21, D22]]))


def _names(P, attr, k, prefix):
    labels = getattr(P, "input_labels" if attr == "inputs" else "output_labels", None)
    if labels is not None and len(labels) >= k:
        return list(labels[-k:])
    return [f"{prefix}{i}" for i in range(k)]
