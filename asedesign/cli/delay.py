"""``asedesign delay [PROBLEM.toml] --speeds 20 21 22 23``: critical delays of the reduced controller (fig. 13).

``--controller paper|FILE`` analyses a given controller instead (the Appendix H controller of the
paper, or an ``.npz``/``.toml`` file, see :func:`asedesign.controllers.load_controller`): the chain
runs only up to the plant, then the critical delays of the eq. (47) loop are computed per speed.
"""
from __future__ import annotations

import sys

from ._common import float_option
from ._stage import add_common, dump, prepare, run_until

NAME = "delay"
HELP = "critical delays of the delayed closed loop (eq. 47) with the reduced controller, and simulations"


def add_arguments(parser) -> None:
    add_common(parser)
    parser.add_argument("--speeds", type=float_option(0.0, strict=True), nargs="+", default=None,
                        help="speeds [m/s] (default: design.delay_speeds)")
    parser.add_argument("--controller", default=None, metavar="paper|FILE",
                        help="analyse this controller instead of the design's reduced one: 'paper' (Appendix H) "
                             "or a .npz/.toml file (A, B, C, D; m/s^2 in, rad out, u = K y)")


def run(args) -> dict:
    speeds = None if args.speeds is None else tuple(args.speeds)
    if args.controller is not None:
        return _given_controller(args, speeds)
    S = run_until(args, "delay", delay_speeds=speeds)
    d = S["delay"]
    args.echo(dump(d))
    return {"critical_delay_s": d["critical_delay_s"], "critical_delay_full_order_s": d["critical_delay_full_order_s"],
            "simulations": {k: v for k, v in d.items() if k.startswith("simulations")}}


def _given_controller(args, speeds) -> dict:
    from ..controllers import load_controller
    from ..wing.delay import wing_critical_delays
    from ..pipeline.cache import Cache
    from ..pipeline.design import run_design
    from ..settings import actuator_settings

    problem, out = prepare(args)
    K = load_controller(args.controller, problem=problem)  # checked before any heavy work
    speeds = speeds if speeds is not None else tuple(problem.design.delay_speeds)
    cache = Cache(out.parent / ".cache", enabled=not getattr(args, "no_cache", False))
    res = run_design(problem, out_dir=out, cache=cache, stop_after="plant",
                     progress=lambda line: print(line, file=sys.stderr, flush=True),
                     blas_threads=args.blas_threads)
    study = wing_critical_delays(res.objects["system"], actuator_settings(problem).system(), K.sys, speeds,
                                 problem.flight.rho)
    tc = study.critical_delay_s
    out_d = {"controller": str(args.controller), "controller_order": K.order,
             "speeds_m_s": list(speeds),
             "critical_delay_s": {f"{V:g}": float(tc[V]) for V in speeds},
             "stable_without_delay": {f"{V:g}": bool(tc[V] > 0) for V in speeds},
             "verified": {f"{V:g}": bool(r.verified) for V, r in zip(speeds, study.results)}}
    args.echo(dump(out_d))
    return out_d
