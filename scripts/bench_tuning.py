#!/usr/bin/env python
"""Benchmark of asedesign.tuning: analytic optima O1/O2 and a synthetic fixed-order design.

Writes ``benchmarks/tuning.md`` (or ``--out``). Single-threaded BLAS is forced (the machine
is shared; multi-threaded eig on small matrices is much slower under contention).

    python scripts/bench_tuning.py [--out benchmarks/tuning.md] [--quick] [--no-wing] [--orders 2 3 4 5]

The seed-wing section runs the design chain up to the delay stage (GAFs/RFA cached in
``results/.cache``), then the tuning exactly as the pipeline's stage 9 does (same settings),
times it, verifies requirements (a)-(c) on the delay module's own loop, and scans the
controller order for requirement (a).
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
from scipy.optimize import minimize

from asedesign.tuning.fixed_order import (
    ModalParametrization,
    closed_loop,
    make_scenarios,
)
from asedesign.tuning.nonsmooth import bfgs_weak_wolfe, minimize_nonsmooth
from asedesign.tuning.spectral import RootEvaluator, Scenario
from asedesign.tuning.synthetic import flutter_like_plant, starting_controller
from asedesign.tuning.tune import tune, verify_design

REPO = Path(__file__).resolve().parents[1]


def o1(a, tau):
    return Scenario(lambda p: (np.array([[[a]], [[-p[0]]]]), [0.0, tau]), affine=True)


def o2(tau):
    return Scenario(lambda p: (np.array([[[0.0, 1.0], [0.0, 0.0]], [[0.0, 0.0], [-p[0], -p[1]]]]), [0.0, tau]),
                    affine=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "tuning.md"))
    ap.add_argument("--quick", action="store_true", help="skip the far-start O2 runs")
    ap.add_argument("--no-wing", action="store_true", help="skip the seed-wing section")
    ap.add_argument("--wing-only", action="store_true", help="only the seed-wing section")
    ap.add_argument("--orders", type=int, nargs="*", default=[1, 2, 3, 4, 5], help="orders of the (a) scan")
    ap.add_argument("--tune-method", default=None, choices=["barrier", "barrier+epigraph", "epigraph"],
                    help="optimiser of the seed-wing tuning (default: [design] tune_method)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = ["# Tuning benchmark", "",
             f"Run {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} with OMP/OPENBLAS threads = "
             f"{os.environ.get('OMP_NUM_THREADS', 'unset')} on {os.cpu_count()} cores; load average at start "
             f"{load:.1f} (other jobs running inflate the times).", ""]

    dt, res = float("nan"), None
    if not args.wing_only:
        # ---------------- O1 ----------------
        lines += ["## O1: x' = a x - k x(t - tau), optimum k* = e^(a tau - 1)/tau (double root)", "",
                  "| a | tau | method | k - k* | alpha - alpha* | evals | time [s] | status |", "|---|---|---|---|---|---|---|---|"]
        for a, tau in [(1.0, 0.5), (0.0, 1.0)]:
            ks, al = np.exp(a * tau - 1) / tau, a - 1 / tau
            ev = RootEvaluator([o1(a, tau)], m=1)
            ev.calibrate_N([0.5 * ks])
            t = time.perf_counter()
            r = minimize_nonsmooth(ev.abscissa, [0.5 * ks], bfgs_options={"tol": 1e-10})
            dt = time.perf_counter() - t
            lines.append(f"| {a:g} | {tau:g} | weak-Wolfe BFGS + GS | {r.x[0] - ks:.2e} | {r.f - al:.2e} | {r.n_evals} | "
                         f"{dt:.2f} | {r.info.message} |")

        # ---------------- O2 ----------------
        tau = 1.0
        kps, kds, als = 0.0791223398932496, 0.4611587920072035, -0.5857864376269049
        lines += ["", "## O2: x'' = -kp x(t - tau) - kd x'(t - tau), tau = 1 (triple root at the optimum)", "",
                  "| start | method | kp - kp* | kd - kd* | alpha - alpha* | evals | time [s] | status |",
                  "|---|---|---|---|---|---|---|---|"]
        starts = [(0.1, 0.5)] + ([] if args.quick else [(0.05, 0.3)])
        for x0 in starts:
            for meth in ("weak-Wolfe BFGS", "weak-Wolfe BFGS + GS restarts", "scipy BFGS (strong Wolfe)"):
                ev = RootEvaluator([o2(tau)], m=1, N=14)
                t = time.perf_counter()
                if meth == "weak-Wolfe BFGS":
                    r = bfgs_weak_wolfe(ev.abscissa, x0, tol=1e-10, max_iter=300)
                    x, f, ne, st = r.x, r.f, r.n_evals, r.info.raw_status
                elif meth.startswith("weak"):
                    r = minimize_nonsmooth(ev.abscissa, x0, bfgs_options={"tol": 1e-10, "max_iter": 300})
                    x, f, ne, st = r.x, r.f, r.n_evals, r.info.message.split("; stationarity")[0]
                else:
                    cnt = [0]

                    def fun(x, cnt=cnt, ev=ev):
                        cnt[0] += 1
                        return ev.abscissa(x)

                    r = minimize(fun, x0, jac=True, method="BFGS", options={"gtol": 1e-10, "maxiter": 300})
                    x, f, ne, st = r.x, r.fun, cnt[0], r.message
                dt = time.perf_counter() - t
                lines.append(f"| {x0} | {meth} | {x[0] - kps:.2e} | {x[1] - kds:.2e} | {f - als:.2e} | {ne} | {dt:.2f} | {st} |")

        # ---------------- synthetic fixed-order design ----------------
        from asedesign.delay.critical import critical_delays

        plants = [flutter_like_plant(0.05, name="zeta=0.05"), flutter_like_plant(0.02, name="zeta=0.02")]
        taus = [0.05, 0.1]
        par, p0 = ModalParametrization.from_controller(*starting_controller(gain=4.0))
        scs = make_scenarios(plants, taus, par, performance=lambda i, j: i == 0 and j == 1)
        delta = 0.2
        v0 = verify_design(scs, p0)
        t = time.perf_counter()
        res = tune(scs, p0, objective="hinf", delta=delta, m=2, max_iter=40)
        dt = time.perf_counter() - t
        first = next(r for r in res.iterates if r.phase == "ipopt")
        n_ip = sum(r.phase == "ipopt" for r in res.iterates)
        n_feas = sum(r.phase == "ipopt" and r.feasible for r in res.iterates)
        lines += ["", "## Synthetic fixed-order design (3-state flutter-like plant, order-2 controller)", "",
                  f"Scenarios: 2 plants (zeta = 0.05, 0.02) x 2 delays {taus} s; Re lambda <= -{delta} on the 2 rightmost "
                  "distinct roots of each; objective: peak gain of (zeta=0.05, tau=0.1) with exact delays.", "",
                  "| quantity | value |", "|---|---|",
                  f"| start: spectral abscissa per scenario [1/s] | {np.round(v0.abscissa, 4).tolist()} |",
                  f"| stabilising phase | {res.stabilise_info.message if res.stabilise_info else 'not needed'} |",
                  f"| peak gain at first feasible IPOPT iterate | {first.objective:.5f} |",
                  f"| peak gain tuned | {res.objective:.5f} |",
                  f"| IPOPT status | {res.info.raw_status} ({res.info.iterations} it.; {res.info.message or 'IPOPT point'}) |",
                  f"| IPOPT iterates recorded / feasible | {n_ip} / {n_feas} |",
                  f"| abscissa per scenario (optimiser) [1/s] | {np.round(res.abscissa, 5).tolist()} |",
                  f"| abscissa per scenario (delay module, N = {res.verification.N_fine}) | "
                  f"{np.round(res.verification.abscissa, 5).tolist()} |",
                  f"| verification passed | {res.verification.passed} |"]
        for P in plants:
            cl = closed_loop(P, *par.matrices(res.p), 1.0)
            cl0 = closed_loop(P, *par.matrices(p0), 1.0)
            dm = critical_delays(cl.A[0], cl.A[1]).delay_margin
            dm0 = critical_delays(cl0.A[0], cl0.A[1]).delay_margin
            lines.append(f"| delay margin {P.name}: start -> tuned [s] (critical_delays) | {dm0:.4f} -> {dm:.4f} |")
        lines += [f"| total time [s] | {dt:.2f} |", f"| root evaluations | {res.n_evals} |", ""]

        # ---------------- delay-margin mode ----------------
        par2, q0 = ModalParametrization.from_controller(*starting_controller(gain=2.0))
        scs2 = make_scenarios(plants, [0.05], par2, performance=lambda i, j: i == 0)
        t = time.perf_counter()
        res2 = tune(scs2, q0, objective="delay_margin", delta=0.05, m=2, max_iter=30, hinf_max=1.0)
        dt2 = time.perf_counter() - t
        dm0 = [critical_delays(*closed_loop(P, *par2.matrices(q0), 1.0).A).delay_margin for P in plants]
        dm1 = [critical_delays(*closed_loop(P, *par2.matrices(res2.p), 1.0).A).delay_margin for P in plants]
        lines += ["## Delay-margin mode (same plants, order 2, tau = 0.05 s, delta = 0.05, peak gain <= 1)", "",
                  "| quantity | value |", "|---|---|",
                  f"| delay margins start [s] (critical_delays) | {np.round(dm0, 4).tolist()} |",
                  f"| delay margins tuned [s] (critical_delays) | {np.round(dm1, 4).tolist()} |",
                  f"| peak gain tuned | {np.nanmax(res2.hinf):.5f} |",
                  f"| IPOPT status | {res2.info.raw_status} ({res2.info.iterations} it.; {res2.info.message or 'IPOPT point'}) |",
                  f"| verification passed | {res2.verification.passed} |",
                  f"| time [s] | {dt2:.2f} |", ""]
        # ---------------- larger loop: the delay module's 20-state synthetic wing ----------
        import control

        from asedesign.delay.examples import (
            synthetic_controller,
            synthetic_flutter_plant,
        )
        from asedesign.tuning.fixed_order import DelayedPlant

        K = control.ss(*synthetic_controller(21.0))
        Kr = control.balred(K, 4)
        wplants = []
        for V in (19.0, 21.0, 23.0):
            A, B, C, _ = synthetic_flutter_plant(V)
            wplants.append(DelayedPlant(A, B, C, Bw=B[:, :1], Cz=C, name=f"V={V:g}"))
        par3, r0 = ModalParametrization.from_controller(Kr.A, Kr.B, Kr.C)
        scs3 = make_scenarios(wplants, [0.02, 0.04], par3, performance=lambda i, j: i == 1 and j == 0)
        lines += ["## Larger loop: delay-module synthetic wing (20 states) x 3 speeds x 2 delays, order-4 controller", "",
                  "Start: balanced truncation (python-control `balred`) of the 20-state LQG controller. "
                  "`hinf` mode, delta = 0, m = 3, 15 IPOPT iterations.", "",
                  "| tracking | time [s] | root evaluations | peak gain | status | verified | delay margins [s] |",
                  "|---|---|---|---|---|---|---|"]
        for trk in (False, True):
            t = time.perf_counter()
            res3 = tune(scs3, r0, objective="hinf", delta=0.0, m=3, max_iter=15, track=trk)
            dt3 = time.perf_counter() - t
            dms = [critical_delays(*closed_loop(P, *par3.matrices(res3.p), 1.0).A).delay_margin
                   for P in wplants]
            lines.append(f"| {trk} | {dt3:.1f} | {res3.n_evals} | {res3.objective:.4f} | {res3.info.raw_status} | "
                         f"{res3.verification.passed} | {np.round(dms, 4).tolist()} |")
        lines += ["", "A delay margin of 0 means unstable at tau = 0 although both sampled delays are stable: "
                  "the root constraints hold at the sampled delays only (use `margin_min` or a tau = 0 scenario).", ""]

    if not args.no_wing:
        lines += wing_section(args)
    text = "\n".join(lines) + "\n"
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(text)
    return json.dumps({"synthetic_solve_s": dt, "hinf": None if res is None else res.objective})


def wing_section(args) -> list[str]:
    """Seed wing: the pipeline's tuning, its requirements (a)-(c), and the order scan for (a)."""
    import tempfile

    import control

    from asedesign.pipeline.cache import Cache
    from asedesign.pipeline.design import run_design
    from asedesign.problem import load_problem
    from asedesign.reduction import reduce_controller
    from asedesign.settings import design_settings, weight_settings
    from asedesign.synthesis.wing import wing_generalized_plant
    from asedesign.tuning.delayed import delayed_hinf
    from asedesign.tuning.fixed_order import DelayedPlant, closed_loop
    from asedesign.tuning.wing import tune_wing, verify_wing_controller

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
    gamma = float(o["hinf"].gamma)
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
    it = d.tune_max_iter
    t = time.perf_counter()
    method = args.tune_method or d.tune_method
    wt = tune_wing(plants, (Kr.A, Kr.B, Kr.C), design_speed=d.speed, tau_d=tau_d, required=req, delta=d.tune_margin,
                   max_rounds=d.tune_rounds, max_iter=it, penalty_iter=it, time_limit=d.tune_time_limit or None,
                   method=method, epigraph_iter=d.tune_epigraph_iter, margin_model=d.tune_margin_model)
    t_tune = time.perf_counter() - t
    Kt = control.ss(*wt.controller)
    ver = verify_wing_controller(system, act, Kt, rho=rho, tau_d=tau_d, speeds=grid, margin_speeds=sorted(req))
    ver0 = verify_wing_controller(system, act, Kr, rho=rho, tau_d=tau_d, speeds=grid, margin_speeds=sorted(req))
    h_full = delayed_hinf(closed_loop(plants[d.speed], K.A, K.B, K.C, K.D, tau_d), n_grid=3000).value
    bound = d.tune_hinf_factor * gamma
    lines = ["## Seed wing (issue 10 requirements)", "",
             f"Design chain up to the delay stage: {t_chain:.1f} s (GAF/RFA cache in results/.cache). Start: the "
             f"{Kr.nstates}-state weighted-balanced-truncation controller. Settings of `[design]`: tune_margin = "
             f"{d.tune_margin}, tune_max_iter = {it}, tune_rounds = {d.tune_rounds}, tune_time_limit = {d.tune_time_limit} s, method = {method}, "
             f"tune_epigraph_iter = {d.tune_epigraph_iter}.",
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
    # ---- order scan for (a) ----
    gp = o["generalized_plant"]
    lines += ["### Order scan for (a) (stability at tau_d at every check speed)", "",
              "Start: weighted balanced truncation of the full-order controller to each order; only (a) required "
              "(no margin constraints), peak gain at V_d minimised for at most 40 s per order (plus a feasibility round if the check adds cuts).", "",
              "| order | start stable (a) | tuned stable (a) | largest abscissa [1/s] | H-inf tuned | time [s] | status |",
              "|---|---|---|---|---|---|---|"]
    for r in args.orders:
        try:
            red = reduce_controller(K, gp.sys, r, nmeas=gp.nmeas, ncon=gp.ncon, weighted=True)
        except Exception as exc:  # noqa: BLE001 - report the order as not available
            lines.append(f"| {r} | reduction failed: {exc} | | | | | |")
            continue
        Kc = red.controller
        t = time.perf_counter()
        wr = tune_wing(plants, (Kc.A, Kc.B, Kc.C), design_speed=d.speed, tau_d=tau_d, required={}, delta=d.tune_margin,
                       max_rounds=d.tune_rounds, max_iter=it, penalty_iter=it, time_limit=40.0)
        dtr = time.perf_counter() - t
        vr0 = verify_wing_controller(system, act, Kc, rho=rho, tau_d=tau_d, speeds=grid, margin_speeds=[])
        vr = verify_wing_controller(system, act, control.ss(*wr.controller), rho=rho, tau_d=tau_d, speeds=grid,
                                    margin_speeds=[])
        lines.append(f"| {r} | {vr0.stable} | {vr.stable} | {max(vr.abscissa_tau_d.values()):.4f} | "
                     f"{wr.check.hinf:.4f} | {dtr:.1f} | {wr.result.info.message} |")
    return lines + [""]


if __name__ == "__main__":
    main()
