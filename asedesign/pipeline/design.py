"""The whole design chain of the paper in one call (issue: pipeline).

``run_design(problem, out_dir=...)`` runs, in order: structural modes, GAFs (cached), RFA
(cached), the state-space plant and its open-loop flutter (root locus) next to the p-k flutter,
and then every later stage that is available (H-infinity synthesis, reduction, delay margins,
fixed-order tuning). It writes ``summary.json`` (every headline number with units and solver
statuses), the models as ``.npz``, the figures and ``report.md`` -- each file atomically.

Caching: the GAFs depend on the planform, beam, surfaces, aero settings and Mach number only;
the RFA on the GAFs and the RFA settings. Their cache keys are hashes of exactly those inputs,
so changing a weight or a design speed reuses both. Synthesis, reduction and delay are cached
under a key of the RFA key, every numerical problem input but the tuning-only settings, and the
source code they run (:func:`control_cache_key`); the tuning under :func:`tuning_cache_key`. So
a rerun with unchanged inputs takes every expensive stage from the cache, and a changed weight
reruns synthesis onward (docs/pipeline.md).
"""
from __future__ import annotations

import functools
import io
import json
import logging
import time
import types
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .cache import Cache, atomic_write_bytes, atomic_write_text, input_hash

__all__ = ["StageRecord", "DesignRun", "run_design", "PAPER_VALUES"]

log = logging.getLogger(__name__)

#: Cache format versions: bump when a stage's numerical method changes.
GAF_VERSION = "gaf-1"
RFA_VERSION = "rfa-1"
TUNING_VERSION = "tuning-1"
CONTROL_VERSION = "control-1"

#: The seed paper's headline numbers (for the report's comparison column).
PAPER_VALUES = {
    "frequencies_hz": [1.76, 8.71, 11.2, 25.03, 31.57, 43.78],
    "flutter_speed_m_s": 19.2,
    "flutter_frequency_hz": 5.0,
    "open_loop_states": 36,
    "controller_order_full": 44,
    "controller_order_reduced": 5,
    "critical_delay_s": {"20": 0.0315},
}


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
    """Everything a design run produced (in memory); ``summary`` is what ``summary.json`` holds."""

    problem: Any
    out_dir: Path
    stages: list = field(default_factory=list)
    summary: dict = field(default_factory=dict)
    objects: dict = field(default_factory=dict)
    files: list = field(default_factory=list)


def _save_figure(fig, path: Path, run: DesignRun) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    atomic_write_bytes(path, buf.getvalue())
    run.files.append(str(path))


def _save_npz(path: Path, run: DesignRun, **arrays) -> None:
    buf = io.BytesIO()
    np.savez(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    atomic_write_bytes(path, buf.getvalue())
    run.files.append(str(path))


def _stage(run: DesignRun, name: str, index: int, total: int, progress: Callable[[str], None]):
    class _Ctx:
        def __enter__(self_inner):
            self_inner.t0 = time.perf_counter()
            self_inner.cached = False
            self_inner.note = ""
            progress(f"[{index}/{total}] {name} ...")
            return self_inner

        def __exit__(self_inner, et, ev, tb):
            dt = time.perf_counter() - self_inner.t0
            status = "ok" if et is None else f"failed: {ev}"
            run.stages.append(StageRecord(name, dt, self_inner.cached, status, self_inner.note))
            tag = " (cached)" if self_inner.cached else ""
            progress(f"[{index}/{total}] {name}: {dt:.1f} s{tag} {self_inner.note}".rstrip())
            return False

    return _Ctx()


def gaf_cache_key(problem) -> str:
    """Hash of everything the GAFs depend on."""
    return input_hash(GAF_VERSION, problem.planform, problem.beam, problem.surfaces, problem.aero,
                      problem.flight.mach)


STAGES = ("structure", "gaf", "rfa", "plant", "flutter", "synthesis", "reduction", "delay", "tuning")


def run_design(problem, *, out_dir, cache: Cache | None = None, progress: Callable[[str], None] | None = None,
               figures: bool = True, stop_after: str | None = None) -> DesignRun:
    """Run the design chain on ``problem`` and write ``out_dir``.

    Parameters
    ----------
    problem : asedesign.problem.Problem
    out_dir : path
        Results folder (created).
    cache : Cache, optional
        Stage cache (default ``<out_dir>/../.cache``, i.e. ``results/.cache``).
    progress : callable, optional
        Receives one line per stage start/end (the CLI prints them to stderr).
    figures : bool
        Write the figures.
    stop_after : str, optional
        Last stage to run (one of :data:`STAGES`); default all.
    """
    from ..coupling.analysis import problem_flutter
    from ..coupling.gaf import gaf_set, structural_modes
    from ..coupling.gafset import GafSet
    from ..plant import build_aeroelastic, root_locus
    from ..plant.from_problem import aeroelastic_data
    from ..rfa.minimum_state import fit_minimum_state
    from ..rfa.model import GafData
    from ..settings import actuator_settings, design_settings, weight_settings

    if stop_after is not None and stop_after not in STAGES:
        from ..errors import InputError

        raise InputError("stop_after", stop_after, f"must be one of {STAGES}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cache = cache or Cache(out_dir.parent / ".cache")
    progress = progress or (lambda s: log.info(s))
    run = DesignRun(problem=problem, out_dir=out_dir)
    design = design_settings(problem)
    actuator_settings(problem)
    weight_settings(problem)  # validate early: a bad weight fails before the expensive stages
    total = 9 if design.tune else 8
    S = run.summary
    S["problem"] = problem.name
    S["source"] = problem.source
    S["units"] = {"speed": "m/s", "frequency": "Hz", "delay": "s", "time": "s"}

    # 1. structure ---------------------------------------------------------------------------------
    with _stage(run, "structure: modes", 1, total, progress):
        model, modes = structural_modes(problem)
        S["structure"] = {
            "frequencies_hz": modes.frequencies_hz.tolist(),
            "mode_types": list(modes.mode_types),
            "n_elements": problem.beam.n_elements,
        }
        _save_npz(out_dir / "modes.npz", run, omega=modes.omega, shapes=modes.shapes, node_y=problem.node_y)
        if figures:
            from ..structure.plots import mode_figure

            _save_figure(mode_figure(model, modes), out_dir / "modes.png", run)

    # 2. GAFs (cached) -----------------------------------------------------------------------------
    with _stage(run, "coupling: GAFs", 2, total, progress) as st:
        key = gaf_cache_key(problem)

        def compute_gaf():
            g = gaf_set(problem, progress=False)
            return {"k": g.k, "Q": g.Q, "M_wc": g.M_wc, "b_ref": g.b_ref}

        arr, st.cached = cache.get_or_compute("gaf", key, compute_gaf)
        gafs = GafSet(k=arr["k"], Q=arr["Q"], b_ref=float(arr["b_ref"]), n_modes=modes.n_modes,
                      surfaces=tuple(s.name for s in problem.surfaces), mach=problem.flight.mach, modes=modes,
                      M_wc=arr["M_wc"], model=problem.aero.model)
        st.note = f"{gafs.k.size} k values, key {key}"
        S["gaf"] = {"n_k": int(gafs.k.size), "k_max": float(gafs.k[-1]), "b_ref_m": gafs.b_ref,
                    "model": problem.aero.model, "cache_key": key, "cached": st.cached}
        _save_npz(out_dir / "gaf.npz", run, k=gafs.k, Q=gafs.Q, M_wc=gafs.M_wc, b_ref=gafs.b_ref)
        if figures and problem.aero.model == "dlm" and len(problem.surfaces) == 4:
            from .figures import cp_maps_figure

            _save_figure(cp_maps_figure(problem, k=0.3), out_dir / "cp_maps.png", run)

    # 3. RFA (cached) ------------------------------------------------------------------------------
    with _stage(run, "rfa: minimum state", 3, total, progress) as st:
        rkey = input_hash(RFA_VERSION, key, design.rfa_lags, design.rfa_a2)

        def compute_rfa():
            r = fit_minimum_state(GafData(gafs.k, gafs.Q, gafs.b_ref, gafs.n_modes), design.rfa_lags, a2=design.rfa_a2)
            return {"A0": r.A0, "A1": r.A1, "A2": r.A2, "D": r.D, "E": r.E, "R": r.R, "b_ref": r.b_ref,
                    "rms_error": r.rms_error, "max_error": r.max_error, "solve_s": r.solve_s,
                    "status": r.info.status.value, "raw_status": r.info.raw_status}

        rarr, st.cached = cache.get_or_compute("rfa", rkey, compute_rfa)
        rfa = _RfaArrays(rarr, gafs.n_modes)
        S["rfa"] = {"n_lags": design.rfa_lags, "rms_error": float(rarr["rms_error"]),
                    "max_error": float(rarr["max_error"]), "lag_roots": rfa.R.tolist(),
                    "solve_s": float(rarr["solve_s"]), "status": str(rarr["status"]),
                    "raw_status": str(rarr["raw_status"]), "cached": st.cached}
        _save_npz(out_dir / "rfa.npz", run, **{k: rarr[k] for k in ("A0", "A1", "A2", "D", "E", "R", "b_ref")})
        if figures:
            from .figures import rfa_fit_figure

            _save_figure(rfa_fit_figure(rarr, gafs), out_dir / "rfa_fit.png", run)

    # 4. plant and open-loop flutter ---------------------------------------------------------------
    with _stage(run, "plant: open-loop flutter", 4, total, progress):
        data = aeroelastic_data(problem, model, modes, gafs, rfa)
        system = build_aeroelastic(data)
        speeds = np.linspace(1.0, max(40.0, 1.5 * design.speed), 160)
        rl = root_locus(system, speeds, problem.flight.rho)
        fl = rl.flutter
        S["plant"] = {
            "n_states_aeroelastic": data.nstates,
            "n_states_actuators": 12,
            "n_states_pade": 2 * design.pade_order,
            "n_states_total": data.nstates + 12 + 2 * design.pade_order,
            "flutter_speed_m_s": None if fl is None else fl.speed_m_s,
            "flutter_frequency_hz": None if fl is None else fl.frequency_hz,
            "crossings": [c.__dict__ for c in rl.crossings],
        }
        run.objects.update(model=model, modes=modes, gafs=gafs, rfa=rfa, system=system, root_locus=rl)
        if figures:
            from ..plant.plots import root_locus_figure

            _save_figure(root_locus_figure(rl), out_dir / "root_locus.png", run)

    with _stage(run, "coupling: p-k flutter", 5, total, progress):
        pk = problem_flutter(problem, gafs)
        S["pk_flutter"] = {"flutter_speed_m_s": pk.flutter_speed_m_s, "flutter_frequency_hz": pk.flutter_frequency_hz,
                           "crossings": [_crossing_dict(c) for c in pk.crossings]}
        run.objects["pk"] = pk
        if figures:
            from ..coupling.plots import vg_figure

            _save_figure(vg_figure(pk, labels=modes.mode_labels), out_dir / "vg.png", run)

    last = STAGES.index(stop_after) if stop_after else len(STAGES) - 1
    if problem.sensors is not None and len(problem.surfaces) == 4 and last >= STAGES.index("synthesis"):
        _control_stages(run, problem, design, progress, total, figures, last=last, cache=cache, rfa_key=rkey)

    S["stages"] = [s.__dict__ for s in run.stages]
    S["paper"] = PAPER_VALUES
    atomic_write_text(out_dir / "summary.json", json.dumps(S, indent=2, default=_json_default) + "\n")
    run.files.append(str(out_dir / "summary.json"))
    atomic_write_text(out_dir / "report.md", _report(run))
    run.files.append(str(out_dir / "report.md"))
    return run


def _control_stages(run: DesignRun, problem, design, progress, total: int, figures: bool, *, last: int,
                    cache: Cache | None = None, rfa_key: str = "") -> None:
    """Stages 6-8: H-infinity synthesis, reduction, delay margins (wings with sensors and 4 surfaces)."""
    import control

    from ..delay import rightmost_roots, simulate_closed_loop, envelope_growth_rate
    from ..delay.wing import wing_critical_delays, wing_delayed_loop
    from ..reduction import controller_order_scan, lower_lft, reduce_controller
    from ..settings import actuator_settings, weight_settings
    from ..synthesis.lmi import hinf_lmi
    from ..synthesis.riccati import hinf_riccati
    from ..synthesis.wing import wing_generalized_plant

    S, out_dir = run.summary, run.out_dir
    system = run.objects["system"]
    rho = problem.flight.rho
    act = actuator_settings(problem).system()
    w = weight_settings(problem)
    run.objects["actuators"] = act

    def gen(V):
        return wing_generalized_plant(system, act, w, V, rho, tau=design.delay)

    # control stages are cached as a chain: synthesis <- (RFA, problem inputs, code), reduction and
    # delay <- synthesis key; a changed weight changes the problem inputs and reruns all three
    skey = control_cache_key(problem, rfa_key)
    rkey_red, dkey = input_hash("reduction", skey), input_hash("delay", skey)

    # 6. H-infinity synthesis ---------------------------------------------------------------------
    with _stage(run, f"synthesis: H-infinity ({design.synthesis})", 6, total, progress) as st:
        gp = gen(design.speed)
        got = _load_entry(cache, "synthesis", skey)
        if got is not None:
            st.cached = True
            S["synthesis"], arr = got
            K = control.ss(arr["A"], arr["B"], arr["C"], arr["D"])
            # what later stages read from the synthesis result (the full result object is not cached)
            res = types.SimpleNamespace(controller=K, cached=True, order=S["synthesis"].get("controller_order"),
                                        **{k: S["synthesis"].get(k) for k in (
                "gamma", "gamma_opt", "closed_loop_hinf", "controller_order")})
        else:
            if design.synthesis == "lmi":
                res = hinf_lmi(gp.sys, gp.nmeas, gp.ncon)  # raises if the certificate fails
            else:
                res = hinf_riccati(gp.sys, gp.nmeas, gp.ncon)
            K = res.controller
            stab = {}
            for V in sorted(set(design.check_speeds) | {design.speed}):
                cl = lower_lft(gen(V).sys, K, nmeas=gp.nmeas, ncon=gp.ncon)
                stab[f"{V:g}"] = float(np.max(np.linalg.eigvals(cl.A).real))
            g_ric = None
            if design.synthesis == "lmi":
                try:  # Riccati cross-check of the LMI optimum (needs regular D12/D21, which our weights give)
                    _, _, g_ric, _ = control.hinfsyn(gp.sys, gp.nmeas, gp.ncon)
                    g_ric = float(g_ric)
                except Exception as exc:  # noqa: BLE001 - report, don't fail: the LMI result stands
                    log.info("hinfsyn cross-check failed: %s", exc)
            S["synthesis"] = {**res.to_dict(), "method": design.synthesis, "design_speed_m_s": design.speed, "design_delay_s": design.delay,
                              "generalized_plant_states": gp.sys.nstates, "gamma_riccati": g_ric,
                              "closed_loop_max_real_pole_pade": stab,
                              "stable_at_speeds_m_s": [float(v) for v, a in stab.items() if a < 0]}
            _store_entry(cache, "synthesis", skey, S["synthesis"], A=K.A, B=K.B, C=K.C, D=K.D)
        S["synthesis"]["cached"] = st.cached
        st.note = f"order {S['synthesis']['controller_order']}, gamma {S['synthesis']['gamma']:.4g}"
        _save_npz(out_dir / "controller_full.npz", run, A=K.A, B=K.B, C=K.C, D=K.D)
        _save_npz(out_dir / "generalized_plant.npz", run, A=gp.sys.A, B=gp.sys.B, C=gp.sys.C, D=gp.sys.D)
        run.objects.update(controller=K, generalized_plant=gp, hinf=res)

    if last < STAGES.index("reduction"):
        return
    # 7. reduction --------------------------------------------------------------------------------
    with _stage(run, "reduction: balanced truncation", 7, total, progress) as st:
        got = _load_entry(cache, "reduction", rkey_red)
        if got is not None:
            st.cached = True
            S["reduction"], arr = got
            Kr = control.ss(arr["A"], arr["B"], arr["C"], arr["D"])
            red = None
        else:
            # closed-loop-aware (frequency-weighted, Enns) balanced truncation: plain truncation of this
            # controller to 5 states does not keep the loop stable (reported below)
            hinf_full = S["synthesis"]["closed_loop_hinf"]
            red = reduce_controller(K, gp.sys, design.controller_order, nmeas=gp.nmeas, ncon=gp.ncon,
                                    weighted=True, hinf_full=hinf_full)
            plain = reduce_controller(K, gp.sys, design.controller_order, nmeas=gp.nmeas, ncon=gp.ncon,
                                      hinf_full=hinf_full)
            orders = range(1, min(K.nstates - 1, 12) + 1)
            lowest = {}
            for label, kw in (("weighted", {"weighted": True}), ("plain", {})):
                scan = controller_order_scan(K, gp.sys, nmeas=gp.nmeas, ncon=gp.ncon, orders=orders, **kw)
                ok = [r.order for r in scan if r.closed_loop_stable]
                lowest[label] = min(ok) if ok else None
            stable_orders = [lowest["weighted"]] if lowest["weighted"] else []
            Kr = red.controller
            S["reduction"] = {
                "order": red.order, "method": "frequency-weighted (closed-loop) balanced truncation",
                "plain_bt_closed_loop_stable": bool(plain.closed_loop_stable),
                "plain_bt_max_real_pole": float(plain.max_real_pole),
                "lowest_stabilising_order_plain_bt": lowest["plain"],
                "hsv": red.reduction.hsv.tolist(), "closed_loop_stable": bool(red.closed_loop_stable),
                "hinf_full": red.hinf_full, "hinf_reduced": red.hinf_reduced, "hinf_growth": red.hinf_growth,
                "controller_error_hinf": red.controller_error,
                "lowest_stabilising_order": min(stable_orders) if stable_orders else None,
            }
            _store_entry(cache, "reduction", rkey_red, S["reduction"], A=Kr.A, B=Kr.B, C=Kr.C, D=Kr.D)
        S["reduction"]["cached"] = st.cached
        st.note = f"order {S['reduction']['order']}, stable {S['reduction']['closed_loop_stable']}"
        _save_npz(out_dir / "controller_reduced.npz", run, A=Kr.A, B=Kr.B, C=Kr.C, D=Kr.D)
        run.objects.update(controller_reduced=Kr, reduction=red)
        if figures:
            from ..reduction.plots import hsv_figure

            _save_figure(hsv_figure(np.asarray(S["reduction"]["hsv"]), design.controller_order), out_dir / "hsv.png", run)

    if last < STAGES.index("delay"):
        return
    # 8. delay margins ----------------------------------------------------------------------------
    with _stage(run, "delay: critical delays", 8, total, progress) as st:
        V0 = design.delay_speeds[0]
        got = _load_entry(cache, "delay", dkey)
        if got is not None:
            st.cached = True
            S["delay"], arr = got
            tc = {V: float(S["delay"]["critical_delay_s"][f"{V:g}"]) for V in design.delay_speeds}
            sims = S["delay"]["simulations_at_%g_m_s" % V0]
            for label in sims:  # the cache keeps t and q_1 of each simulation (what the figure needs)
                run.objects.setdefault("simulations", {})[label] = types.SimpleNamespace(
                    t=arr[f"sim_t_{label}"], x=arr[f"sim_q1_{label}"][:, None])
            panels = [(str(t), arr[f"panel_{i}"]) for i, t in enumerate(json.loads(str(arr["panel_titles"])))]
        else:
            study = wing_critical_delays(system, act, Kr, design.delay_speeds, rho)
            full = wing_critical_delays(system, act, K, design.delay_speeds, rho)
            tc = study.critical_delay_s
            S["delay"] = {"critical_delay_s": {f"{V:g}": t for V, t in tc.items()},
                          "critical_delay_full_order_s": {f"{V:g}": t for V, t in full.critical_delay_s.items()},
                          "verified": [r.verified for r in study.results]}
            tc0 = tc[V0]
            sims = {}
            if np.isfinite(tc0) and tc0 > 0:
                loop = wing_delayed_loop(system, act, Kr, V0, rho)
                x0 = np.zeros(loop.n_plant)
                x0[0] = 1e-2  # initial modal displacement of mode 1
                for label, tau, t_end in (("0.5tc", 0.5 * tc0, 20.0), ("0.9tc", 0.9 * tc0, 20.0), ("1.2tc", 1.2 * tc0, 40.0)):
                    sim = simulate_closed_loop(loop, tau, t_end, x0=x0, t_ctrl=0.5, dt=min(tau / 8, 2e-3))
                    lam = rightmost_roots(loop.matrices(), [0.0, tau], count=4).spectral_abscissa
                    g = envelope_growth_rate(sim.t, sim.x[:, 0], t_start=0.5 * t_end)
                    sims[label] = {"tau_s": tau, "spectral_abscissa": float(lam), "envelope_rate": float(g.rate),
                                   "decays": bool(g.rate < 0)}
                    run.objects.setdefault("simulations", {})[label] = sim
            S["delay"]["simulations_at_%g_m_s" % V0] = sims
            panels = []  # rightmost roots at each speed's critical delay (fig. 13)
            for V in design.delay_speeds:
                t_v = tc[V]
                if not (np.isfinite(t_v) and t_v > 0):
                    continue
                lp = wing_delayed_loop(system, act, Kr, V, rho)
                rr = rightmost_roots(lp.matrices(), [0.0, t_v], count=12)
                panels.append((f"V = {V:g} m/s, tau = tau_c = {t_v:.4g} s", rr.roots))
            simarr = {}
            for label in sims:
                sim = run.objects["simulations"][label]
                simarr[f"sim_t_{label}"], simarr[f"sim_q1_{label}"] = sim.t, sim.x[:, 0]
            _store_entry(cache, "delay", dkey, S["delay"], panel_titles=np.asarray(json.dumps([t for t, _ in panels])),
                         **{f"panel_{i}": r for i, (_, r) in enumerate(panels)}, **simarr)
        S["delay"]["cached"] = st.cached
        if figures:
            from ..delay.plots import rightmost_roots_figure, time_history_figure

            if panels:
                _save_figure(rightmost_roots_figure(panels), out_dir / "rightmost_roots.png", run)
            if run.objects.get("simulations"):
                curves = [(f"tau = {v['tau_s']:.4g} s ({k})", run.objects["simulations"][k].t,
                           run.objects["simulations"][k].x[:, 0]) for k, v in sims.items()]
                _save_figure(time_history_figure(curves, ylabel="modal coordinate q_1 (control on at 0.5 s)"),
                             out_dir / "time_histories.png", run)
        st.note = ", ".join(f"{V:g}: {t:.4g} s" for V, t in tc.items())
        run.objects["critical_delays_reduced"] = tc

    if design.tune and last >= STAGES.index("tuning"):
        _cached_tuning(run, problem, design, progress, total, cache, rfa_key, gen_plain=lambda V: wing_generalized_plant(
            system, act, w, V, rho, tau=0.0))
        if "tuning" in S:
            with _stage(run, "tuning: before/after comparison", total, total, progress):
                _tuning_figures(run, problem, design, figures=figures)


def _tuning_stage(run: DesignRun, problem, design, progress, total: int, *, gen_plain) -> None:
    """Stage 9: fixed-order controller tuning with exact-delay root constraints (issue 10).

    Requirements (a) stability at ``tau_d`` at every ``tune_check_speeds``, (b) critical delay
    ``>= tune_margin_factor x`` that of the reduced controller at ``tune_speeds``, (c) exact-delay
    H-infinity at ``V_d`` (minimised; compared with ``tune_hinf_factor x gamma``), each verified
    afterwards on the delay module's own loop (``wing_delayed_loop``, no generalized plant).
    """
    import control

    from ..tuning.delayed import delayed_hinf
    from ..tuning.fixed_order import DelayedPlant, closed_loop
    from ..tuning.wing import tune_wing, verify_wing_controller

    S = run.summary
    system, act, rho = run.objects["system"], run.objects["actuators"], problem.flight.rho
    Kr = run.objects["controller_reduced"]
    K = run.objects["controller"]
    tc = run.objects["critical_delays_reduced"]
    tau_d = float(design.tune_delays[0])
    with _stage(run, "tuning: fixed order, exact delay", total, total, progress) as st:
        def dplant(V):
            g = gen_plain(V)
            return DelayedPlant.from_statespace(g.sys, control_inputs=list(g.controls), measured_outputs=list(g.measurements),
                                                disturbance_inputs=list(g.disturbances),
                                                performance_outputs=list(g.errors), name=f"V={V:g}")

        # check speeds refined to a 0.5 m/s grid between their extremes ((a) holds between samples)
        cs = design.tune_check_speeds
        fine = np.round(np.arange(min(cs), max(cs) + 1e-9, 0.5), 6)
        speeds = sorted(set(map(float, fine)) | set(cs) | set(design.tune_speeds) | {design.speed})
        plants = {float(V): dplant(V) for V in speeds}
        req = {float(V): design.tune_margin_factor * float(tc[V]) for V in design.tune_speeds
               if V in tc and np.isfinite(tc[V]) and tc[V] > 0}
        it = design.tune_max_iter
        w = tune_wing(plants, (np.asarray(Kr.A), np.asarray(Kr.B), np.asarray(Kr.C)), design_speed=design.speed,
                      tau_d=tau_d, required=req, delta=design.tune_margin, max_rounds=design.tune_rounds,
                      max_iter=it, penalty_iter=it, time_limit=design.tune_time_limit or None,
                      method=design.tune_method, epigraph_iter=design.tune_epigraph_iter,
                      margin_model=design.tune_margin_model)
        res = w.result
        Ac, Bc, Cc, Dc = w.controller
        Kt = control.ss(Ac, Bc, Cc, Dc)
        # independent verification on the delay module's loop (eq. 47 from the aeroelastic system)
        ver = verify_wing_controller(system, act, Kt, rho=rho, tau_d=tau_d, speeds=speeds,
                                     margin_speeds=sorted(set(design.delay_speeds) | set(req)))
        ab = {f"{V:g}": a for V, a in ver.abscissa_tau_d.items()}
        tca = ver.critical_delay_s
        gamma = float(run.objects["hinf"].gamma)
        h_full = float(delayed_hinf(closed_loop(plants[float(design.speed)], K.A, K.B, K.C, K.D, tau_d), n_grid=3000).value)
        h_t = float(w.check.hinf)
        S["tuning"] = {
            "order": int(np.asarray(Ac).shape[0]), "method": {"barrier": "penalty + log-barrier weak-Wolfe BFGS, cutting planes",
                       "barrier+epigraph": "penalty + log-barrier BFGS, then epigraph SQP on the local peaks, cutting planes",
                       "epigraph": "epigraph SQP on the local peaks (trust region), cutting planes"}[design.tune_method],
            "margin_model": (design.tune_margin_model if design.tune_method != "barrier" else "sampled delays"),
            "status": res.info.status.value, "raw_status": res.info.raw_status, "message": res.info.message,
            "iterations": res.info.iterations, "feasible": bool(res.feasible),
            "verification_passed": bool(res.verification.passed),
            "rounds": list(w.rounds), "scenarios": list(w.scenarios),
            "abscissa": dict(zip(w.scenarios, map(float, res.abscissa))),
            "hinf": [h_t],
            "hinf_start": float(w.start_check.hinf),
            "hinf_full_order_exact_delay": h_full, "gamma_full": gamma,
            "critical_delay_s": {f"{V:g}": tca[float(V)] for V in design.delay_speeds},
            "critical_delay_before_s": {f"{V:g}": t for V, t in tc.items()},
            "required_critical_delay_s": {f"{V:g}": t for V, t in req.items()},
            "abscissa_at_tau_d": ab,
            "requirements": {
                "a_stable_at_tau_d": ver.stable,
                "b_critical_delay": ver.margins_ok(req),
                "c_hinf_within_factor": bool(h_t <= design.tune_hinf_factor * gamma),
                "c_bound": design.tune_hinf_factor * gamma,
            },
            "solve_s": w.solve_s,
        }
        st.note = (f"{res.info.status.value}, H-inf {h_t:.4g} (bound {design.tune_hinf_factor * gamma:.4g}), "
                   f"(a) {S['tuning']['requirements']['a_stable_at_tau_d']}, (b) {S['tuning']['requirements']['b_critical_delay']}")
        run.objects["controller_tuned"] = Kt
        _save_npz(run.out_dir / "controller_tuned.npz", run, A=Ac, B=Bc, C=Cc, D=Dc)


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


@functools.lru_cache(maxsize=None)
def _tuning_code_hash() -> str:
    """Source of the tuning stage and the packages it runs (once per process, see :func:`_control_code_hash`)."""
    return _source_hash("tuning", "delay", "plant", "synthesis", "lti", "solvers", "settings", functions=(_tuning_stage,))


def tuning_cache_key(run: DesignRun, problem, rfa_key: str) -> str:
    """Hash of everything the tuning stage depends on: the problem's inputs, the RFA, the reduced
    controller and its critical delays, and the source code of the stages it runs."""
    Kr = run.objects["controller_reduced"]
    tc = run.objects["critical_delays_reduced"]
    code = _tuning_code_hash()
    return input_hash(TUNING_VERSION, code, rfa_key, _problem_inputs(problem),
                      [np.asarray(m, dtype=float) for m in (Kr.A, Kr.B, Kr.C, Kr.D)],
                      {f"{V:g}": float(t) for V, t in tc.items()})


def _cached_tuning(run: DesignRun, problem, design, progress, total: int, cache: Cache | None, rfa_key: str, *,
                   gen_plain) -> None:
    """The tuning stage through the cache: a hit restores its summary and tuned controller
    (``S["tuning"]``, ``controller_tuned.npz``, ``run.objects["controller_tuned"]``)."""
    import control

    S = run.summary
    key = tuning_cache_key(run, problem, rfa_key) if cache is not None else None
    got = cache.load("tuning", key) if cache is not None else None
    if got is not None and "summary_json" in got:
        with _stage(run, "tuning: fixed order, exact delay", total, total, progress) as st:
            st.cached = True
            S["tuning"] = {**json.loads(str(got["summary_json"])), "cached": True, "cache_key": key}
            st.note = str(got["note"]) if "note" in got else ""
            _save_npz(run.out_dir / "controller_tuned.npz", run, A=got["A"], B=got["B"], C=got["C"], D=got["D"])
            run.objects["controller_tuned"] = control.ss(got["A"], got["B"], got["C"], got["D"])
        return
    _tuning_stage(run, problem, design, progress, total, gen_plain=gen_plain)
    Kt = run.objects.get("controller_tuned")
    if "tuning" not in S or Kt is None:
        return
    mats = {k: np.asarray(getattr(Kt, k), dtype=float) for k in ("A", "B", "C", "D")}
    S["tuning"].setdefault("cached", False)
    if cache is not None:
        note = run.stages[-1].note if run.stages else ""
        cache.store("tuning", key, {**mats, "summary_json": np.asarray(json.dumps(S["tuning"], default=_json_default)),
                                    "note": np.asarray(note)})
        S["tuning"]["cache_key"] = key


def _tuning_figures(run: DesignRun, problem, design, *, figures: bool = True) -> None:
    """Before / after tuning: spectral abscissa on a speed x delay grid and critical delays."""

    from .figures import delay_abscissa_grid, tuning_comparison_figure

    S, T = run.summary, run.summary["tuning"]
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
                               problem.flight.rho, labels=("reduced, before tuning", "tuned"))
    j = int(np.argmin(np.abs(taus - design.delay)))
    i = speeds.index(design.speed)
    S["tuning_comparison"] = {
        "speeds_m_s": list(map(float, speeds)), "delays_s": taus.tolist(),
        "abscissa_before": grid.abscissa[0].tolist(), "abscissa_after": grid.abscissa[1].tolist(),
        "abscissa_at_design_before": float(grid.abscissa[0, i, j]),
        "abscissa_at_design_after": float(grid.abscissa[1, i, j]),
    }
    _save_npz(run.out_dir / "tuning_comparison.npz", run, speeds=grid.speeds, taus=grid.taus, abscissa=grid.abscissa)
    if figures:
        fig = tuning_comparison_figure(grid, tau_design=design.delay,
                                       critical=[T.get("critical_delay_before_s", {}), T.get("critical_delay_s", {})])
        _save_figure(fig, run.out_dir / "tuning_before_after.png", run)


def _load_entry(cache: Cache | None, stage: str, key: str):
    """``(summary dict, arrays)`` of a cached stage result stored by :func:`_store_entry`, or None."""
    if cache is None:
        return None
    got = cache.load(stage, key)
    if got is None or "summary_json" not in got:
        return None
    return json.loads(str(got.pop("summary_json"))), got


def _store_entry(cache: Cache | None, stage: str, key: str, summary: dict, **arrays) -> None:
    """Store a stage's JSON summary (as a 0-d string array, no pickle) and arrays in one atomic entry."""
    if cache is None:
        return
    cache.store(stage, key, {**arrays, "summary_json": np.asarray(json.dumps(summary, default=_json_default))})


def control_cache_key(problem, rfa_key: str) -> str:
    """Key of the synthesis entry (reduction and delay keys derive from it): the RFA key, every
    numerical input of the problem (weights, actuators, design settings, ...) and the code."""
    inputs = _problem_inputs(problem)
    inputs["design"] = {k: v for k, v in problem.design.items() if not k.startswith("tune")}  # tuning only
    return input_hash(CONTROL_VERSION, rfa_key, inputs, _control_code_hash())


@functools.lru_cache(maxsize=None)
def _control_code_hash() -> str:
    """Source of everything the synthesis, reduction and delay stages run (and of their driver);
    hashed once per process, i.e. the code this process loaded, even if the files change later."""
    return _source_hash("synthesis", "plant", "reduction", "delay", "lti", "solvers", "settings",
                        functions=(_control_stages,))


class _RfaArrays:
    """The RFA matrices as read from the cache (what the plant needs)."""

    def __init__(self, arr, n_modes):
        self.A0, self.A1, self.A2 = arr["A0"], arr["A1"], arr["A2"]
        self.D, self.E, self.R = arr["D"], arr["E"], arr["R"]
        self.b_ref = float(arr["b_ref"])
        self.n_modes = n_modes


def _crossing_dict(c) -> dict:
    if hasattr(c, "__dataclass_fields__"):
        return {k: getattr(c, k) for k in c.__dataclass_fields__}
    return dict(c.__dict__)


def _json_default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, np.bool_):
        return bool(obj)
    return str(obj)


def _fmt(v, spec=".4g"):
    if v is None:
        return "—"
    return format(v, spec)


_FIGURE_TITLES = {
    "modes.png": "Structural mode shapes",
    "cp_maps.png": "DLM Cp maps of the eq. (59) control-surface modes (k = 0.3; paper figs. 7-10)",
    "rfa_fit.png": "RFA: tabulated GAF entries (markers) and minimum-state fit (lines) against k",
    "root_locus.png": "Open-loop root locus over speed (state space; paper fig. 12)",
    "vg.png": "V-g / V-f diagram (p-k flutter solution)",
    "hsv.png": "Hankel singular values of the controller (reduction)",
    "rightmost_roots.png": "Rightmost characteristic roots at the critical delays (paper fig. 13)",
    "time_histories.png": "Closed-loop time histories with delay (paper fig. 15)",
    "tuning_before_after.png": "Before / after tuning: spectral abscissa over delay and speed, critical delays",
}


def _report(run: DesignRun) -> str:
    S = run.summary
    P = PAPER_VALUES
    lines = [f"# Design report: {S['problem']}", "", f"Source: `{S.get('source')}`", ""]
    lines += ["## Headline numbers (ours next to the seed paper's)", "", "| quantity | ours | paper |", "|---|---|---|"]
    f = S["structure"]["frequencies_hz"]
    for i, fp in enumerate(P["frequencies_hz"]):
        if i < len(f):
            lines.append(f"| natural frequency {i + 1} [Hz] ({S['structure']['mode_types'][i]}) | {f[i]:.3f} | {fp} |")
    pl, pk = S.get("plant", {}), S.get("pk_flutter", {})
    lines.append(f"| flutter speed, state space [m/s] | {_fmt(pl.get('flutter_speed_m_s'))} | {P['flutter_speed_m_s']} |")
    lines.append(f"| flutter frequency, state space [Hz] | {_fmt(pl.get('flutter_frequency_hz'))} | {P['flutter_frequency_hz']} |")
    lines.append(f"| flutter speed, p-k [m/s] | {_fmt(pk.get('flutter_speed_m_s'))} | {P['flutter_speed_m_s']} |")
    lines.append(f"| flutter frequency, p-k [Hz] | {_fmt(pk.get('flutter_frequency_hz'))} | {P['flutter_frequency_hz']} |")
    lines.append(f"| open-loop states | {pl.get('n_states_aeroelastic', 0) + pl.get('n_states_actuators', 0)} | "
                 f"{P['open_loop_states']} (its parts add up to 30) |")
    if "rfa" in S:
        r = S["rfa"]
        lines.append(f"| RFA lags / normalised RMS error | {r['n_lags']} / {r['rms_error']:.2e} | 6 / — |")
    sy, rd, dl, tn = S.get("synthesis"), S.get("reduction"), S.get("delay"), S.get("tuning")
    if sy:
        lines.append(f"| H-inf synthesis ({sy['method']}): certified gamma / order | {sy['closed_loop_hinf']:.4g} / "
                     f"{sy['controller_order']} | — / {P['controller_order_full']} |")
        lines.append(f"| full-order loop stable (Pade plant) at [m/s] | {sy['stable_at_speeds_m_s']} | 20–23 |")
    if rd:
        lines.append(f"| reduced controller order / closed loop stable at V_d | {rd['order']} / {rd['closed_loop_stable']} | "
                     f"{P['controller_order_reduced']} / yes |")
        lines.append(f"| lowest stabilising order (weighted BT / plain BT) | {rd['lowest_stabilising_order']} / "
                     f"{rd['lowest_stabilising_order_plain_bt']} | — |")
    if dl:
        for V, t in dl["critical_delay_s"].items():
            ref = P["critical_delay_s"].get(V)
            lines.append(f"| critical delay at {V} m/s, reduced controller [s] | {_fmt(t)} | {ref if ref else '—'} |")
    if tn:
        lines.append(f"| tuning: status / feasible / verified | {tn['status']} / {tn['feasible']} / "
                     f"{tn['verification_passed']} | — |")
        for V, t in tn["critical_delay_s"].items():
            lines.append(f"| critical delay at {V} m/s, tuned controller [s] | {_fmt(t)} | — |")
        req = tn.get("requirements") if isinstance(tn.get("requirements"), dict) else {}
        for k, v in req.items():
            if isinstance(v, bool):
                lines.append(f"| tuning requirement {k.replace('_', ' ')} | {'met' if v else 'not met'} | — |")
    tcmp = S.get("tuning_comparison")
    if tcmp:
        lines.append(f"| spectral abscissa at V_d, tau_d before / after tuning [1/s] | "
                     f"{_fmt(tcmp['abscissa_at_design_before'])} / {_fmt(tcmp['abscissa_at_design_after'])} | — |")
    lines += ["", "## Stages", "", "| stage | time [s] | cached | status |", "|---|---|---|---|"]
    for s in run.stages:
        lines.append(f"| {s.name} | {s.seconds:.2f} | {'yes' if s.cached else 'no'} | {s.status} |")
    figs = [Path(p).name for p in run.files if p.endswith(".png")]
    if figs:
        lines += ["", "## Figures", ""]
        for name in figs:
            lines += [f"### {_FIGURE_TITLES.get(name, name)}", "", f"![{name}]({name})", ""]
    lines += ["", "## Files", ""] + [f"- `{Path(p).name}`" for p in run.files if not p.endswith("report.md")]
    return "\n".join(lines) + "\n"
