"""``asedesign tune [PROBLEM.toml] --order 5``: fixed-order controller tuning with exact-delay constraints.

``--start paper|FILE`` tunes a given controller instead of the design's reduced one: the Appendix H
controller of the paper or an ``.npz``/``.toml`` file (:func:`asedesign.controllers.load_controller`).
The chain then runs only up to the synthesis (for ``gamma`` and the full-order reference), the
start's critical delays at ``design.tune_speeds`` take the place of the reduced controller's in
requirement (b) (``tune_margin_factor x`` the start's), and the tuning stage
(:func:`asedesign.pipeline.stages.tuning_stage`, verified on the delay module's loop) runs from it.
The tuned controller is written to ``controller_tuned.npz`` and its record to ``tuning.json`` in
the results folder (not cached).

``--robust N [--robust-seed S] [--robust-spread 0.1]`` (robust tuning, issue 18) adds ``N`` sampled
wings (``EI``, ``GJ``, ``mass``, ``I_alpha`` each scaled by ``1 + U(-spread, spread)``, seeded:
:func:`asedesign.pipeline.robustness.sampled_wings`) at ``V_d`` as extra performance plants at
``tau_d`` (:func:`~asedesign.pipeline.stages.tuning_stage` ``extra_plants``): the worst peak over the
nominal and the sampled wings is minimised, every loop kept stable. ``N = 0`` is the nominal tuning.
The tuned controller is then checked on every sampled wing by the delay module
(:func:`~asedesign.pipeline.robustness.sampled_abscissa`), and ``tuning.json`` records the cases,
those abscissae and the wall times (samples, tuning). Not cached (like ``--start``).
"""
from __future__ import annotations

import sys

from ._common import float_option, int_option
from ._stage import add_common, dump, prepare, run_until

NAME = "tune"
HELP = "fixed-order controller optimisation with exact-delay spectral-abscissa constraints ([design] tune_method)"


def add_arguments(parser) -> None:
    add_common(parser)
    parser.add_argument("--order", type=int_option(1), default=None,
                        help="controller order (default: design.controller_order; with --start: the start's)")
    parser.add_argument("--start", default=None, metavar="paper|FILE",
                        help="start the tuning from this controller instead of the design's reduced one: 'paper' "
                             "(Appendix H) or a .npz/.toml file (A, B, C, D with D = 0; m/s^2 in, rad out, u = K y)")
    parser.add_argument("--robust", type=int_option(0), default=0, metavar="N",
                        help="robust tuning: add N sampled wings (+-spread on EI, GJ, mass, I_alpha) at V_d as extra "
                             "plants (default 0: nominal only)")
    parser.add_argument("--robust-seed", type=int_option(0), default=None, metavar="S",
                        help="random seed of the sampled wings (default 0; needs --robust N >= 1)")
    parser.add_argument("--robust-spread", type=float_option(0.0, strict=True), default=None, metavar="F",
                        help="relative half-width of the factors, in (0, 1) (default 0.1; needs --robust N >= 1)")


def _result(t: dict) -> dict:
    return {"order": t["order"], "critical_delay_s": t["critical_delay_s"], "hinf": t["hinf"],
            "solve_s": t["solve_s"], "status": t["status"], "feasible": t["feasible"],
            "required_critical_delay_s": t.get("required_critical_delay_s"),
            "hinf_full_order_exact_delay": t.get("hinf_full_order_exact_delay"),
            "requirements": t.get("requirements")}


def robust_options(args) -> tuple[int, int, float]:
    """``(N, seed, spread)`` of ``--robust N --robust-seed S --robust-spread F``, checked (InputError
    naming the option) before any heavy work: ``N >= 0`` (0 = nominal only), ``S >= 0``, ``F`` in
    (0, 1); seed and spread need ``N >= 1``."""
    from ..errors import InputError

    n = getattr(args, "robust", 0) or 0
    seed, spread = getattr(args, "robust_seed", None), getattr(args, "robust_spread", None)
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise InputError("--robust", n, "must be an integer >= 0 (0: nominal only)")
    if n == 0:
        for name, v in (("--robust-seed", seed), ("--robust-spread", spread)):
            if v is not None:
                raise InputError(name, v, "needs --robust N with N >= 1 (sampled wings)")
        return 0, 0, 0.1
    seed = 0 if seed is None else seed
    spread = 0.1 if spread is None else float(spread)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError("--robust-seed", seed, "must be an integer >= 0")
    if not (0.0 < spread < 1.0):
        raise InputError("--robust-spread", spread, "must be in (0, 1) (0.1 = +-10 %)")
    return int(n), int(seed), spread


def run(args) -> dict:
    n, seed, spread = robust_options(args)
    if args.start is not None or n:
        return _custom(args, n, seed, spread)
    S = run_until(args, "tuning", tune=True, controller_order=args.order)
    t = S["tuning"]
    args.echo(dump(t))
    return _result(t)


def _start_controller(args, problem):
    """The ``--start`` controller, checked before any heavy work (``None`` without ``--start``)."""
    import numpy as np

    from ..controllers import load_controller
    from ..errors import InputError

    if args.start is None:
        return None
    K0 = load_controller(args.start, problem=problem)
    if args.order is not None and args.order != K0.order:
        raise InputError("--order", args.order, f"must be the --start controller's order {K0.order} (or omitted)")
    if np.any(np.asarray(K0.D) != 0.0):
        raise InputError("--start", str(args.start), "must be strictly proper (D = 0): the tuned controller has "
                         "no feedthrough")
    return K0


def _robust_plants(problem, cache, controller, act, w, design, rho, n, seed, spread):
    """``(sampled wings, their tuning plants at V_d)`` (``(None, ())`` for ``n = 0``)."""
    if not n:
        return None, ()
    from ..pipeline.robustness import cached_dof_gafs, robustness_context, sampled_wings

    print(f"tuning: {n} sampled wings (seed {seed}, +-{100 * spread:g} %) ...", file=sys.stderr, flush=True)
    gafs, _ = cached_dof_gafs(problem, cache)
    ctx = robustness_context(problem, controller, gafs=gafs)
    wings = sampled_wings(ctx, n, seed=seed, spread=spread)
    return wings, wings.plants(act, w, speed=design.speed, rho=rho)


def _custom(args, n: int, seed: int, spread: float) -> dict:
    """``--start`` and/or ``--robust N``: the chain up to the synthesis (``--start``) or the delay
    stage, then the tuning stage from the start (or the reduced controller) with the sampled wings."""
    import dataclasses
    import json
    import time

    import numpy as np

    from ..controllers import COMMANDS

    problem, out = prepare(args, tune=True, **({} if args.start is not None else {"controller_order": args.order}))
    K0 = _start_controller(args, problem)  # checked before any heavy work
    from ..pipeline.cache import Cache
    from ..pipeline.design import run_design
    from ..pipeline.robustness import sampled_abscissa
    from ..pipeline.stages import tuning_stage
    from ..settings import design_settings, weight_settings
    from ..wing.delay import wing_critical_delays
    from ..wing.synthesis import wing_generalized_plant

    design, w = design_settings(problem), weight_settings(problem)
    cache = Cache(out.parent / ".cache", enabled=not getattr(args, "no_cache", False))
    res = run_design(problem, out_dir=out, cache=cache, stop_after="synthesis" if K0 is not None else "delay",
                     figures=False, progress=lambda line: print(line, file=sys.stderr, flush=True),
                     blas_threads=args.blas_threads)
    system, act, rho = res.objects["system"], res.objects["actuators"], problem.flight.rho
    accels = tuple(map(str, system.data.accel_names))
    if K0 is not None:
        K0 = K0.for_inputs(accels)  # the plant's measurement order
        print("tuning: critical delays of the start controller ...", file=sys.stderr, flush=True)
        tc0 = wing_critical_delays(system, act, K0.sys, [float(V) for V in design.tune_speeds], rho).critical_delay_s
        Kstart, Kss = K0, K0.sys
    else:
        tc0, Kstart = res.objects["critical_delays_reduced"], res.objects["controller_reduced"]
        Kss = Kstart
    wings, extra = _robust_plants(problem, cache, Kss, act, w, design, rho, n, seed, spread)
    print(f"tuning: fixed order from {'the reduced controller' if args.start is None else args.start}"
          + (f" with {n} sampled wings" if n else "") + " ...", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    tun = tuning_stage(system, act, lambda V: wing_generalized_plant(system, act, w, V, rho, tau=0.0),
                       res.objects["controller"], Kstart, tc0, float(res.objects["hinf"].gamma_opt), design, rho,
                       extra_plants=extra)
    tun = dataclasses.replace(tun, inputs=accels, outputs=tuple(COMMANDS))
    t = {**tun.summary, "tuning_wall_s": time.perf_counter() - t0}
    if K0 is not None:
        t.update(start=str(args.start), start_order=K0.order)
    if wings is not None:
        tau_d = float(design.tune_delays[0])
        ab = sampled_abscissa(wings.systems, act, tun.controller, speed=design.speed, delay=tau_d, rho=rho)
        t["robust"] = {**wings.summary(), "speed_m_s": float(design.speed), "delay_s": tau_d,
                       # null: a root not resolved (unverified, counted as not stable)
                       "abscissa_tau_d": [float(a) if np.isfinite(a) else None for a in ab],
                       "all_stable": bool(np.all(ab < 0))}
    np.savez(out / "controller_tuned.npz", **tun.signal_arrays())
    (out / "tuning.json").write_text(json.dumps(t, indent=2, default=str), encoding="utf-8")
    args.echo(dump(t))
    r = {**_result(t), "tuning_wall_s": t["tuning_wall_s"]}
    if K0 is not None:
        r.update(start=str(args.start), critical_delay_start_s=t["critical_delay_before_s"])
    if wings is not None:
        r["robust"] = t["robust"]
    return r
