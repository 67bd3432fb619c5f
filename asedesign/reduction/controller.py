"""Controller reduction with a closed-loop certificate.

Plant convention (that of ``control.hinfsyn``): ``P`` maps ``[w; u] -> [z; y]`` with the **last**
``ncon`` inputs the controls ``u`` and the **last** ``nmeas`` outputs the measurements ``y``;
the controller ``K: y -> u`` closes the loop with positive feedback ``u = K y`` (lower LFT
``F_l(P, K) = P11 + P12 K (I - P22 K)^{-1} P21``).

The stable part of ``K`` is reduced (the unstable part kept exactly, so ``K - K_r`` is stable);
the reduced loop is then certified: closed-loop poles (strict left half-plane) and
``||F_l(P, K_r)||_inf`` against ``||F_l(P, K)||_inf`` by :func:`asedesign.lti.hinf_norm`.

``weighted=True`` uses a closed-loop (stability-oriented) frequency weight (Enns 1984): with
``K_r = K - Delta`` the loop stays stable if ``||Delta W||_inf < 1`` (small gain), where
``W = (I - P22 K)^{-1} P22`` is the closed-loop map from a disturbance added to ``u`` to ``y``.
The controllability Gramian of ``K_s`` is replaced by the ``(1,1)`` block of the controllability
Gramian of the series connection ``K_s W`` (input-weighted), the observability Gramian stays
unweighted, and the pair is balanced and truncated.
"""
from __future__ import annotations

import logging
import numbers
from dataclasses import dataclass

import numpy as np

from .._arrays import readonly, set_array
from ..errors import InputError
from ..lti import as_statespace, hinf_norm
from .balanced import reduce_stable_bt
from .decompose import stable_unstable_decomposition
from .gramians import gramian_factors_arrays, lyapunov_factor, system_arrays
from .hankel import hankel_stable_part
from .result import ReductionResult, assemble, check_order

__all__ = ["ControllerReduction", "controller_order_scan", "lower_lft", "reduce_controller", "reduction_error"]

log = logging.getLogger(__name__)

METHODS = ("sqrt", "bfsqrt", "hankel")


def _check_int(name, v, lo, hi):
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        raise InputError(name, v, "must be an integer")
    if not lo <= int(v) <= hi:
        raise InputError(name, v, f"must be in [{lo}, {hi}]")
    return int(v)


def lower_lft(P, K, *, nmeas: int, ncon: int):
    """Closed loop ``F_l(P, K)`` (``w -> z``) with ``u = K y`` (positive feedback, as ``control.hinfsyn``).

    Parameters
    ----------
    P : control.StateSpace or (A, B, C, D)
        Generalized plant ``[w; u] -> [z; y]``; last ``ncon`` inputs are controls, last
        ``nmeas`` outputs are measurements.
    K : control.StateSpace or (A, B, C, D)
        Controller ``y -> u`` (``ncon`` outputs, ``nmeas`` inputs).

    Returns
    -------
    control.StateSpace
        States ``[x_P; x_K]``.

    Raises
    ------
    InputError
        Inconsistent sizes, or ``I - D22 D_K`` singular (ill-posed loop).
    """
    A, B, C, D = system_arrays(P, "P")
    Ak, Bk, Ck, Dk = system_arrays(K, "K")
    ny_tot, nu_tot = D.shape
    nmeas = _check_int("nmeas", nmeas, 1, ny_tot)
    ncon = _check_int("ncon", ncon, 1, nu_tot)
    if Dk.shape != (ncon, nmeas):
        raise InputError("K", f"{Dk.shape[0]} outputs x {Dk.shape[1]} inputs",
                         f"must have ncon = {ncon} outputs and nmeas = {nmeas} inputs")
    nw, nz = nu_tot - ncon, ny_tot - nmeas
    Acl, Bcl, Ccl, Dcl = lower_lft_arrays((A, B, C, D), (Ak, Bk, Ck, Dk), nmeas=nmeas, ncon=ncon)
    kw = {}
    lab_in, lab_out = getattr(P, "input_labels", None), getattr(P, "output_labels", None)
    if lab_in is not None and lab_out is not None:
        kw = {"inputs": list(lab_in)[:nw], "outputs": list(lab_out)[:nz]}
    return as_statespace(Acl, Bcl, Ccl, Dcl, **kw)


def lower_lft_arrays(P, K, *, nmeas: int, ncon: int):
    """``(A, B, C, D)`` of ``F_l(P, K)`` from float arrays ``P = (A, B, C, D)``, ``K = (Ak, Bk, Ck, Dk)``
    of consistent sizes (not re-checked: for hot loops whose inputs are validated once, e.g. the LMI
    certificates); :func:`lower_lft` is this arithmetic behind its input checks.

    Raises
    ------
    InputError
        ``I - D22 D_K`` singular (ill-posed loop).
    """
    A, B, C, D = P
    Ak, Bk, Ck, Dk = K
    nw, nz = D.shape[1] - ncon, D.shape[0] - nmeas
    B1, B2 = B[:, :nw], B[:, nw:]
    C1, C2 = C[:nz], C[nz:]
    D11, D12, D21, D22 = D[:nz, :nw], D[:nz, nw:], D[nz:, :nw], D[nz:, nw:]
    R = np.eye(nmeas) - D22 @ Dk
    if np.linalg.cond(R) > 1e12:
        raise InputError("K", "D_K", "closed loop is not well-posed: I - D22 D_K is singular")
    Ri = np.linalg.inv(R)
    S = np.eye(ncon) + Dk @ Ri @ D22
    DkRi = Dk @ Ri
    Acl = np.block([
        [A + B2 @ DkRi @ C2, B2 @ S @ Ck],
        [Bk @ Ri @ C2, Ak + Bk @ Ri @ D22 @ Ck],
    ])
    Bcl = np.vstack([B1 + B2 @ DkRi @ D21, Bk @ Ri @ D21])
    Ccl = np.hstack([C1 + D12 @ DkRi @ C2, D12 @ S @ Ck])
    return Acl, Bcl, Ccl, D11 + D12 @ DkRi @ D21


def _input_weight(P, K, nmeas, ncon):
    """``W = (I - P22 K)^{-1} P22`` (disturbance on ``u`` to ``y``) as arrays."""
    A, B, C, D = system_arrays(P, "P")
    nw, nz = D.shape[1] - ncon, D.shape[0] - nmeas
    B2, C2, D22 = B[:, nw:], C[nz:], D[nz:, nw:]
    Pw = (A, np.hstack([B2, B2]), np.vstack([C2, C2]), np.block([[D22, D22], [D22, D22]]))
    W = lower_lft(Pw, K, nmeas=nmeas, ncon=ncon)
    return system_arrays(W)


@dataclass(frozen=True, eq=False)
class ControllerReduction:
    """A reduced controller and its closed-loop certificate.

    Attributes
    ----------
    controller : control.StateSpace
        Reduced controller ``K_r`` (signal names of ``K``).
    reduction : ReductionResult
        The reduction of ``K`` (``hsv`` are the weighted ones when ``weighted``).
    order : int
        State dimension of ``K_r``.
    closed_loop_stable : bool
        All poles of ``F_l(P, K_r)`` strictly in the left half-plane.
    closed_loop_poles : ndarray (complex)
        Poles of the reduced loop [rad/s].
    max_real_pole : float
        Largest real part of those poles [1/s] (< 0 when stable).
    hinf_full, hinf_reduced : float
        ``||F_l(P, K)||_inf`` and ``||F_l(P, K_r)||_inf`` (``inf`` if unstable).
    hinf_growth : float
        ``hinf_reduced / hinf_full`` [-].
    controller_error : float
        ``||K - K_r||_inf`` (stable: unstable parts are identical).
    weighted : bool
        Closed-loop frequency-weighted reduction used.
    """

    controller: object
    reduction: ReductionResult
    order: int
    closed_loop_stable: bool
    closed_loop_poles: np.ndarray
    max_real_pole: float
    hinf_full: float
    hinf_reduced: float
    hinf_growth: float
    controller_error: float
    weighted: bool

    def __post_init__(self):
        set_array(self, "closed_loop_poles", readonly(self.closed_loop_poles, name="closed_loop_poles",
                                                      shape=(None,), dtype=complex))


def _stable_diff_hinf(a, b) -> float:
    A1, B1, C1, D1 = a
    A2, B2, C2, D2 = b
    n1, n2 = A1.shape[0], A2.shape[0]
    A = np.zeros((n1 + n2, n1 + n2))
    A[:n1, :n1], A[n1:, n1:] = A1, A2
    return hinf_norm((A, np.vstack([B1, B2]), np.hstack([C1, -C2]), D1 - D2)).value


def reduction_error(sys, result: ReductionResult) -> float:
    """``||G - G_r||_inf`` for a reduction ``result`` of ``sys`` (also when ``G`` is unstable).

    The unstable parts are identical, so the error is that of the stable parts: the stable
    part of ``G`` (:func:`stable_unstable_decomposition`) against the first
    ``order - n_unstable`` states of ``result.sys``.
    """
    dec = stable_unstable_decomposition(system_arrays(sys))
    if dec.n_unstable != result.n_unstable:
        raise InputError("result", result.method, f"does not belong to sys (n_unstable {result.n_unstable} != {dec.n_unstable})")
    Ar, Br, Cr, Dr = system_arrays(result.sys, "result.sys")
    rs = result.order - result.n_unstable
    return _stable_diff_hinf(dec.stable, (Ar[:rs, :rs], Br[:rs], Cr[:, :rs], Dr))


def reduce_controller(
    K,
    P,
    order: int,
    *,
    nmeas: int,
    ncon: int,
    method: str = "sqrt",
    weighted: bool = False,
    dc_match: bool = False,
    hinf_full: float | None = None,
) -> ControllerReduction:
    """Reduce a controller to ``order`` states and certify the closed loop with ``P``.

    Parameters
    ----------
    K : control.StateSpace or (A, B, C, D)
        Full-order controller ``y -> u`` (may be unstable: its unstable part is kept).
    P : control.StateSpace or (A, B, C, D)
        Generalized plant ``[w; u] -> [z; y]`` (``control.hinfsyn`` convention).
    order : int
        Target order, ``n_unstable(K) <= order < n_K``.
    nmeas, ncon : int
        Number of measurements (last outputs of ``P``) and controls (last inputs of ``P``).
    method : {"sqrt", "bfsqrt", "hankel"}
        Balanced truncation (square-root / balancing-free) or optimal Hankel-norm approximation.
    weighted : bool
        Closed-loop frequency-weighted (Enns, input weight ``(I - P22 K)^{-1} P22``) balanced
        truncation; requires ``method != "hankel"``.
    dc_match : bool
        Singular perturbation instead of truncation (balanced methods only).
    hinf_full : float, optional
        ``||F_l(P, K)||_inf`` if already known (saves one norm computation in order scans).

    Returns
    -------
    ControllerReduction

    Raises
    ------
    InputError
        Bad sizes/options/order, ill-posed loop, or a full-order ``K`` that does not stabilise ``P``.
    """
    if method not in METHODS:
        raise InputError("method", method, f"must be one of {METHODS}")
    if method == "hankel" and (weighted or dc_match):
        raise InputError("method", method, "weighted/dc_match reduction is available for balanced methods only")
    Ka = system_arrays(K, "K")
    cl_full = lower_lft(P, Ka, nmeas=nmeas, ncon=ncon)  # validates sizes
    dec = stable_unstable_decomposition(Ka)
    order = check_order(order, Ka[0].shape[0], dec.n_unstable)
    rs = order - dec.n_unstable
    As, Bs, Cs, Ds = dec.stable
    if cl_full.nstates and np.max(np.linalg.eigvals(np.asarray(cl_full.A)).real) >= 0:
        raise InputError("K", "full-order controller", "does not stabilise P (closed loop F_l(P, K) is unstable)")
    if hinf_full is None:
        hinf_full = hinf_norm(cl_full).value
    if weighted:
        Aw, Bw, Cw, Dw = _input_weight(P, Ka, nmeas, ncon)
        ns, nw_ = As.shape[0], Aw.shape[0]
        Aa = np.block([[As, Bs @ Cw], [np.zeros((nw_, ns)), Aw]])
        Ba = np.vstack([Bs @ Dw, Bw])
        Lc = lyapunov_factor(Aa, Ba)[:ns]
        f = gramian_factors_arrays(As, Bs, Cs, Lc=Lc)
        red, rr = reduce_stable_bt(As, Bs, Cs, Ds, rs, method, dc_match, f)
        bound, name = float("inf"), method + ("+spa" if dc_match else "") + "+weighted"
        herr = float(f.hsv[rr]) if rr < f.hsv.size else 0.0
    elif method == "hankel":
        f = gramian_factors_arrays(As, Bs, Cs)
        red, rr, bound, herr = hankel_stable_part(As, Bs, Cs, Ds, rs, f)
        name = "hankel"
    else:
        f = gramian_factors_arrays(As, Bs, Cs)
        red, rr = reduce_stable_bt(As, Bs, Cs, Ds, rs, method, dc_match, f)
        bound = 2.0 * float(np.sum(f.hsv[rr:]))
        herr = float(f.hsv[rr]) if rr < f.hsv.size else 0.0
        name = method + ("+spa" if dc_match else "")
    Kr = assemble(red, dec.unstable, K, prefix="xk")
    res = ReductionResult(sys=Kr, hsv=f.hsv, error_bound=bound, order=rr + dec.n_unstable,
                          n_unstable=dec.n_unstable, method=name, hankel_error=herr)
    cl = lower_lft(P, Kr, nmeas=nmeas, ncon=ncon)
    poles = np.linalg.eigvals(np.asarray(cl.A)) if cl.nstates else np.zeros(0, complex)
    maxre = float(np.max(poles.real)) if poles.size else -np.inf
    stable = bool(maxre < 0.0)
    hinf_red = hinf_norm(cl).value if stable else float("inf")
    kerr = _stable_diff_hinf(dec.stable, red)
    growth = hinf_red / hinf_full if hinf_full > 0 else float("inf")
    log.info("controller %d -> %d states (%s): loop stable=%s, ||Tzw|| %.4g -> %.4g",
             Ka[0].shape[0], res.order, name, stable, hinf_full, hinf_red)
    return ControllerReduction(
        controller=Kr, reduction=res, order=res.order, closed_loop_stable=stable,
        closed_loop_poles=poles, max_real_pole=maxre, hinf_full=float(hinf_full),
        hinf_reduced=float(hinf_red), hinf_growth=float(growth), controller_error=float(kerr),
        weighted=bool(weighted),
    )


def controller_order_scan(K, P, *, nmeas: int, ncon: int, orders=None, **options) -> tuple[ControllerReduction, ...]:
    """:func:`reduce_controller` for several orders (default: all admissible, ascending).

    The lowest stabilising order is ``min(r.order for r in scan if r.closed_loop_stable)``.
    """
    Ka = system_arrays(K, "K")
    dec = stable_unstable_decomposition(Ka)
    n = Ka[0].shape[0]
    if orders is None:
        orders = range(dec.n_unstable, n)
    hfull = hinf_norm(lower_lft(P, Ka, nmeas=nmeas, ncon=ncon)).value
    return tuple(reduce_controller(K, P, int(r), nmeas=nmeas, ncon=ncon, hinf_full=hfull, **options)
                 for r in orders)

