#!/usr/bin/env python
"""Robust tuning of the seed wing (issue 18, item 4): nominal-only against 8 sampled wings + nominal.

Two fixed-order controllers, both tuned by the pipeline's tuning stage
(:func:`asedesign.pipeline.stages.tuning_stage`, the engine of ``asedesign tune``) from the design's
reduced controller with the design's requirements (a)-(c):

* **nominal**: the nominal wing only (what ``asedesign design`` / ``asedesign tune`` deliver);
* **robust**: the same plus ``--n-tune`` sampled wings (``EI``, ``GJ``, ``mass``, ``I_alpha`` each
  scaled by ``1 + U(-spread, spread)``, seed ``--tune-seed``) at ``V_d`` as extra performance plants
  at ``tau_d`` (``asedesign tune --robust 8``).

Both are then evaluated on the same ``--n-test`` **fresh** sampled wings (seed ``--test-seed``, none
of them a tuning wing) at ``V_d`` and ``tau_d``: spectral abscissa of the exact delayed loop
(:func:`asedesign.pipeline.robustness.sampled_abscissa`: ``rightmost_roots``, Newton-polished; an
unresolved root is NaN and counted as a failure) and the critical delay at ``V_d`` of every sample
(``wing_critical_delays``; 0 when the delay-free loop is unstable, so a sample stable at ``tau_d``
with ``tau_c <= tau_d`` is stable only in a delay window). For the failing samples the factors and the
open-loop p-k flutter speed are reported (:func:`~asedesign.pipeline.robustness.evaluate_case`).
Also reported: tuning wall times, the certified exact-delay H-infinity at ``V_d`` (nominal wing;
``tuning.delayed.certified_peak``) and the first critical delays at the tune speeds (crossing
method), both independent of the optimiser.

    OMP_NUM_THREADS=1 nice -n 10 python scripts/robust_wing.py [--n-test 200] [--workers 2]

Writes ``benchmarks/robust_wing.md`` and ``benchmarks/robust_wing.json``. The design chain up to the
delay stage and the DOF-level GAFs come from the digest-checked cache (``--cache-dir``); the 200
sampled systems are rebuilt on every run (about 3 s each).
"""
from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import logging
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
log = logging.getLogger("robust_wing")


def seed_wing_chain(cache):
    """The seed wing's design chain up to the delay stage: ``(problem, run objects, seconds)``."""
    from asedesign.pipeline.design import run_design
    from asedesign.problem import load_problem

    prob = load_problem()
    t = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        run = run_design(prob, out_dir=Path(tmp) / "seed_wing", cache=cache, figures=False, stop_after="delay")
    return prob, run.objects, time.perf_counter() - t


def tune(o, prob, extra=()):
    """The tuning stage from the reduced controller (``extra``: sampled-wing plants): ``(Tuning, s)``."""
    from asedesign.pipeline.stages import tuning_stage
    from asedesign.settings import design_settings, weight_settings
    from asedesign.wing.synthesis import wing_generalized_plant

    d, w, rho = design_settings(prob), weight_settings(prob), prob.flight.rho
    system, act = o["system"], o["actuators"]
    t = time.perf_counter()
    tun = tuning_stage(system, act, lambda V: wing_generalized_plant(system, act, w, V, rho, tau=0.0),
                       o["controller"], o["controller_reduced"], o["critical_delays_reduced"],
                       float(o["hinf"].gamma_opt), d, rho, extra_plants=tuple(extra))
    return tun, time.perf_counter() - t


def independent_checks(tun, o, prob):
    """Certified exact-delay H-inf at (V_d, tau_d) on the nominal wing and critical delays at the tune speeds."""
    from asedesign.settings import design_settings, weight_settings
    from asedesign.tuning.delayed import certified_peak
    from asedesign.tuning.fixed_order import closed_loop
    from asedesign.wing.delay import wing_critical_delays
    from asedesign.wing.tuning import wing_tuning_plant

    d, w, rho = design_settings(prob), weight_settings(prob), prob.flight.rho
    tau_d = float(d.tune_delays[0])
    P = wing_tuning_plant(o["system"], o["actuators"], w, float(d.speed), rho)
    h = float(certified_peak(closed_loop(P, tun.A, tun.B, tun.C, tun.D, tau_d)).value)
    speeds = [float(V) for V in d.tune_speeds]
    tc = wing_critical_delays(o["system"], o["actuators"], tun.controller, speeds, rho).critical_delay_s
    return {"hinf_certified_V_d": h, "critical_delay_s": {f"{V:g}": float(tc[V]) for V in speeds}}


def failures(ctx, cases, ab, label):
    """Factors, abscissa and open-loop flutter speed of every failing (or unverified) sample."""
    from asedesign.pipeline.robustness import evaluate_case

    out = []
    for i in np.flatnonzero(~(ab < 0)):
        r = evaluate_case(ctx, cases[i])
        out.append({"controller": label, "index": int(i), "factors": dict(cases[i]),
                    "abscissa": None if not np.isfinite(ab[i]) else float(ab[i]),
                    "flutter_speed_m_s": r.flutter_speed_m_s, "flutter_frequency_hz": r.flutter_frequency_hz})
    return out


def stats(ab):
    ok = ab < 0
    return {"n": int(ab.size), "stable": int(np.sum(ok)), "fraction_stable": float(np.mean(ok)),
            "unverified": int(np.sum(~np.isfinite(ab))),
            "worst_abscissa": float(np.nanmax(ab)) if np.any(np.isfinite(ab)) else None,
            "median_abscissa": float(np.nanmedian(ab)) if np.any(np.isfinite(ab)) else None}


def delay_margins(systems, actuators, controller, cases, *, speed, tau_d, rho):
    """Critical delay at ``speed`` of every sample (end of the stable delay interval from 0: 0 when the
    delay-free loop is unstable) and a summary: a loop stable at ``tau_d`` but with ``tau_c <= tau_d``
    is stable only in a delay window away from 0 (a smaller delay destabilises it)."""
    from asedesign.wing.delay import wing_critical_delays

    tc = np.array([wing_critical_delays(s, actuators, controller, [speed], rho).critical_delay_s[speed]
                   for s in systems])
    low = np.flatnonzero(~(tc > tau_d))
    F = np.array([[c[p] for p in cases[0]] for c in cases]) if len(cases) else np.zeros((0, 0))
    fin = np.isfinite(tc)  # inf: stable for every delay up to tau_max
    corr = {p: float(np.corrcoef(F[fin, j], tc[fin])[0, 1]) if fin.sum() > 2 and np.ptp(tc[fin]) > 0 else None
            for j, p in enumerate(cases[0])}
    return [float(t) for t in tc], {"n_tau_c_le_tau_d": int(low.size), "n_tau_c_zero": int(np.sum(tc == 0)),
                                    "indices_tau_c_le_tau_d": [int(i) for i in low], "min_tau_c": float(np.min(tc)),
                                    "median_tau_c": float(np.median(tc)), "corr_tau_c_factor": corr}


def margins_text(R, args):
    """Report lines of the per-sample critical delays at V_d (empty for a record without them)."""
    if "test_delay_margin" not in R["nominal"]:
        return []
    L = [f"Critical delay at V_d of every fresh sample (`wing_critical_delays`: end of the stable delay interval "
         f"from 0; 0 = the delay-free loop is unstable). A sample stable at tau_d = {R['tau_d']:g} s with "
         "tau_c <= tau_d is stable only in a delay window (a smaller delay destabilises it):", ""]
    for name in ("nominal", "robust"):
        m = R[name]["test_delay_margin"]
        corr = ", ".join(f"{p} {v:+.2f}" for p, v in m["corr_tau_c_factor"].items() if v is not None)
        L.append(f"- {name}: tau_c min {m['min_tau_c']:.4f} s, median {m['median_tau_c']:.4f} s; tau_c <= tau_d on "
                 f"{m['n_tau_c_le_tau_d']}/{args.n_test} (tau_c = 0 on {m['n_tau_c_zero']}); correlation of tau_c "
                 f"with the factors: {corr}")
    return L + [""]


def requirements_text(req):
    """``met`` / ``NOT met`` of the tuning stage's requirements (a), (b), (c)."""
    keys = ("a_stable_at_tau_d", "b_critical_delay", "c_hinf_within_factor")
    return " / ".join("met" if req.get(k) else "NOT met" for k in keys)


def report(R, args, path_md: Path):
    n, c = R["nominal"], R["robust"]
    L = ["# Robust tuning of the seed wing (issue 18, item 4)", "",
         f"Run {R['date']}, `python scripts/robust_wing.py --n-tune {args.n_tune} --tune-seed {args.tune_seed} "
         f"--n-test {args.n_test} --test-seed {args.test_seed} --spread {args.spread}`, OMP threads "
         f"{R.get('omp_threads', os.environ.get('OMP_NUM_THREADS'))}, {args.workers} worker process(es), load "
         f"average at start {R['load_average']:.1f} on {R.get('cpu_count', os.cpu_count())} cores (machine shared "
         "with other jobs: the times are inflated).",
         "",
         f"Seed wing, V_d = {R['V_d']:g} m/s, tau_d = {R['tau_d']:g} s (exact delay). Sampled wings: EI, GJ, mass, "
         f"I_alpha each scaled by 1 + U(-{args.spread:g}, {args.spread:g}) (one factor per property for the whole "
         f"span; modes, projected DLM GAFs, RFA and plant rebuilt per sample). Both controllers: the tuning stage "
         f"of `asedesign tune` from the reduced {R['order_start']}-state controller, same requirements; robust = "
         f"`asedesign tune --robust {args.n_tune} --robust-seed {args.tune_seed}` ({args.n_tune} sampled wings at "
         f"V_d as extra performance plants at tau_d). Test set: {args.n_test} fresh samples, seed {args.test_seed}, "
         f"none equal to a tuning sample (closest factor distance {R['min_distance_test_to_tune']:.3g}). Stable = "
         "spectral abscissa of the exact delayed loop at (V_d, tau_d) < 0 (`sampled_abscissa`: rightmost roots, "
         "Newton-polished); an unresolved root counts as a failure.", "",
         "| controller | stable on the fresh samples | unverified | worst abscissa [1/s] | median abscissa [1/s] | "
         "nominal abscissa [1/s] | H-inf at V_d (certified) | tau_c at " + ", ".join(R["tune_speeds"])
         + " m/s [s] | requirements (a) / (b) / (c) | tuning wall time [s] |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for name, e in (("nominal only", n), (f"robust ({args.n_tune} + nominal)", c)):
        s = e["test"]
        L.append(f"| {name} | {s['stable']}/{s['n']} = {100 * s['fraction_stable']:.1f} % | {s['unverified']} | "
                 f"{s['worst_abscissa']:.4g} | {s['median_abscissa']:.4g} | {e['abscissa_nominal']:.4g} | "
                 f"{e['hinf_certified_V_d']:.4f} | "
                 + " / ".join(f"{e['critical_delay_s'][v]:.4f}" for v in R["tune_speeds"])
                 + f" | {requirements_text(e['requirements'])} | {e['tuning_wall_s']:.1f} |")
    L += ["", f"Robust controller on its {args.n_tune} tuning wings (tuning module's check): abscissa "
          + ", ".join(f"{a:.4g}" for a in c["train_abscissa"]) + "; peak "
          + ", ".join(f"{h:.4f}" for h in c["train_hinf"]) + ".", "",
          f"Sampled systems: {args.n_tune} tuning wings {R['train_samples_s']:.1f} s, {args.n_test} test wings "
          f"{R['test_samples_s']:.1f} s ({args.workers} worker process(es)); chain up to the delay stage "
          f"{R['chain_s']:.1f} s (DLM GAFs and RFA from the cache when present, the control stages recomputed).", "",
          "Requirements of the tuning stage (same for both): (a) stable at tau_d at every check speed, (b) critical "
          "delay >= the margin factor x the reduced controller's at the tune speeds, (c) nominal H-inf at V_d <= "
          f"{R['nominal']['requirements'].get('c_bound', float('nan')):.4f} (tune_hinf_factor x gamma). The robust "
          "tuning minimises the worst peak over the nominal and the sampled wings, not the nominal peak.", "",
          *margins_text(R, args), "Failing samples (factors, abscissa, open-loop p-k flutter speed):", ""]
    fails = n["failures"] + c["failures"]
    if not fails:
        L.append("- none")
    for f in fails:
        fac = ", ".join(f"{k} {v:.4f}" for k, v in f["factors"].items())
        ab = "unverified" if f["abscissa"] is None else f"{f['abscissa']:.4g} 1/s"
        L.append(f"- {f['controller']}: sample {f['index']} ({fac}): abscissa {ab}, open-loop flutter "
                 f"{f['flutter_speed_m_s']:.3f} m/s / {f['flutter_frequency_hz']:.3f} Hz")
    L += ["", f"Must-show (>= 99 % of the {args.n_test} fresh samples stable with the robust controller): "
          f"**{'met' if c['test']['fraction_stable'] >= 0.99 else 'NOT met'}** "
          f"({100 * c['test']['fraction_stable']:.1f} %; nominal-only {100 * n['test']['fraction_stable']:.1f} %).", ""]
    text = "\n".join(L) + "\n"
    path_md.parent.mkdir(parents=True, exist_ok=True)
    path_md.write_text(text, encoding="utf-8")
    return text


def parse(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n-tune", type=int, default=8, help="sampled wings in the robust tuning (default 8)")
    ap.add_argument("--tune-seed", type=int, default=0)
    ap.add_argument("--n-test", type=int, default=200, help="fresh samples of the evaluation (default 200)")
    ap.add_argument("--test-seed", type=int, default=1)
    ap.add_argument("--spread", type=float, default=0.1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--cache-dir", default=str(REPO / "results" / ".cache"))
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "robust_wing.md"))
    ap.add_argument("--save-controllers", default=None, metavar="DIR",
                    help="also write each tuned controller to DIR/<name>.npz as soon as it is tuned")
    ap.add_argument("--from-json", default=None, metavar="FILE",
                    help="only rewrite --out from a JSON record of an earlier run (its options are taken from the "
                         "record when it has them, otherwise give the run's options)")
    args = ap.parse_args(argv)
    if args.tune_seed == args.test_seed:
        ap.error("--test-seed must differ from --tune-seed (fresh samples)")
    return args


def main(argv=None):
    args = parse(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    if args.from_json:
        R = json.loads(Path(args.from_json).read_text(encoding="utf-8"))
        for k, v in R.get("options", {}).items():
            setattr(args, k, v)
        print(report(R, args, Path(args.out)))
        return R
    from asedesign.pipeline.cache import Cache
    from asedesign.pipeline.robustness import (
        cached_dof_gafs,
        robustness_context,
        sample_cases,
        sampled_abscissa,
        sampled_systems,
        sampled_wings,
    )
    from asedesign.settings import design_settings, weight_settings

    R = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "load_average": os.getloadavg()[0],
         "cpu_count": os.cpu_count(), "omp_threads": os.environ.get("OMP_NUM_THREADS"),
         "options": {k: getattr(args, k) for k in ("n_tune", "tune_seed", "n_test", "test_seed", "spread", "workers")}}
    cache = Cache(Path(args.cache_dir))
    prob, o, R["chain_s"] = seed_wing_chain(cache)
    d, w, rho = design_settings(prob), weight_settings(prob), prob.flight.rho
    Vd, tau_d = float(d.speed), float(d.tune_delays[0])
    R.update(V_d=Vd, tau_d=tau_d, tune_speeds=[f"{float(V):g}" for V in d.tune_speeds],
             order_start=int(np.asarray(o["controller_reduced"].A).shape[0]))
    gafs, hit = cached_dof_gafs(prob, cache)
    ctx = robustness_context(prob, o["controller_reduced"], gafs=gafs)
    log.info("chain %.1f s, DOF GAFs %s", R["chain_s"], "cached" if hit else "computed")
    train = sampled_wings(ctx, args.n_tune, spread=args.spread, seed=args.tune_seed, max_workers=args.workers)
    R["train_samples_s"] = train.seconds
    test_cases = sample_cases(args.n_test, spread=args.spread, seed=args.test_seed)
    F = lambda cs: np.array([[c[p] for p in train.cases[0]] for c in cs])  # noqa: E731
    dist = np.min(np.max(np.abs(F(test_cases)[:, None, :] - F(train.cases)[None, :, :]), axis=2))
    if not dist > 0:
        raise SystemExit("a test sample equals a tuning sample: choose another --test-seed")
    R["min_distance_test_to_tune"] = float(dist)
    t = time.perf_counter()
    test_sys = sampled_systems(ctx, test_cases, max_workers=args.workers)
    R["test_samples_s"] = time.perf_counter() - t
    log.info("%d test systems in %.1f s", len(test_sys), R["test_samples_s"])
    runs = {}
    for name, extra in (("nominal", ()), ("robust", train.plants(o["actuators"], w, speed=Vd, rho=rho))):
        runs[name] = tune(o, prob, extra)
        log.info("%s tuning %.1f s: H-inf %s", name, runs[name][1], runs[name][0].summary["hinf"])
        if args.save_controllers:
            Path(args.save_controllers).mkdir(parents=True, exist_ok=True)
            np.savez(Path(args.save_controllers) / f"{name}.npz", **runs[name][0].signal_arrays())
    for name, (tun, secs) in runs.items():
        ab = sampled_abscissa(test_sys, o["actuators"], tun.controller, speed=Vd, delay=tau_d, rho=rho)
        ab0 = sampled_abscissa([o["system"]], o["actuators"], tun.controller, speed=Vd, delay=tau_d, rho=rho)[0]
        tc, margin = delay_margins(test_sys, o["actuators"], tun.controller, test_cases, speed=Vd, tau_d=tau_d,
                                   rho=rho)
        S = tun.summary
        R[name] = {"test_tau_c_V_d": tc, "test_delay_margin": margin, "tuning_wall_s": secs, "solve_s": S["solve_s"],
                   "status": S["status"], "order": S["order"],
                   "hinf_tuning_check": S["hinf"][0], "requirements": S["requirements"], "abscissa_nominal": float(ab0),
                   **independent_checks(tun, o, prob), "test": stats(ab),
                   "test_abscissa": [float(a) if np.isfinite(a) else None for a in ab],
                   "failures": failures(ctx, test_cases, ab, name),
                   "controller": {"A": tun.A.tolist(), "B": tun.B.tolist(), "C": tun.C.tolist(), "D": tun.D.tolist()}}
        if "extra_plants" in S:
            R[name].update(train_abscissa=S["extra_plants"]["abscissa_tau_d"], train_hinf=S["extra_plants"]["hinf"])
        log.info("%s: %s", name, R[name]["test"])
    R["train_cases"], R["test_cases"] = list(train.cases), test_cases
    text = report(R, args, Path(args.out))
    Path(args.out).with_suffix(".json").write_text(json.dumps(R, indent=1, default=float) + "\n", encoding="utf-8")
    print(text)
    return R


if __name__ == "__main__":
    main()
