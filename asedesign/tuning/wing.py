"""Delay-aware tuning of a wing's fixed-order flutter-suppression controller (issue 10).

Requirements checked (and enforced) here, for a controller ``K`` and plants ``P(V)``:

(a) the exact delayed loop (eq. 47) is stable at ``tau = tau_d`` at every check speed;
(b) at each margin speed ``V`` the loop is stable on the whole delay interval
    ``[0, tau_req(V)]`` (first critical delay ``tau_c(V) >= tau_req(V)``, e.g. 1.5x that of
    the Hankel-reduced controller);
(c) the exact-delay peak gain at ``(V_d, tau_d)`` is minimised (and compared to a bound).

Scenarios are active constraints of :func:`asedesign.tuning.barrier.tune_barrier`; an
outer **cutting-plane loop** checks the cheap, inactive ones after each round and adds the
violated ones: ``(V, tau_d)`` for a check speed with a root ``Re lambda >= 0``, and
``(V, tau)`` at the first crossing delay (or ``tau = 0``) for a margin speed whose critical
delay (:func:`asedesign.delay.critical_delays`, the crossing method -- independent of the
optimiser's collocation roots) is too small. The sampled delays ``0, tau_d, 1.02 tau_req``
are active from the start.
"""
from __future__ import annotations

import logging
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .barrier import tune_barrier
from .delayed import delayed_hinf
from .epigraph import tune_epigraph
from .fixed_order import ModalParametrization, closed_loop
from .spectral import Scenario
from .tune import TuningResult

__all__ = ["WingCheck", "WingTuning", "WingVerification", "check_controller", "tune_wing", "verify_wing_controller"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class WingCheck:
    """Requirements (a)-(c) of a controller, computed without the optimiser.

    Attributes
    ----------
    abscissa_tau_d : dict
        ``{V: Re lambda_max}`` of the loop at ``tau_d`` (:func:`asedesign.delay.rightmost_roots`,
        automatic ``N``, Newton-polished) [1/s].
    critical_delay_s : dict
        ``{V: tau_c}`` at the margin speeds (:func:`asedesign.delay.critical_delays`) [s].
    required_s : dict
        ``{V: tau_req}`` [s].
    hinf : float
        Exact-delay peak gain at ``(V_d, tau_d)`` on a 3000-point grid plus refinement.
    """

    abscissa_tau_d: dict
    critical_delay_s: dict
    required_s: dict
    hinf: float

    @property
    def stable(self) -> bool:
        """(a) holds."""
        return bool(all(a < 0 for a in self.abscissa_tau_d.values()))

    @property
    def margins_ok(self) -> bool:
        """(b) holds."""
        return bool(all(tc >= self.required_s[V] for V, tc in self.critical_delay_s.items()))


@dataclass(frozen=True, eq=False)
class WingTuning:
    """Outcome of :func:`tune_wing`.

    Attributes
    ----------
    parametrization : ModalParametrization
    p : numpy.ndarray
        Tuned parameters.
    controller : tuple
        ``(Ac, Bc, Cc, Dc)``.
    result : TuningResult
        Last round of :func:`~asedesign.tuning.barrier.tune_barrier`.
    rounds : tuple of dict
        Per round: ``status``, ``peak`` (peak gain), ``n_scenarios``, ``added`` (names of the
        scenarios added after it), ``solve_s``.
    scenarios : tuple of str
        Names of the active scenarios at the end.
    check : WingCheck
        Requirements of the final controller.
    start_check : WingCheck
        Requirements of the starting controller.
    solve_s : float
        Total wall time [s].
    """

    parametrization: ModalParametrization
    p: np.ndarray
    controller: tuple
    result: TuningResult
    rounds: tuple
    scenarios: tuple
    check: WingCheck
    start_check: WingCheck
    solve_s: float


def check_controller(plants: Mapping, controller, *, tau_d: float, design_speed: float, required: Mapping,
                     n_grid: int = 3000) -> WingCheck:
    """Requirements (a)-(c) of ``controller = (Ac, Bc, Cc, Dc)`` on ``plants = {V: DelayedPlant}``."""
    from ..delay import critical_delays, rightmost_roots

    ab = {}
    for V in sorted(plants):
        cl = closed_loop(plants[V], *controller, tau_d)
        ab[float(V)] = float(rightmost_roots(list(cl.A), list(cl.tau), count=4).spectral_abscissa)
    tc = {}
    for V in sorted(required):
        cl = closed_loop(plants[V], *controller, tau_d)
        tmax = max(0.2, 3 * float(required[V]))
        cd = critical_delays(cl.A[0], cl.A[1], tau_max=tmax)
        tc[float(V)] = float(cd.delay_margin)
    cl = closed_loop(plants[design_speed], *controller, tau_d)
    h = delayed_hinf(cl, n_grid=n_grid).value if ab[float(design_speed)] < 0 else np.inf
    return WingCheck(ab, tc, {float(V): float(t) for V, t in required.items()}, float(h))


def tune_wing(
    plants: Mapping,
    controller,
    *,
    design_speed: float,
    tau_d: float,
    required: Mapping,
    delta: float = 0.02,
    delta_margin: float = 0.005,
    tau_factor: float = 1.02,
    max_rounds: int = 3,
    mu: Sequence[float] = (1e-3, 1e-4),
    max_iter: int = 60,
    penalty_iter: int = 60,
    time_limit: float | None = None,
    feedthrough: bool = False,
    full_interval: bool = True,
    penalty_minimise: bool = False,
    method: str = "barrier",
    epigraph_iter: int = 300,
    margin_factors: Sequence[float] | None = None,
    epigraph_margins: bool = True,
    margin_model: str = "interval",
    interval_grid: int = 21,
) -> WingTuning:
    """Tune a fixed-order controller for requirements (a)-(c) (see the module docstring).

    Parameters
    ----------
    plants : mapping
        ``{V [m/s]: DelayedPlant}`` -- every check speed of (a) (the design and margin speeds
        included).
    controller : tuple
        Start ``(Ac, Bc, Cc)`` or ``(Ac, Bc, Cc, Dc)`` with ``Dc = 0`` (e.g. the reduced H-infinity controller).
    design_speed : float
        ``V_d`` [m/s] (performance scenario at ``tau_d``).
    tau_d : float
        Design delay [s].
    required : mapping
        ``{V: tau_req}`` [s]: stability on ``[0, tau_req]`` at the margin speeds.
    delta : float
        Decay rate required at ``(V, tau_d)`` and ``(V, 0)`` [1/s].
    delta_margin : float
        Decay rate required at the margin delays ``tau_factor tau_req`` and at added cuts [1/s].
    tau_factor : float
        Margin delays sampled at ``tau_factor tau_req`` (slightly beyond the requirement).
    max_rounds : int
        Cutting-plane rounds.
    mu, max_iter, penalty_iter
        See :func:`~asedesign.tuning.barrier.tune_barrier`.
    time_limit : float, optional
        Wall-time budget [s]: the optimiser stops at the first iterate after it; if the check then
        adds cuts, one more feasibility-only round runs (penalty until feasible, one barrier step).
    feedthrough : bool
        Tune a feedthrough ``D_c`` as well (default ``D_c = 0``).
    penalty_minimise : bool
        See :func:`~asedesign.tuning.barrier.tune_barrier`.
    method : {"barrier", "barrier+epigraph", "epigraph"}
        Optimiser of each round: the penalty/log-barrier BFGS (default); the same followed by the
        epigraph SQP of :func:`~asedesign.tuning.epigraph.tune_epigraph` from its result (kept if
        feasible with a lower peak); or the epigraph SQP alone (e.g. from an already tuned controller).
    epigraph_iter : int
        Outer iterations of the epigraph SQP per round.
    margin_factors : sequence of float, optional
        Margin delays sampled as scenarios at ``factor x tau_req`` (default ``(tau_factor,)``; with
        ``method="epigraph"`` none: that method constrains (b) directly, see ``margin_model``).
    epigraph_margins : bool
        Give the epigraph SQP requirement (b) as constraints (see ``margin_model``); ``False``:
        only the sampled delays.
    margin_model : {"interval", "critical_delay"}
        How the epigraph SQP sees (b): ``"interval"`` (default) as
        ``max_{tau <= tau_req} Re lambda <= -delta_margin``, one smooth row per local maximum over
        the delay (``interval_max`` of :func:`~asedesign.tuning.epigraph.tune_epigraph`);
        ``"critical_delay"`` as ``tau_c(V) >= tau_req(V)`` (``margin_min``; ``tau_c(p)`` jumps where
        a root branch is nearly tangent to the imaginary axis, which stalls the SQP).
    interval_grid : int
        Delay grid points of each interval (``margin_model="interval"``).
    full_interval : bool
        Make ``(V, 0)`` and ``(V, tau_d)`` active at the margin speeds from the start (default);
        ``False``: only ``(V, tau_factor tau_req)``, the others enter as cuts when violated.

    Returns
    -------
    WingTuning
    """
    t0 = time.perf_counter()
    if design_speed not in plants:
        raise InputError("design_speed", design_speed, "must be one of the plant speeds")
    for V in required:
        if V not in plants:
            raise InputError("required", V, "every margin speed must be one of the plant speeds")
    if not tau_d > 0:
        raise InputError("tau_d", tau_d, "must be > 0 [s]")
    if margin_model not in ("interval", "critical_delay"):
        raise InputError("margin_model", margin_model, "must be 'interval' or 'critical_delay'")
    if method not in ("barrier", "barrier+epigraph", "epigraph"):
        raise InputError("method", method, "must be 'barrier', 'barrier+epigraph' or 'epigraph'")
    Ac, Bc, Cc = controller[:3]
    Dc = controller[3] if len(controller) > 3 and feedthrough else None
    par, p = ModalParametrization.from_controller(Ac, Bc, Cc, Dc, feedthrough=feedthrough)
    cases: list[tuple[float, float, float, bool]] = []  # (V, tau, delta, performance)

    def add(V, tau, d, perf=False):
        for c in cases:
            if c[0] == V and abs(c[1] - tau) <= 1e-9 + 0.02 * max(tau, c[1]):
                return False
        cases.append((float(V), float(tau), float(d), perf))
        return True

    add(design_speed, tau_d, delta, True)
    if margin_factors is None:  # the epigraph SQP constrains (b) itself (interval_max or margin_min)
        margin_factors = () if method == "epigraph" else (tau_factor,)
    for V, tr in sorted(required.items()):
        for fct in margin_factors:
            add(V, float(fct) * tr, delta_margin)
        if full_interval:
            add(V, tau_d, delta)
            add(V, 0.0, delta)
    start = check_controller(plants, par.matrices(p), tau_d=tau_d, design_speed=design_speed, required=required)
    for V, a in start.abscissa_tau_d.items():
        # active from the start: speeds where the start is unstable at tau_d
        if a >= -delta:
            add(V, tau_d, delta)
    rounds = []
    res = None
    chk = start
    fix_only = False
    for rnd in range(max(1, int(max_rounds))):
        scs = [Scenario(lambda q, P=plants[V], t=tau: closed_loop(P, *par.matrices(q), t),
                        name=f"V={V:g}|tau={tau:.4g}", affine=True, performance=perf) for V, tau, _, perf in cases]
        left = None if time_limit is None else max(0.0, time_limit - (time.perf_counter() - t0))
        # (b) for the epigraph SQP: one scenario per margin speed (its A0, A1)
        bj = ({next(j for j, c in enumerate(cases) if c[0] == float(V)): float(tr) for V, tr in required.items()}
              if epigraph_margins else {})
        ekw = {"margin_min": bj if margin_model == "critical_delay" else None,
               "interval_max": bj if margin_model == "interval" else None,
               "interval_delta": delta_margin, "interval_grid": interval_grid}
        jumps: dict = {}
        deltas = [c[2] for c in cases]
        if method == "epigraph":
            res, ep = tune_epigraph(scs, p, delta=deltas, m=2, max_iter=epigraph_iter, **ekw)
            jumps = ep.margin_jumps
        elif fix_only:  # out of time with new cuts: one feasibility round (penalty until feasible, 1 barrier step)
            res = tune_barrier(scs, p, delta=deltas, m=2, mu=mu[:1], max_iter=1,
                               penalty_iter=penalty_iter, polish=False)
        else:
            res = tune_barrier(scs, p, delta=deltas, m=2, mu=mu, max_iter=max_iter,
                               penalty_iter=penalty_iter, time_limit=left, penalty_minimise=penalty_minimise,
                               polish=False)
        if method == "barrier+epigraph" and res.feasible:
            re_, ep = tune_epigraph(scs, res.p, delta=deltas, m=2, max_iter=epigraph_iter, **ekw)
            jumps = ep.margin_jumps
            if re_.feasible and re_.objective < res.objective:
                res = re_
        if res.feasible:
            p = res.p
        chk = check_controller(plants, par.matrices(p), tau_d=tau_d, design_speed=design_speed, required=required)
        added = []
        for V, a in chk.abscissa_tau_d.items():
            if a >= 0 and add(V, tau_d, delta):
                added.append(f"V={V:g}|tau={tau_d:.4g}")
        for j, tj in jumps.items():  # discontinuities of tau_c met by the epigraph SQP: sample those delays
            V = cases[j][0]
            if 0 < tj < float(required[V]) and add(V, tj, delta_margin):
                added.append(f"V={V:g}|tau={tj:.4g}")
        for V, tc in chk.critical_delay_s.items():
            tr = float(required[V])
            if tc >= tr:
                continue
            tau_cut = 0.0 if tc <= 0 else float(min(tc, tr))
            if add(V, tau_cut, delta_margin) or add(V, 0.5 * (tau_cut + tau_factor * tr), delta_margin):
                added.append(f"V={V:g}|tau={tau_cut:.4g}")
        rounds.append({"status": res.info.status.value, "raw_status": res.info.raw_status, "message": res.info.message,
                       "peak": float(res.objective), "feasible": bool(res.feasible), "n_scenarios": len(scs),
                       "added": added, "solve_s": float(res.solve_s)})
        log.info("tune_wing round %d: %s, peak %.4g, %d scenarios, added %s", rnd, res.info.raw_status,
                 res.objective, len(scs), added)
        if not added or fix_only:
            break
        fix_only = time_limit is not None and time.perf_counter() - t0 > time_limit
    names = tuple(f"V={V:g}|tau={tau:.4g}" for V, tau, _, _ in cases)
    return WingTuning(par, p, par.matrices(p), res, tuple(rounds), names, chk, start, time.perf_counter() - t0)


@dataclass(frozen=True, eq=False)
class WingVerification:
    """Requirements of a controller on the delay module's own wing loop (independent of the optimiser).

    Attributes
    ----------
    abscissa_tau_d : dict
        ``{V: Re lambda_max}`` at ``tau_d`` (:func:`asedesign.delay.rightmost_roots`, automatic
        ``N``, Newton-polished) on :func:`asedesign.delay.wing.wing_delayed_loop` [1/s].
    critical_delay_s : dict
        ``{V: tau_c}`` (:func:`asedesign.delay.wing.wing_critical_delays`, crossing method) [s].
    """

    abscissa_tau_d: dict
    critical_delay_s: dict

    @property
    def stable(self) -> bool:
        return bool(all(a < 0 for a in self.abscissa_tau_d.values()))

    def margins_ok(self, required: Mapping) -> bool:
        return bool(all(self.critical_delay_s[float(V)] >= float(t) for V, t in required.items()))


def verify_wing_controller(system, actuators, controller, *, rho: float, tau_d: float, speeds: Sequence[float],
                           margin_speeds: Sequence[float]) -> WingVerification:
    """(a) and (b) of ``controller`` (a ``control.StateSpace``) on the delay module's loop (eq. 47).

    The loop is rebuilt from the aeroelastic system and the actuators
    (:func:`asedesign.delay.wing.wing_delayed_loop`), not from the tuning's plants.
    """
    from ..delay import rightmost_roots
    from ..delay.wing import wing_critical_delays, wing_delayed_loop

    ab = {}
    for V in speeds:
        loop = wing_delayed_loop(system, actuators, controller, float(V), rho)
        ab[float(V)] = float(rightmost_roots(loop.matrices(), [0.0, tau_d], count=4).spectral_abscissa)
    tc = wing_critical_delays(system, actuators, controller, [float(v) for v in margin_speeds], rho,
                              tau_max=0.2).critical_delay_s
    return WingVerification(ab, {float(V): float(t) for V, t in tc.items()})
