"""Delay requirements on several plants, enforced by cutting-plane rounds of the epigraph SQP (issue 18).

The one driver of the exact-delay engine for every caller -- :func:`~asedesign.tuning.hinfstruct.hinfstruct`
(``method = "epigraph"``) and the wing's :func:`~asedesign.wing.tuning.tune_wing` -- with requirements
stated per plant:

* :class:`LoopRequirement` ``(plant, tau, delta)``: the loop of that plant at the loop delay ``tau`` is
  stable with decay rate ``delta``; a **performance** loop's exact-delay peak gain enters the objective
  (the worst peak over all performance loops is minimised). An **active** loop is a scenario of the SQP
  from the start; a **check** (``active=False``) is evaluated by the delay module's rightmost roots
  (:func:`asedesign.delay.rightmost_roots`, Newton-polished -- not the optimiser's collocation roots) at
  the start, where it becomes a scenario if ``Re lambda >= -delta``, and after every round, where it
  becomes one if the loop is unstable.
* :class:`IntervalRequirement` ``(plant, tau_max)``: stable for every delay in ``[0, tau_max]``, as the
  delay-interval rows of :mod:`asedesign.tuning.interval` on one scenario of that plant, and checked after
  every round by the crossing method (:func:`asedesign.delay.critical_delays`, independent of those rows):
  a first critical delay ``tau_c < tau_max`` adds the scenario at ``tau_c`` (or ``tau = 0`` if the loop is
  unstable without delay), or, if that one is active already, halfway to ``tau_factor x tau_max``, both
  with the decay rate ``EpigraphOptions.interval_delta``.

Each **round** is one :func:`~asedesign.tuning.epigraph.tune_epigraph` run on the active scenarios (from
the last feasible point); the rounds stop when a check adds nothing (a performance loop found unstable
counts as a violation too), after ``max_rounds``, or one round after the time limit is spent.

If a performance loop is unstable at the start, a **stabilisation phase** runs first
(``RequirementOptions.stabilize``): the same SQP with the peak of a loop that is stable at the start (a
performance loop, else a performance plant at ``tau = 0``, else any plant at one of its requirement delays
or at 0) as the objective and every active scenario as root rows, whose penalty in the merit drives the
unstable ones stable. If it does not succeed, the result says so (``stabilized = False``) and no round runs.
"""
from __future__ import annotations

import logging
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..delay.kernel import DDE
from ..errors import InputError
from .epigraph import EpigraphOptions, tune_epigraph
from .fixed_order import DelayedPlant, ModalParametrization, closed_loop
from .result import TuningResult
from .spectral import Scenario

__all__ = ["IntervalRequirement", "LoopRequirement", "RequirementOptions", "RequirementTuning", "case_name",
           "tune_requirements"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LoopRequirement:
    """Stability (and optionally the peak gain) of one plant's loop at one delay.

    Attributes
    ----------
    plant : str
        Key of the plant in the ``plants`` mapping of :func:`tune_requirements`.
    tau : float
        Loop delay [s].
    delta : float
        Required decay rate ``Re lambda <= -delta`` [1/s].
    performance : bool
        The loop's exact-delay peak gain enters the objective (needs ``active``).
    active : bool
        A scenario of the SQP from the start (default); ``False``: a check (module docstring).
    """

    plant: str
    tau: float
    delta: float = 0.0
    performance: bool = False
    active: bool = True

    def __post_init__(self):
        if not isinstance(self.plant, str):
            raise InputError("loops.plant", self.plant, "must be a key (str) of the plants mapping")
        if not (np.isfinite(self.tau) and self.tau >= 0):
            raise InputError("loops.tau", self.tau, "must be finite and >= 0 [s]")
        if not (np.isfinite(self.delta) and self.delta >= 0):
            raise InputError("loops.delta", self.delta, "must be finite and >= 0 [1/s]")
        if self.performance and not self.active:
            raise InputError("loops.active", self.active, "a performance loop must be active")
        object.__setattr__(self, "tau", float(self.tau))
        object.__setattr__(self, "delta", float(self.delta))


@dataclass(frozen=True)
class IntervalRequirement:
    """Stability of one plant's loop for every delay in ``[0, tau_max]``.

    Attributes
    ----------
    plant : str
        Key of the plant in the ``plants`` mapping.
    tau_max : float
        Upper end of the delay interval [s] (the first critical delay must be ``>= tau_max``).
    """

    plant: str
    tau_max: float

    def __post_init__(self):
        if not isinstance(self.plant, str):
            raise InputError("intervals.plant", self.plant, "must be a key (str) of the plants mapping")
        if not (np.isfinite(self.tau_max) and self.tau_max > 0):
            raise InputError("intervals.tau_max", self.tau_max, "must be finite and > 0 [s]")
        object.__setattr__(self, "tau_max", float(self.tau_max))


@dataclass(frozen=True)
class RequirementOptions:
    """Settings of :func:`tune_requirements`.

    Attributes
    ----------
    epigraph : EpigraphOptions
        Settings of each SQP run (``interval_delta``, ``interval_grid``: the delay-interval rows and cuts).
    max_rounds : int
        Cutting-plane rounds.
    tau_factor : float
        Second cut of a short critical delay: halfway to ``tau_factor x tau_max``.
    time_limit : float, optional
        Wall-time budget [s]; once spent, at most one more round runs (the one taking the cuts just added).
    stabilize : bool
        Run the stabilisation phase if a performance loop is unstable at the start; ``False``: refuse
        such a start (``InputError`` naming ``p0``).
    """

    epigraph: EpigraphOptions = field(default_factory=lambda: EpigraphOptions(m=2))
    max_rounds: int = 3
    tau_factor: float = 1.02
    time_limit: float | None = None
    stabilize: bool = True

    def __post_init__(self):
        if not isinstance(self.epigraph, EpigraphOptions):
            raise InputError("epigraph", type(self.epigraph).__name__, "must be EpigraphOptions")
        if isinstance(self.max_rounds, bool) or not isinstance(self.max_rounds, (int, np.integer)) or self.max_rounds < 1:
            raise InputError("max_rounds", self.max_rounds, "must be an integer >= 1")
        if not (np.isfinite(self.tau_factor) and self.tau_factor > 0):
            raise InputError("tau_factor", self.tau_factor, "must be finite and > 0")
        if self.time_limit is not None and not self.time_limit > 0:
            raise InputError("time_limit", self.time_limit, "must be > 0 [s] or None")


@dataclass(frozen=True, eq=False)
class RequirementTuning:
    """Outcome of :func:`tune_requirements`.

    Attributes
    ----------
    p : numpy.ndarray
        Parameters: the last feasible round's point (the start if no round was feasible; the
        stabilisation phase's end point if it failed).
    result : TuningResult
        The last SQP run (its ``p`` is the SQP's own end point, feasible or not).
    rounds : tuple of dict
        Per run: ``status``, ``raw_status``, ``message``, ``peak``, ``feasible``, ``n_scenarios``,
        ``added`` (names of the scenarios the checks added after it), ``solve_s``; the stabilisation
        phase also ``phase = "stabilize"`` and ``stabilized``.
    scenarios : tuple of str
        Names ``"<plant>|tau=<tau>"`` of the active scenarios at the end: those of the last run, then the
        cuts added after it (if the rounds ran out).
    stabilized : bool
        ``False`` if the stabilisation phase ran and left a performance loop unstable.
    abscissa : dict
        ``{name: Re lambda_max}`` [1/s] of the checks and performance loops at ``p`` (the last check).
    critical_delay_s : dict
        ``{plant: tau_c}`` [s] of the interval requirements at ``p`` (the last check).
    solve_s : float
        Wall time [s].
    """

    p: np.ndarray
    result: TuningResult
    rounds: tuple
    scenarios: tuple
    stabilized: bool
    abscissa: dict
    critical_delay_s: dict
    solve_s: float

    def __post_init__(self):
        a = np.array(self.p, dtype=float)
        a.setflags(write=False)
        object.__setattr__(self, "p", a)


def case_name(plant: str, tau: float) -> str:
    """Name of the scenario of ``plant`` at delay ``tau`` [s]."""
    return f"{plant}|tau={tau:.4g}"


class _Cases:
    """Active scenarios ``(plant, tau, delta, performance)``; a delay within 2 % of an active one of the
    same plant is not added twice."""

    def __init__(self, items=()):
        self.items: list[tuple] = list(items)

    def find(self, plant, tau):
        for n, c in enumerate(self.items):
            if c[0] == plant and abs(c[1] - tau) <= 1e-9 + 0.02 * max(tau, c[1]):
                return n
        return None

    def add(self, plant, tau, d, perf=False) -> bool:
        if self.find(plant, tau) is not None:
            return False
        self.items.append((plant, float(tau), float(d), bool(perf)))
        return True

    def scenarios(self, plants, par: ModalParametrization) -> list[Scenario]:
        last: dict = {}  # plant -> (q, its loop at some delay): the scenarios of one plant share the matrices

        def build(q, k, tau):
            key = q.tobytes()
            hit = last.get(k)
            if hit is None or hit[0] != key:
                hit = last[k] = (key, closed_loop(plants[k], *par.matrices(q), tau))
            cl = hit[1]
            if float(cl.tau[1]).hex() == float(tau).hex():
                return cl
            # closed_loop at another delay: the same matrices (eq. 47), delays (0, tau)
            return DDE(cl.A, np.array([0.0, float(tau)]), cl.B, cl.C, cl.D)

        return [Scenario(lambda q, k=k, t=tau: build(np.asarray(q, dtype=float), k, t),
                         name=case_name(k, tau), affine=True, performance=perf) for k, tau, _, perf in self.items]

    def deltas(self) -> list:
        return [c[2] for c in self.items]

    def names(self) -> tuple:
        return tuple(case_name(k, tau) for k, tau, _, _ in self.items)


def _abscissa(P: DelayedPlant, K, tau: float) -> float:
    from ..delay import rightmost_roots

    cl = closed_loop(P, *K, tau)
    return float(rightmost_roots(list(cl.A), list(cl.tau), count=4).spectral_abscissa)


def _critical_delay(P: DelayedPlant, K, tau_max: float) -> float:
    from ..delay import critical_delays

    cl = closed_loop(P, *K, tau_max)
    return float(critical_delays(cl.A[0], cl.A[1], tau_max=max(0.2, 3 * tau_max)).delay_margin)


def _checked(plants, par, loops, intervals):
    """Check the arguments of :func:`tune_requirements`; the loops and intervals as tuples."""
    if not isinstance(plants, Mapping) or not plants:
        raise InputError("plants", type(plants).__name__, "must be a non-empty mapping {name: DelayedPlant}")
    for k, P in plants.items():
        if not isinstance(P, DelayedPlant):
            raise InputError(f"plants[{k!r}]", type(P).__name__, "must be a DelayedPlant")
        if P.noutputs != par.ny or P.ninputs != par.nu:
            raise InputError(f"plants[{k!r}]", (P.noutputs, P.ninputs), f"must have ny={par.ny}, nu={par.nu}")
    loops, intervals = tuple(loops), tuple(intervals)
    for nm, reqs, cls in (("loops", loops, LoopRequirement), ("intervals", intervals, IntervalRequirement)):
        for i, r in enumerate(reqs):
            if not isinstance(r, cls):
                raise InputError(f"{nm}[{i}]", type(r).__name__, f"must be a {cls.__name__}")
            if r.plant not in plants:
                raise InputError(f"{nm}[{i}].plant", r.plant, "must be a key of the plants mapping")
    if not any(lp.performance for lp in loops):
        raise InputError("loops", len(loops), "need at least one performance loop for the peak objective")
    if len({r.plant for r in intervals}) != len(intervals):
        raise InputError("intervals", [r.plant for r in intervals], "one interval requirement per plant")
    return loops, intervals


def _stabilization(cases: _Cases, plants, loops, K):
    """``None`` if every performance loop is stable at ``K``; else the scenarios of the stabilisation
    phase (every active scenario a root row, a loop stable at ``K`` the objective) and that loop's name."""
    perf = [(c[0], c[1]) for c in cases.items if c[3]]
    ab = {kt: _abscissa(plants[kt[0]], K, kt[1]) for kt in perf}
    if all(a < 0 for a in ab.values()):
        return None
    candidates = [kt for kt in perf if ab[kt] < 0] + [(k, 0.0) for k, _ in perf]
    candidates += [(k, t) for k in plants for t in dict.fromkeys([lp.tau for lp in loops if lp.plant == k] + [0.0])]
    for key, tau in candidates:
        if (key, tau) in ab and ab[(key, tau)] >= 0:
            continue
        if _abscissa(plants[key], K, tau) < 0:
            break
    else:
        raise InputError("p0", "unstable", "the start must give a stable loop for at least one plant "
                         "(at one of its requirement delays or tau = 0) to begin the stabilisation phase")
    st = _Cases((k, t, d, False) for k, t, d, _ in cases.items)
    n = st.find(key, tau)
    if n is None:
        st.items.append((key, tau, 0.0, True))
    else:
        st.items[n] = st.items[n][:3] + (True,)
    return st, case_name(key, tau)


def _check(plants, K, loops, intervals):
    """Rightmost roots of the checks and performance loops, critical delays of the intervals at ``K``."""
    ab = {}
    for lp in loops:
        if not lp.active or lp.performance:
            nm = case_name(lp.plant, lp.tau)
            if nm not in ab:
                ab[nm] = _abscissa(plants[lp.plant], K, lp.tau)
    tc = {r.plant: _critical_delay(plants[r.plant], K, r.tau_max) for r in intervals}
    return ab, tc


def _cuts(cases: _Cases, ab, tc, loops, intervals, o: RequirementOptions) -> list[str]:
    """Violated checks become scenarios; names of the added ones (and of unstable performance loops)."""
    added = []
    for lp in loops:
        nm = case_name(lp.plant, lp.tau)
        if not lp.active and ab[nm] >= 0 and cases.add(lp.plant, lp.tau, lp.delta):
            added.append(nm)
    d = o.epigraph.interval_delta
    for r in intervals:
        t = tc[r.plant]
        if t >= r.tau_max:
            continue
        tau_cut = 0.0 if t <= 0 else float(min(t, r.tau_max))
        if cases.add(r.plant, tau_cut, d) or cases.add(r.plant, 0.5 * (tau_cut + o.tau_factor * r.tau_max), d):
            added.append(case_name(r.plant, tau_cut))
    for lp in loops:
        nm = case_name(lp.plant, lp.tau)
        if lp.performance and ab[nm] >= 0 and nm not in added:
            added.append(nm)
    return added


def _round_record(res: TuningResult, n_scenarios: int, added: list, message: str | None = None) -> dict:
    return {"status": res.info.status.value, "raw_status": res.info.raw_status,
            "message": res.info.message if message is None else message, "peak": float(res.objective),
            "feasible": bool(res.feasible), "n_scenarios": int(n_scenarios), "added": list(added),
            "solve_s": float(res.solve_s)}


def tune_requirements(plants: Mapping, parametrization: ModalParametrization, p0, *,
                      loops: Sequence[LoopRequirement], intervals: Sequence[IntervalRequirement] = (),
                      options: RequirementOptions | None = None) -> RequirementTuning:
    """Minimise the worst exact-delay peak of the performance loops under the loop and interval
    requirements, by cutting-plane rounds of the epigraph SQP (see the module docstring).

    Parameters
    ----------
    plants : mapping
        ``{name (str): DelayedPlant}``, all with the controller's signals.
    parametrization : ModalParametrization
        The controller parametrisation (:meth:`ModalParametrization.from_controller`).
    p0 : array_like
        Start parameters (the performance loops need not be stable: stabilisation phase).
    loops : sequence of LoopRequirement
        At least one performance loop.
    intervals : sequence of IntervalRequirement, optional
        At most one per plant.
    options : RequirementOptions, optional

    Returns
    -------
    RequirementTuning

    Raises
    ------
    InputError
        Bad plants, requirements or options; ``p0`` if a performance loop is unstable at the start and
        ``stabilize`` is off, or no loop is stable at the start to anchor the stabilisation phase.
    """
    t0 = time.perf_counter()
    o = options or RequirementOptions()
    par = parametrization
    loops, intervals = _checked(plants, par, loops, intervals)
    p = np.array(p0, dtype=float).ravel()
    if p.size != par.n_params:
        raise InputError("p0", p.size, f"must hold the parametrisation's {par.n_params} parameters")
    cases = _Cases()
    for lp in loops:
        if lp.active:
            cases.add(lp.plant, lp.tau, lp.delta, lp.performance)
    start_ab, _ = _check(plants, par.matrices(p), [lp for lp in loops if not lp.active], ())
    for lp in loops:  # checks the start violates (with the decay rate) are active from the start
        if not lp.active and start_ab[case_name(lp.plant, lp.tau)] >= -lp.delta:
            cases.add(lp.plant, lp.tau, lp.delta)
    for r in intervals:  # the interval rows need a scenario of the plant
        if not any(c[0] == r.plant for c in cases.items):
            cases.add(r.plant, 0.0, o.epigraph.interval_delta)
    rounds, res, stab_ok = [], None, True
    stab = _stabilization(cases, plants, loops, par.matrices(p))
    if stab is not None:
        if not o.stabilize:
            raise InputError("p0", "unstable performance loop", "the start must stabilise every performance loop "
                             "(or set stabilize=True)")
        sc, anchor = stab
        res, _ = tune_epigraph(sc.scenarios(plants, par), p, delta=sc.deltas(), options=o.epigraph)
        p = res.p
        stab_ok = all(_abscissa(plants[k], par.matrices(p), t) < 0 for k, t, _, perf in cases.items if perf)
        rounds.append({**_round_record(res, len(sc.items), [], f"stabilisation phase (objective {anchor}): "
                                       f"{res.info.message}"), "phase": "stabilize", "stabilized": stab_ok})
        log.info("stabilisation phase (objective %s): %s, performance loops stable: %s", anchor,
                 res.info.raw_status, stab_ok)
        if not stab_ok:
            ab, tc = _check(plants, par.matrices(p), loops, intervals)
            return RequirementTuning(p, res, tuple(rounds), sc.names(), False, ab, tc, time.perf_counter() - t0)
    last = False
    for rnd in range(int(o.max_rounds)):
        scs = cases.scenarios(plants, par)
        # the delay-interval rows sit on the first scenario of each plant (its A0, A1)
        bj = {next(j for j, c in enumerate(cases.items) if c[0] == r.plant): r.tau_max for r in intervals}
        res, _ = tune_epigraph(scs, p, delta=cases.deltas(), interval_max=bj, options=o.epigraph)
        if res.feasible:
            p = res.p
        ab, tc = _check(plants, par.matrices(p), loops, intervals)
        added = _cuts(cases, ab, tc, loops, intervals, o)
        rounds.append(_round_record(res, len(scs), added))
        log.info("requirements round %d: %s, peak %.4g, %d scenarios, added %s", rnd, res.info.raw_status,
                 res.objective, len(scs), added)
        if not added or last:
            break
        last = o.time_limit is not None and time.perf_counter() - t0 > o.time_limit
    return RequirementTuning(p, res, tuple(rounds), cases.names(), True, ab, tc, time.perf_counter() - t0)
