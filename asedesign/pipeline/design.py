"""The whole design chain of the paper in one call (issue: pipeline).

``run_design(problem, out_dir=...)`` runs, in order: structural modes, GAFs (cached), RFA
(cached), the state-space plant and its open-loop flutter (root locus) next to the p-k flutter,
and then every later stage that is available (H-infinity synthesis, reduction, delay margins,
fixed-order tuning). It writes ``summary.json`` (every headline number with units and solver
statuses), the models as ``.npz``, the figures and ``report.md`` -- all of them together, through
a staging folder (:mod:`asedesign.pipeline.results`): a run that fails or is killed leaves the
previous results as they were. A run that stops early (``stop_after``) merges its sections into
an existing ``summary.json`` of the same problem inputs instead of replacing it.

The stages are the pure functions of :mod:`asedesign.pipeline.stages`; this module adds the
cache, the files, the summary and the progress display.

Caching: the GAFs depend on the planform, beam, surfaces, aero settings and Mach number only;
the RFA on the GAFs and the RFA settings. Their cache keys are hashes of exactly those inputs,
so changing a weight or a design speed reuses both. Synthesis, reduction and delay are cached
under a key of the RFA key, every numerical problem input but the tuning-only settings, and the
source code they run (:func:`control_cache_key`); the tuning under :func:`tuning_cache_key`. So
a rerun with unchanged inputs takes every expensive stage from the cache, and a changed weight
reruns synthesis onward (docs/pipeline.md). A cache entry is digest-checked on loading, and a
cached controller is re-certified on the rebuilt plant before anything is reported about it; an
entry that fails either is recomputed and rewritten.
"""
from __future__ import annotations

import dataclasses
import functools
import io
import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..errors import InputError
from . import stages as st_
from .cache import READ_ERRORS, Cache, input_hash, npz_bytes
from .report import PAPER_VALUES, render_report
from .results import ResultsFolder, open_results

__all__ = ["StageRecord", "DesignRun", "run_design", "PAPER_VALUES", "STAGES", "gaf_cache_key",
           "control_cache_key", "tuning_cache_key", "inputs_key"]

log = logging.getLogger(__name__)

#: Cache format versions: bump when a stage's numerical method changes.
GAF_VERSION = "gaf-1"
RFA_VERSION = "rfa-1"
TUNING_VERSION = "tuning-1"
CONTROL_VERSION = "control-1"

STAGES = ("structure", "gaf", "rfa", "plant", "flutter", "synthesis", "reduction", "delay", "tuning")

#: Every file the design writes, in report order (a replaced results folder loses the stale ones).
OUTPUT_FILES = ("modes.npz", "modes.png", "gaf.npz", "cp_maps.png", "rfa.npz", "rfa_fit.png", "root_locus.png",
                "vg.png", "controller_full.npz", "generalized_plant.npz", "controller_reduced.npz", "hsv.png",
                "rightmost_roots.png", "time_histories.png", "controller_tuned.npz", "tuning_comparison.npz",
                "tuning_before_after.png", "summary.json", "report.md")


@dataclass
class StageRecord:
    """Timing and cache outcome of one stage."""

    name: str
    seconds: float
    cached: bool = False
    status: str = "ok"
    note: str = ""


@dataclass
class DesignRun:
    """Everything a design run produced (in memory); ``summary`` is what ``summary.json`` holds
    (including sections kept from an earlier run when merged), ``stages`` the stages of this run."""

    problem: Any
    out_dir: Path
    stages: list = field(default_factory=list)
    summary: dict = field(default_factory=dict)
    objects: dict = field(default_factory=dict)
    files: list = field(default_factory=list)
    folder: ResultsFolder | None = field(default=None, repr=False)


@dataclass(frozen=True)
class _Ctx:
    """What every stage of one run reads (never changed during the run)."""

    problem: Any
    design: Any
    cache: Cache
    progress: Callable[[str], None]
    figures: bool
    total: int
    last: int


def _save_figure(run: DesignRun, name: str, fig) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    run.files.append(str(run.folder.write_bytes(name, buf.getvalue())))


def _save_npz(run: DesignRun, name: str, **arrays) -> None:
    run.files.append(str(run.folder.write_bytes(name, npz_bytes(arrays))))


def _named(rec, system):
    """The controller record ``rec`` with the physical signal names of the wing ``system``: the
    accelerometers ``acc_node<n>`` [m/s^2] in, the actuator commands ``beta_ac_EI``, ``beta_ac_EO``
    [rad] out (the names of :meth:`asedesign.Wing.plant` and of :func:`asedesign.controllers.load_controller`)."""
    from ..controllers import COMMANDS

    return dataclasses.replace(rec, inputs=tuple(map(str, system.data.accel_names)), outputs=tuple(COMMANDS))


def _plant_arrays(gp) -> dict:
    """``A, B, C, D``, the signal names (``inputs``, ``outputs``, ``states``) and the partition
    (``nmeas``, ``ncon``) of the generalized plant, for ``generalized_plant.npz``."""
    sy = gp.sys
    return {"A": sy.A, "B": sy.B, "C": sy.C, "D": sy.D, "inputs": np.asarray(list(sy.input_labels), dtype=str),
            "outputs": np.asarray(list(sy.output_labels), dtype=str), "states": np.asarray(list(sy.state_labels), dtype=str),
            "nmeas": np.asarray(gp.nmeas), "ncon": np.asarray(gp.ncon)}


#: Seconds between two "still running" lines of a long stage (issue 21: a line at least every 10 s).
HEARTBEAT_S = 5.0  # leaves room for a ~3 s native call (sb10ad) within the 10 s


class _stage:
    """Context manager timing one stage and reporting its start and end to ``progress``; while the
    stage runs, a daemon thread reports ``... still running, <t> s`` every :data:`HEARTBEAT_S`
    seconds, so no stage (GAFs, an LMI synthesis, the tuning) is silent for longer -- except inside
    a native call that holds the GIL (slycot's ``sb10ad`` in the Riccati synthesis, ~3 s on an idle
    machine with one BLAS thread), which delays the line until it returns."""

    def __init__(self, run: DesignRun, name: str, index: int, ctx: _Ctx):
        self.run, self.name, self.index, self.ctx = run, name, index, ctx
        self.cached, self.note = False, ""

    def _beat(self):
        while not self._done.wait(HEARTBEAT_S):
            dt = time.perf_counter() - self.t0
            try:
                self.ctx.progress(f"[{self.index}/{self.ctx.total}] {self.name}: still running, {dt:.0f} s")
            except Exception:  # noqa: BLE001 - a broken progress sink must not kill the stage
                log.debug("progress callback failed", exc_info=True)
                return

    def __enter__(self):
        import threading

        self.t0 = time.perf_counter()
        self.ctx.progress(f"[{self.index}/{self.ctx.total}] {self.name} ...")
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._beat, name=f"heartbeat {self.name}", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, et, ev, tb):
        self._done.set()
        self._thread.join()
        dt = time.perf_counter() - self.t0
        status = "ok" if et is None else f"failed: {ev}"
        self.run.stages.append(StageRecord(self.name, dt, self.cached, status, self.note))
        tag = " (cached)" if self.cached else ""
        self.ctx.progress(f"[{self.index}/{self.ctx.total}] {self.name}: {dt:.1f} s{tag} {self.note}".rstrip())
        return False


def _cached(cache: Cache, stage: str, key: str, load: Callable, compute: Callable, certify: Callable | None = None):
    """``(result, hit)``: the digest-checked cache entry turned into a typed result by ``load`` and
    passing ``certify`` (which returns '' or the reason it fails), else ``compute()`` (stored)."""
    arr = cache.load(stage, key) if cache is not None else None
    if arr is not None:
        res = None
        try:
            res = load(arr)
        except READ_ERRORS as exc:
            cache.reject(cache.path(stage, key), f"does not hold a valid {stage} result ({type(exc).__name__}: {exc})")
        if res is not None and certify is not None:
            try:
                why = certify(res)
            except (ArithmeticError, ValueError, KeyError, TypeError, np.linalg.LinAlgError) as exc:
                why = f"the certificate cannot be computed ({type(exc).__name__}: {exc})"
            if why:
                cache.reject(cache.path(stage, key), f"fails re-certification ({why})")
                res = None
        if res is not None:
            log.info("cache hit: %s %s", stage, key)
            return res, True
    res = compute()
    if cache is not None:
        cache.store(stage, key, res.to_arrays())
    return res, False


# ---------------------------------------------------------------------------------------------
# cache keys
# ---------------------------------------------------------------------------------------------
def gaf_cache_key(problem) -> str:
    """Hash of everything the GAFs depend on."""
    return input_hash(GAF_VERSION, problem.planform, problem.beam, problem.surfaces, problem.aero,
                      problem.flight.mach)


def _source_hash(*packages: str, functions=()) -> str:
    """Hash of the source code a cached result depends on: editing that code invalidates the entry."""
    import hashlib
    import importlib
    import inspect

    h = hashlib.sha256()
    for name in packages:
        mod = importlib.import_module(f"asedesign.{name}")
        src = Path(mod.__file__)
        files = sorted(src.parent.glob("*.py")) if src.name == "__init__.py" else [src]
        for f in files:
            h.update(f.name.encode())
            h.update(f.read_bytes())
    for fn in functions:
        h.update(inspect.getsource(fn).encode())
    return h.hexdigest()[:16]


def _problem_inputs(problem) -> dict:
    """Every numerical input of a problem (not its name, description or file path)."""
    return {f: getattr(problem, f) for f in problem.__dataclass_fields__ if f not in ("name", "description", "source")}


def inputs_key(problem) -> str:
    """Hash of the problem's name and every numerical input: two runs with the same key describe
    the same design, so a stage command may merge its sections into the other's summary."""
    return input_hash("inputs-1", problem.name, _problem_inputs(problem))


@functools.lru_cache(maxsize=None)
def _control_code_hash() -> str:
    """Source of everything the synthesis, reduction and delay stages run (and of their driver);
    hashed once per process, i.e. the code this process loaded, even if the files change later."""
    return _source_hash("synthesis", "plant", "reduction", "delay", "lti", "solvers", "settings",
                        functions=(_control_stages, st_.synthesis_stage, st_.reduction_stage, st_.delay_stage))


@functools.lru_cache(maxsize=None)
def _tuning_code_hash() -> str:
    """Source of the tuning stage and the packages it runs (once per process, see :func:`_control_code_hash`)."""
    return _source_hash("tuning", "delay", "plant", "synthesis", "lti", "solvers", "settings",
                        functions=(st_.tuning_stage,))


def control_cache_key(problem, rfa_key: str) -> str:
    """Key of the synthesis entry (reduction and delay keys derive from it): the RFA key, every
    numerical input of the problem (weights, actuators, design settings, ...) and the code."""
    inputs = _problem_inputs(problem)
    d = problem.design
    items = d.items() if hasattr(d, "items") else ((f, getattr(d, f)) for f in d.__dataclass_fields__)
    inputs["design"] = {k: v for k, v in items if not k.startswith("tune")}  # tuning only
    return input_hash(CONTROL_VERSION, rfa_key, inputs, _control_code_hash())


def tuning_cache_key(run: DesignRun, problem, rfa_key: str) -> str:
    """Hash of everything the tuning stage depends on: the problem's inputs, the RFA, the reduced
    controller and its critical delays, and the source code of the stages it runs."""
    Kr = run.objects["controller_reduced"]
    tc = run.objects["critical_delays_reduced"]
    return input_hash(TUNING_VERSION, _tuning_code_hash(), rfa_key, _problem_inputs(problem),
                      [np.asarray(m, dtype=float) for m in (Kr.A, Kr.B, Kr.C, Kr.D)],
                      {f"{V:g}": float(t) for V, t in tc.items()})


# ---------------------------------------------------------------------------------------------
# the runner
# ---------------------------------------------------------------------------------------------
def run_design(problem, *, out_dir, cache: Cache | None = None, progress: Callable[[str], None] | None = None,
               figures: bool = True, stop_after: str | None = None, blas_threads: int | None = 1) -> DesignRun:
    """Run the design chain on ``problem`` and write ``out_dir``.

    Parameters
    ----------
    problem : asedesign.problem.Problem
    out_dir : path
        Results folder (created; checked writable before any computation).
    cache : Cache, optional
        Stage cache (default ``<out_dir>/../.cache``, i.e. ``results/.cache``).
    progress : callable, optional
        Receives one line per stage start/end (the CLI prints them to stderr).
    figures : bool
        Write the figures.
    stop_after : str, optional
        Last stage to run (one of :data:`STAGES`); default all.
    blas_threads : int or None
        BLAS threads during the run (default 1: the design's outcome depends on the thread count at
        the rounding level, :mod:`asedesign.reproducibility`); ``None`` leaves them as they are.

    Raises
    ------
    InputError
        ``stop_after`` unknown, ``blas_threads`` not an integer >= 1 or None, ``out_dir`` a file or not
        writable, or bad settings.
    """
    from ..reproducibility import blas_threads as blas_limit, check_blas_threads

    if stop_after is not None and stop_after not in STAGES:
        raise InputError("stop_after", stop_after, f"must be one of {STAGES}")
    check_blas_threads(blas_threads)
    folder = open_results(out_dir)
    with blas_limit(blas_threads):
        return _run_design(problem, folder, cache=cache, progress=progress, figures=figures, stop_after=stop_after,
                           blas_threads=blas_threads)


def _run_design(problem, folder, *, cache, progress, figures, stop_after, blas_threads) -> DesignRun:
    """:func:`run_design` behind its checks, inside the BLAS thread limit."""
    from ..reproducibility import environment
    from ..settings import actuator_settings, design_settings, weight_settings

    try:
        design = design_settings(problem)
        actuator_settings(problem)
        weight_settings(problem)  # validate early: a bad weight fails before the expensive stages
        ctx = _Ctx(problem=problem, design=design, cache=cache or Cache(folder.out.parent / ".cache"),
                   progress=progress or (lambda s: log.info(s)), figures=figures, total=9 if design.tune else 8,
                   last=STAGES.index(stop_after) if stop_after else len(STAGES) - 1)
        run = DesignRun(problem=problem, out_dir=folder.out, folder=folder)
        S = run.summary
        S.update(problem=problem.name, source=problem.source, inputs_key=inputs_key(problem),
                 units={"speed": "m/s", "frequency": "Hz", "delay": "s", "time": "s"},
                 environment=environment(blas_threads))
        structure = _structure_stage(run, ctx)
        gaf, gkey = _gaf_stage(run, ctx, structure)
        rfa, rkey = _rfa_stage(run, ctx, gaf.gafs, gkey)
        _plant_stage(run, ctx, structure, gaf.gafs, rfa)
        _pk_stage(run, ctx, gaf.gafs, structure)
        if problem.sensors is not None and len(problem.surfaces) == 4 and ctx.last >= STAGES.index("synthesis"):
            _control_stages(run, ctx, rfa_key=rkey)
        S["stages"] = [s.__dict__ for s in run.stages]
        S["paper"] = PAPER_VALUES
        _publish(run, folder, stop_after=stop_after)
    except BaseException:
        folder.abort()
        raise
    run.folder = None
    return run


def _structure_stage(run: DesignRun, ctx: _Ctx) -> st_.Structure:
    with _stage(run, "structure: modes", 1, ctx):
        s = st_.structure_stage(ctx.problem)
        run.summary["structure"] = s.summary(ctx.problem)
        _save_npz(run, "modes.npz", omega=s.modes.omega, shapes=s.modes.shapes, node_y=ctx.problem.node_y)
        if ctx.figures:
            from ..structure.plots import mode_figure

            _save_figure(run, "modes.png", mode_figure(s.model, s.modes))
    run.objects.update(model=s.model, modes=s.modes)
    return s


def _gaf_stage(run: DesignRun, ctx: _Ctx, structure: st_.Structure):
    problem = ctx.problem
    with _stage(run, "coupling: GAFs", 2, ctx) as st:
        key = gaf_cache_key(problem)
        gaf, st.cached = _cached(ctx.cache, "gaf", key,
                                 lambda a: st_.GafStage.from_arrays(a, problem=problem, modes=structure.modes),
                                 lambda: st_.gaf_stage(problem, structure))
        g = gaf.gafs
        st.note = f"{g.k.size} k values, key {key}"
        run.summary["gaf"] = gaf.summary(problem, key, st.cached)
        _save_npz(run, "gaf.npz", k=g.k, Q=g.Q, M_wc=g.M_wc, b_ref=g.b_ref)
        if ctx.figures and problem.aero.model == "dlm" and len(problem.surfaces) == 4:
            from .figures import cp_maps_figure

            _save_figure(run, "cp_maps.png", cp_maps_figure(problem, k=0.3))
    run.objects["gafs"] = g
    return gaf, key


def _rfa_stage(run: DesignRun, ctx: _Ctx, gafs, gkey: str):
    d = ctx.design
    with _stage(run, "rfa: minimum state", 3, ctx) as st:
        rkey = input_hash(RFA_VERSION, gkey, d.rfa_lags, d.rfa_a2)
        rfa, st.cached = _cached(ctx.cache, "rfa", rkey, lambda a: st_.RfaFit.from_arrays(a, n_modes=gafs.n_modes),
                                 lambda: st_.rfa_stage(gafs, d.rfa_lags, a2=d.rfa_a2))
        run.summary["rfa"] = rfa.summary(d.rfa_lags, st.cached)
        arr = rfa.to_arrays()
        _save_npz(run, "rfa.npz", **{k: arr[k] for k in ("A0", "A1", "A2", "D", "E", "R", "b_ref")})
        if ctx.figures:
            from .figures import rfa_fit_figure

            _save_figure(run, "rfa_fit.png", rfa_fit_figure(arr, gafs))
    run.objects["rfa"] = rfa
    return rfa, rkey


def _plant_stage(run: DesignRun, ctx: _Ctx, structure, gafs, rfa) -> st_.Plant:
    from ..settings import actuator_settings

    act = actuator_settings(ctx.problem).system() if len(ctx.problem.surfaces) == 4 else None  # eq. (39) block
    with _stage(run, "plant: open-loop flutter", 4, ctx):
        plant = st_.plant_stage(ctx.problem, structure, gafs, rfa, speeds=st_.flutter_speeds(ctx.design.speed),
                                actuators=act, pade_order=ctx.design.pade_order)
        run.summary["plant"] = plant.summary()
        run.objects.update(system=plant.system, root_locus=plant.root_locus, plant=plant)
        if ctx.figures:
            from ..plant.plots import root_locus_figure

            _save_figure(run, "root_locus.png", root_locus_figure(plant.root_locus, modes=structure.modes))
    return plant


def _pk_stage(run: DesignRun, ctx: _Ctx, gafs, structure) -> None:
    from ..wing.flutter import problem_flutter

    with _stage(run, "coupling: p-k flutter", 5, ctx):
        pk = problem_flutter(ctx.problem, gafs)
        run.summary["pk_flutter"] = {"flutter_speed_m_s": pk.flutter_speed_m_s,
                                     "flutter_frequency_hz": pk.flutter_frequency_hz,
                                     "crossings": [_crossing_dict(c) for c in pk.crossings]}
        run.objects["pk"] = pk
        if ctx.figures:
            from ..coupling.plots import vg_figure
            from ..structure.plots import mode_display_labels

            _save_figure(run, "vg.png", vg_figure(pk, labels=mode_display_labels(structure.modes.bending_fraction)))


def _control_stages(run: DesignRun, ctx: _Ctx, *, rfa_key: str) -> None:
    """Stages 6-9: H-infinity synthesis, reduction, delay margins, tuning (wings with sensors and
    4 surfaces), cached as a chain: synthesis <- (RFA, problem inputs, code), reduction and delay
    <- synthesis key, tuning <- :func:`tuning_cache_key`; a changed weight reruns all of them."""
    from ..settings import actuator_settings, weight_settings
    from ..wing.synthesis import wing_generalized_plant

    problem, design = ctx.problem, ctx.design
    system, rho = run.objects["system"], problem.flight.rho
    act, w = actuator_settings(problem).system(), weight_settings(problem)
    run.objects["actuators"] = act

    def gen(V):
        return wing_generalized_plant(system, act, w, V, rho, tau=design.delay)

    skey = control_cache_key(problem, rfa_key)
    syn, gp = _synthesis(run, ctx, gen, skey)
    if ctx.last < STAGES.index("reduction"):
        return
    red = _reduction(run, ctx, syn, gp, input_hash("reduction", skey))
    if ctx.last < STAGES.index("delay"):
        return
    _delay(run, ctx, syn, red, input_hash("delay", skey))
    if design.tune and ctx.last >= STAGES.index("tuning"):
        _tuning(run, ctx, rfa_key, gen_plain=lambda V: wing_generalized_plant(system, act, w, V, rho, tau=0.0))
        if "tuning" in run.summary:
            with _stage(run, "tuning: before/after comparison", ctx.total, ctx):
                _tuning_figures(run, ctx)
    with _stage(run, "certificates: stability at tau_d", ctx.total, ctx) as st:
        cert = run.summary["certificates"] = delay_certificates(run.objects, design, rho)
        bad = [f"{k} at {', '.join(f'{v:g}' for v in c['unstable_at_m_s'])} m/s"
               for k, c in cert["controllers"].items() if c["unstable_at_m_s"]]
        st.note = ("UNSTABLE: " + "; ".join(bad)) if bad else f"all stable at {len(cert['speeds_m_s'])} speeds"


def _synthesis(run: DesignRun, ctx: _Ctx, gen, skey: str):
    d = ctx.design
    with _stage(run, f"synthesis: H-infinity ({d.synthesis})", 6, ctx) as st:
        gp = gen(d.speed)
        syn, st.cached = _cached(ctx.cache, "synthesis", skey, lambda a: _named(st_.Synthesis.from_arrays(a), run.objects["system"]),
                                 lambda: _named(st_.synthesis_stage(gp, gen, d), run.objects["system"]),
                                 lambda s: st_.certify_synthesis(s, gp, gen, d))
        S = run.summary["synthesis"] = {**syn.summary, "cached": st.cached}
        st.note = f"order {S['controller_order']}, gamma {S['gamma']:.4g}"
        _save_npz(run, "controller_full.npz", **syn.signal_arrays())
        _save_npz(run, "generalized_plant.npz", **_plant_arrays(gp))
    run.objects.update(controller=syn.controller, generalized_plant=gp, hinf=syn)
    return syn, gp


def _reduction(run: DesignRun, ctx: _Ctx, syn, gp, key: str):
    d = ctx.design
    with _stage(run, "reduction: balanced truncation", 7, ctx) as st:
        K = run.objects["controller"]
        red, st.cached = _cached(ctx.cache, "reduction", key, lambda a: _named(st_.Reduction.from_arrays(a), run.objects["system"]),
                                 lambda: _named(st_.reduction_stage(K, gp, d, syn.summary["closed_loop_hinf"]), run.objects["system"]),
                                 lambda r: st_.certify_reduction(r, gp))
        S = run.summary["reduction"] = {**red.summary, "cached": st.cached}
        st.note = f"order {S['order']}, stable {S['closed_loop_stable']}"
        _save_npz(run, "controller_reduced.npz", **red.signal_arrays())
        if ctx.figures:
            from ..reduction import hankel_singular_values
            from ..reduction.plots import hsv_figure

            _save_figure(run, "hsv.png", hsv_figure(np.asarray(S["hsv"]), d.controller_order, weighted=True,
                                                    plain_hsv=hankel_singular_values(K)))
    run.objects.update(controller_reduced=red.controller, reduction=red)
    return red


def _delay(run: DesignRun, ctx: _Ctx, syn, red, key: str) -> None:
    d, rho = ctx.design, ctx.problem.flight.rho
    system, act = run.objects["system"], run.objects["actuators"]
    with _stage(run, "delay: critical delays", 8, ctx) as st:
        V0 = d.delay_speeds[0]
        study, st.cached = _cached(ctx.cache, "delay", key, lambda a: st_.DelayStudy.from_arrays(a, first_speed=V0),
                                   lambda: st_.delay_stage(system, act, run.objects["controller"],
                                                           run.objects["controller_reduced"], d, rho))
        run.summary["delay"] = {**study.summary, "cached": st.cached}
        tc = study.critical_delays(d.delay_speeds)
        if ctx.figures:
            from ..delay.plots import rightmost_roots_figure

            if study.panels:
                poles = np.linalg.eigvals(np.asarray(run.objects["controller_reduced"].A))
                _save_figure(run, "rightmost_roots.png", rightmost_roots_figure(list(study.panels), controller_poles=poles))
            if study.simulations:
                _save_figure(run, "time_histories.png", _time_histories(run, ctx, V0, tc[V0]))
        st.note = ", ".join(f"{V:g}: {t:.4g} s" for V, t in tc.items())
    run.objects.update(critical_delays_reduced=tc, simulations=dict(study.simulations), delay=study)


def _time_histories(run: DesignRun, ctx: _Ctx, V0: float, tc0: float):
    """Figs. 14-15: the delay stage's three simulations of the reduced controller at ``V0`` [m/s]
    (:func:`asedesign.pipeline.stages.delay_simulations`, same delays, initial state and switch-on
    time), redone here with the full state kept (the cached stage stores ``q_1`` only), shown as the
    deflection h and twist alpha of the response node and the rotation of every control surface."""
    from .figures import time_histories_figure

    loop, runs = st_.delay_simulations(run.objects["system"], run.objects["actuators"], run.objects["controller_reduced"],
                                       V0, tc0, ctx.problem.flight.rho)
    return time_histories_figure({k: sim for k, (_, sim) in runs.items()}, loop.state_names, run.objects["model"],
                                 run.objects["modes"], ctx.problem, speed_m_s=V0, t_ctrl=st_.T_CTRL,
                                 taus={k: tau for k, (tau, _) in runs.items()})


def _tuning(run: DesignRun, ctx: _Ctx, rfa_key: str, *, gen_plain) -> None:
    """The tuning stage through the cache: a hit is re-certified on the delay module's loop."""
    d, rho = ctx.design, ctx.problem.flight.rho
    system, act = run.objects["system"], run.objects["actuators"]
    key = tuning_cache_key(run, ctx.problem, rfa_key)
    with _stage(run, "tuning: fixed order, exact delay", ctx.total, ctx) as st:
        tun, st.cached = _cached(
            ctx.cache, "tuning", key, lambda a: _named(st_.Tuning.from_arrays(a), system),
            lambda: _named(st_.tuning_stage(system, act, gen_plain, run.objects["controller"],
                                            run.objects["controller_reduced"], run.objects["critical_delays_reduced"],
                                            float(run.objects["hinf"].gamma_opt), d, rho), system),
            lambda t: st_.certify_tuning(t, system, act, d, rho))
        run.summary["tuning"] = {**tun.summary, "cached": st.cached, "cache_key": key}
        st.note = tun.note
        _save_npz(run, "controller_tuned.npz", **tun.signal_arrays())
    run.objects["controller_tuned"] = tun.controller


def _tuning_figures(run: DesignRun, ctx: _Ctx) -> None:
    """Before / after tuning: spectral abscissa on a speed x delay grid and critical delays."""
    from .figures import delay_abscissa_grid, tuning_comparison_figure

    design, S, T = ctx.design, run.summary, run.summary["tuning"]
    Kt = run.objects.get("controller_tuned")
    if Kt is None:  # set by the tuning stage, computed or from the cache
        log.warning("no tuned controller: no before/after figure")
        return
    Kr = run.objects["controller_reduced"]
    speeds = sorted(set(design.delay_speeds) | set(design.tune_speeds) | {design.speed})
    tcs = [float(t) for d in (T.get("critical_delay_s", {}), T.get("critical_delay_before_s", {}))
           for t in d.values() if t is not None and np.isfinite(t) and t > 0]
    tmax = min(0.2, max([2.0 * design.delay] + [1.3 * t for t in tcs]))
    taus = np.unique(np.r_[np.linspace(0.0, tmax, 11), design.delay])
    grid = delay_abscissa_grid(run.objects["system"], run.objects["actuators"], [Kr, Kt], speeds, taus,
                               ctx.problem.flight.rho, labels=("reduced, before tuning", "tuned"))
    j = int(np.argmin(np.abs(taus - design.delay)))
    i = speeds.index(design.speed)
    S["tuning_comparison"] = {
        "speeds_m_s": list(map(float, speeds)), "delays_s": taus.tolist(),
        "abscissa_before": grid.abscissa[0].tolist(), "abscissa_after": grid.abscissa[1].tolist(),
        "abscissa_at_design_before": float(grid.abscissa[0, i, j]),
        "abscissa_at_design_after": float(grid.abscissa[1, i, j]),
    }
    _save_npz(run, "tuning_comparison.npz", speeds=grid.speeds, taus=grid.taus, abscissa=grid.abscissa)
    if ctx.figures:
        fig = tuning_comparison_figure(grid, tau_design=design.delay,
                                       critical=[T.get("critical_delay_before_s", {}), T.get("critical_delay_s", {})])
        _save_figure(run, "tuning_before_after.png", fig)


# ---------------------------------------------------------------------------------------------
# certificates: every delivered controller at the design delay
# ---------------------------------------------------------------------------------------------
#: A loop root within this relative distance of a controller pole is labelled the controller's own [-].
CONTROLLER_POLE_RTOL = 0.01

#: Delivered controllers, in report order: ``(run.objects key, summary name, label)``.
DELIVERED = (("controller", "full", "full order"), ("controller_reduced", "reduced", "reduced"),
             ("controller_tuned", "tuned", "tuned"))


def certificate_speeds(design) -> list:
    """Every speed a design claim is made at [m/s]: the check, delay and (with tuning) tuning check
    speeds and V_d."""
    sp = set(design.check_speeds) | set(design.delay_speeds) | {design.speed}
    if design.tune:
        sp |= set(design.tune_check_speeds)
    return sorted(map(float, sp))


def _root(z) -> list:
    return [float(np.real(z)), float(np.imag(z))]


def delay_certificates(objects: dict, design, rho: float, *, count: int = 6) -> dict:
    """Stability at the design delay of every delivered controller at every :func:`certificate_speeds`.

    For each controller ``K`` in ``objects`` (``controller``, ``controller_reduced``,
    ``controller_tuned``, those present) and each speed, the rightmost ``count`` characteristic
    roots of the exact-delay loop of eq. (47) ``u(t) = K y(t - tau_d)`` (:func:`wing_delayed_loop`,
    :func:`asedesign.delay.rightmost_roots`, Newton-polished, ``complete`` = nothing to their
    right is unresolved). At V_d each of those roots is compared with the controller's own poles
    (``eig(A_K)``): a loop root within :data:`CONTROLLER_POLE_RTOL` of one is labelled the
    controller's pole (a mode the plant barely sees, not a margin of the aeroelastic loop), and
    the rightmost root that is not one is reported as the loop's aeroelastic margin.

    Returns
    -------
    dict
        ``tau_d_s``, ``speeds_m_s``, ``method`` and ``controllers: {name: {order,
        abscissa_at_tau_d: {V: [1/s]}, rightmost_root: {V: [re, im]}, verified: {V: bool},
        stable_at_m_s, unstable_at_m_s, controller_poles_max_real, at_design: {...}}}``.
    """
    from ..delay import rightmost_roots
    from ..wing.delay import wing_delayed_loop

    tau, speeds = float(design.delay), certificate_speeds(design)
    system, act = objects["system"], objects["actuators"]
    out = {"tau_d_s": tau, "speeds_m_s": speeds, "design_speed_m_s": float(design.speed),
           "method": "rightmost characteristic roots of the exact-delay loop u(t) = K y(t - tau_d) (eq. 47), "
                     "asedesign.delay.rightmost_roots, Newton-polished",
           "controller_pole_rtol": CONTROLLER_POLE_RTOL, "controllers": {}}
    for key, name, label in DELIVERED:
        K = objects.get(key)
        if K is None:
            continue
        poles = np.linalg.eigvals(np.asarray(K.A, dtype=float)) if K.nstates else np.zeros(0, complex)
        rec = {"label": label, "order": int(K.nstates), "abscissa_at_tau_d": {}, "rightmost_root": {}, "verified": {},
               "controller_poles_max_real": float(np.max(poles.real)) if poles.size else None}
        for V in speeds:
            loop = wing_delayed_loop(system, act, K, V, rho)
            r = rightmost_roots(loop.matrices(), [0.0, tau], count=count)
            k = f"{V:g}"
            rec["abscissa_at_tau_d"][k] = r.spectral_abscissa
            rec["rightmost_root"][k] = _root(r.roots[0])
            rec["verified"][k] = bool(r.complete)
            if V == float(design.speed):
                own = []
                for z in r.roots:
                    d = np.abs(poles - z) if poles.size else np.array([np.inf])
                    j = int(np.argmin(d))
                    own.append(bool(d[j] <= CONTROLLER_POLE_RTOL * max(abs(poles[j]) if poles.size else 0.0, 1e-12)))
                loop_roots = [z for z, o in zip(r.roots, own) if not o]
                near = poles[int(np.argmin(np.abs(poles - r.roots[0])))] if poles.size else None
                rec["at_design"] = {
                    "loop_abscissa": r.spectral_abscissa, "rightmost_root": _root(r.roots[0]),
                    "rightmost_is_controller_pole": own[0],
                    "nearest_controller_pole": None if near is None else _root(near),
                    "aeroelastic_abscissa": float(loop_roots[0].real) if loop_roots else None,
                    "aeroelastic_root": _root(loop_roots[0]) if loop_roots else None,
                    "roots": [_root(z) for z in r.roots], "roots_are_controller_poles": own,
                }
        rec["stable_at_m_s"] = [V for V in speeds if rec["abscissa_at_tau_d"][f"{V:g}"] < 0]
        rec["unstable_at_m_s"] = [V for V in speeds if not rec["abscissa_at_tau_d"][f"{V:g}"] < 0]
        out["controllers"][name] = rec
    return out


# ---------------------------------------------------------------------------------------------
# publishing: summary, report, one commit
# ---------------------------------------------------------------------------------------------
_STAGE_ORDER = ("structure", "coupling: GAFs", "rfa", "plant", "coupling: p-k", "synthesis", "reduction", "delay",
                "tuning: fixed", "tuning: before", "certificates")


def _stage_rank(name: str) -> int:
    return next((i for i, p in enumerate(_STAGE_ORDER) if name.startswith(p)), len(_STAGE_ORDER))


def _old_summary(out: Path) -> dict | None:
    p = out / "summary.json"
    if not p.is_file():
        return None
    try:
        old = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        log.warning("existing %s unreadable (%s); replacing it", p, exc)
        return None
    return old if isinstance(old, dict) else None


def _merged(run: DesignRun, old: dict, target: Path) -> tuple[dict, list, list]:
    """``(summary, stages, files)`` of this run's sections over ``old`` (same inputs): the sections,
    stage records and files of the earlier run that this one did not redo are kept."""
    S = {**old, **run.summary}
    if isinstance(old.get("certificates"), dict) and "certificates" in run.summary:
        # a controller this run did not redo keeps its certificate (same inputs, same controller)
        kept_c = {k: v for k, v in old["certificates"].get("controllers", {}).items()
                  if k not in run.summary["certificates"]["controllers"]}
        S["certificates"] = {**run.summary["certificates"],
                             "controllers": {**kept_c, **run.summary["certificates"]["controllers"]}}
    names = {s.name for s in run.stages}
    kept = []
    for d in old.get("stages", []):
        try:
            if d["name"] not in names:
                kept.append(StageRecord(**d))
        except (TypeError, KeyError):
            continue
    stages = sorted(run.stages + kept, key=lambda s: _stage_rank(s.name))
    S["stages"] = [s.__dict__ for s in stages]
    written = {Path(p).name for p in run.files}
    files = [str(target / n) for n in OUTPUT_FILES[:-2] if n in written or (target / n).is_file()]
    return S, stages, files


def _publish(run: DesignRun, folder: ResultsFolder, *, stop_after: str | None) -> None:
    """Write ``summary.json`` and ``report.md`` and commit every file of the run together.

    A full run replaces the folder's design files. A run that stopped early (``stop_after``) keeps
    the other sections of an existing summary of the same inputs (merge); next to a summary of
    other inputs it writes into the sub-folder ``<out_dir>/<stop_after>/`` instead (same rules
    there), so the earlier results stay whole."""
    key, sub = run.summary["inputs_key"], ""
    old = _old_summary(folder.out)
    if stop_after is not None and old is not None and old.get("inputs_key") != key:
        sub = stop_after
        log.warning("%s holds the results of other inputs; this run goes to %s", folder.out, folder.out / sub)
        old = _old_summary(folder.out / sub)
    target = folder.out / sub if sub else folder.out
    run.files = [str(target / Path(p).name) for p in run.files]
    remove: list = []
    if stop_after is not None and old is not None and old.get("inputs_key") == key:
        S, stages, files = _merged(run, old, target)
        view = DesignRun(problem=run.problem, out_dir=target, stages=stages, summary=S, files=files)
    else:
        if old is not None and old.get("inputs_key") != key:  # the files this run did not write are stale
            log.warning("%s held results of other inputs; replacing them", target)
            written = {Path(p).name for p in run.files}
            remove = [n for n in OUTPUT_FILES if n not in written and (target / n).exists()]
        S, view = run.summary, run
    folder.write_text("summary.json", json.dumps(S, indent=2, default=st_.json_default) + "\n")
    view.files.append(str(target / "summary.json"))
    folder.write_text("report.md", render_report(view))
    view.files.append(str(target / "report.md"))
    folder.commit(remove=remove, subdir=sub)
    run.summary, run.files, run.out_dir = S, view.files, target


def _crossing_dict(c) -> dict:
    if hasattr(c, "__dataclass_fields__"):
        return {k: getattr(c, k) for k in c.__dataclass_fields__}
    return dict(c.__dict__)
