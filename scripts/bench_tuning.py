#!/usr/bin/env python
"""Benchmark of asedesign.tuning on the seed wing: the pipeline's stage 9 and its requirements (a)-(c).

Writes ``benchmarks/tuning.md`` (or ``--out``). Single-threaded BLAS is forced (the machine
is shared; multi-threaded eig on small matrices is much slower under contention).

    python scripts/bench_tuning.py [--out benchmarks/tuning.md]

The design chain runs up to the delay stage (GAFs/RFA cached in ``results/.cache``), then the
tuning exactly as the pipeline's stage 9 does (same settings), timed, and requirements (a)-(c)
verified on the delay module's own loop. (The analytic spectral-abscissa optima O1/O2, the IPOPT
designs and the order scan of earlier versions benchmarked optimisers that were removed; their
last numbers are in ``docs/tuning.md``.)
"""
from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import logging
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "tuning.md"))
    ap.add_argument("--quick", action="store_true", help="accepted for compatibility (the seed wing is the whole run)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = ["# Tuning benchmark", "",
             f"Run {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} with OMP/OPENBLAS threads = "
             f"{os.environ.get('OMP_NUM_THREADS', 'unset')} on {os.cpu_count()} cores; load average at start "
             f"{load:.1f} (other jobs running inflate the times).", ""]
    wing_lines, summary = wing_section()
    lines += wing_lines
    text = "\n".join(lines) + "\n"
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(text)
    print(json.dumps(summary))
    return summary


def wing_section() -> tuple[list[str], dict]:
    """Seed wing: the pipeline's tuning and its requirements (a)-(c); the lines and the headline numbers."""
    import tempfile

    import control

    from asedesign.pipeline.cache import Cache
    from asedesign.pipeline.design import run_design
    from asedesign.problem import load_problem
    from asedesign.settings import design_settings, weight_settings
    from asedesign.wing.synthesis import wing_generalized_plant
    from asedesign.tuning.delayed import delayed_hinf
    from asedesign.tuning.fixed_order import DelayedPlant, closed_loop
    from asedesign.wing.tuning import WingTuningOptions, tune_wing, verify_wing_controller

    prob = load_problem()
    d = design_settings(prob)
    w = weight_settings(prob)
    t = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        run = run_design(prob, out_dir=Path(tmp) / "seed_wing", cache=Cache(REPO / "results" / ".cache"), figures=False,
                         stop_after="delay")
    t_chain = time.perf_counter() - t
    o = run.objects
    system, act, rho = o["system"], o["actuators"], prob.flight.rho
    K, Kr, tc = o["controller"], o["controller_reduced"], o["critical_delays_reduced"]
    gamma = float(o["hinf"].gamma_opt)
    tau_d = float(d.tune_delays[0])

    def dplant(V):
        g = wing_generalized_plant(system, act, w, V, rho, tau=0.0)
        return DelayedPlant.from_statespace(g.sys, control_inputs=list(g.controls), measured_outputs=list(g.measurements),
                                            disturbance_inputs=list(g.disturbances), performance_outputs=list(g.errors),
                                            name=f"V={V:g}")

    cs = d.tune_check_speeds  # refined to a 0.5 m/s grid, as in the pipeline's stage 9
    fine = np.round(np.arange(min(cs), max(cs) + 1e-9, 0.5), 6)
    speeds = sorted(set(map(float, fine)) | set(cs) | set(d.tune_speeds) | {d.speed})
    plants = {float(V): dplant(V) for V in speeds}
    req = {float(V): d.tune_margin_factor * float(tc[V]) for V in d.tune_speeds if np.isfinite(tc[V]) and tc[V] > 0}
    grid = speeds
    t = time.perf_counter()
    opts = WingTuningOptions(delta=d.tune_margin, max_rounds=d.tune_rounds, max_iter=d.tune_epigraph_iter,
                             time_limit=d.tune_time_limit or None)
    wt = tune_wing(plants, (Kr.A, Kr.B, Kr.C), design_speed=d.speed, tau_d=tau_d, required=req, options=opts)
    t_tune = time.perf_counter() - t
    Kt = control.ss(*wt.controller)
    ver = verify_wing_controller(system, act, Kt, rho=rho, tau_d=tau_d, speeds=grid, margin_speeds=sorted(req))
    ver0 = verify_wing_controller(system, act, Kr, rho=rho, tau_d=tau_d, speeds=grid, margin_speeds=sorted(req))
    h_full = delayed_hinf(closed_loop(plants[d.speed], K.A, K.B, K.C, K.D, tau_d), n_grid=3000).value
    bound = d.tune_hinf_factor * gamma
    lines = ["## Seed wing (issue 10 requirements)", "",
             f"Design chain up to the delay stage: {t_chain:.1f} s (GAF/RFA cache in results/.cache). Start: the "
             f"{Kr.nstates}-state weighted-balanced-truncation controller. Settings of `[design]`: tune_margin = "
             f"{d.tune_margin}, tune_rounds = {d.tune_rounds}, tune_time_limit = {d.tune_time_limit} s, "
             f"tune_epigraph_iter = {d.tune_epigraph_iter} (epigraph SQP, delay-interval rows for (b)).",
             "", f"**Tuning time: {t_tune:.1f} s** (goal <= 120 s). Rounds:", ""]
    for k, r in enumerate(wt.rounds):
        lines.append(f"- round {k}: {r['n_scenarios']} scenarios, {r['message']}, peak {r['peak']:.4f}, "
                     f"{r['solve_s']:.1f} s, added {r['added'] or 'none'}")
    lines += ["", "(a) spectral abscissa at tau_d (delay module loop, `rightmost_roots`) [1/s]:", "",
              "| V [m/s] | reduced | tuned |", "|---|---|---|"]
    for V in grid:
        if V in d.tune_check_speeds or V % 2.5 == 0:
            lines.append(f"| {V:g} | {ver0.abscissa_tau_d[V]:.4f} | {ver.abscissa_tau_d[V]:.4f} |")
    worst = max(ver.abscissa_tau_d.items(), key=lambda kv: kv[1])
    lines += ["", f"Tuned: stable at tau_d at all {len(grid)} speeds of the 0.5 m/s grid ({min(grid):g}-{max(grid):g} m/s): "
              f"**{ver.stable}** (largest abscissa {worst[1]:.4f} at {worst[0]:g} m/s).", "",
              "(b) critical delays (`critical_delays`, crossing method) [s]:", "",
              "| V [m/s] | reduced | required (1.5x) | tuned | met |", "|---|---|---|---|---|"]
    for V in sorted(req):
        lines.append(f"| {V:g} | {tc[V]:.5f} | {req[V]:.5f} | {ver.critical_delay_s[V]:.5f} | "
                     f"{ver.critical_delay_s[V] >= req[V]} |")
    lines += ["", "(c) exact-delay closed-loop H-infinity at V_d, tau_d (3000-point grid + refinement):", "",
              "| controller | H-inf |", "|---|---|",
              f"| full order ({K.nstates} states), Riccati gamma (Pade loop) | {gamma:.4f} |",
              f"| full order, exact delay | {h_full:.4f} |",
              f"| reduced ({Kr.nstates} states), exact delay | {wt.start_check.hinf:.4f} |",
              f"| tuned ({Kt.nstates} states), exact delay | {wt.check.hinf:.4f} |",
              f"| bound 1.2 gamma | {bound:.4f} |", "",
              f"(c) met: **{wt.check.hinf <= bound}** ({wt.check.hinf / gamma:.3f} gamma; "
              f"{wt.check.hinf / h_full:.3f} x the full-order exact-delay value).", ""]
    vres = wt.result.verification
    lines += [f"Optimiser's peak {wt.result.objective:.6f}; certified peak of the verification "
              f"(`certified_peak`, range from the loop's data) {np.nanmax(vres.hinf):.6f}; verification passed: "
              f"**{vres.passed}** (status {wt.result.info.status.value}).", ""]
    summary = {"hinf": float(wt.check.hinf), "tuning_s": float(t_tune), "claimed": float(wt.result.objective),
               "certified": float(np.nanmax(vres.hinf)), "verification_passed": bool(vres.passed),
               "critical_delay_s": {f"{V:g}": float(ver.critical_delay_s[V]) for V in sorted(req)},
               "stable_a": bool(ver.stable), "status": wt.result.info.raw_status}
    return lines + [""], summary


if __name__ == "__main__":
    main()
