"""``asedesign montecarlo [PROBLEM.toml] --samples N [--dask]``: robustness to +-10 % stiffness and mass.

Designs the controller (the chain up to the reduction, from the cache when it is warm) or reads
one with ``--controller K.npz``, then samples ``EI``, ``GJ``, ``mass`` and ``I_alpha`` (one factor
each, uniform in ``1 +- spread``) and evaluates every sample in parallel: open-loop p-k flutter
speed and the spectral abscissa of the delayed closed loop at the design speed and delay (or
``--speeds`` x ``--delays``). Writes ``montecarlo.json`` and ``montecarlo.png``.
"""
from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from ._common import float_option, int_option, load, load_statespace, output_dir

NAME = "montecarlo"
HELP = "Monte-Carlo robustness of the design to +-10 percent stiffness and mass (local processes or --dask)"


def add_arguments(parser) -> None:
    parser.add_argument("--samples", type=int_option(1), default=20, help="number of samples (default 20)")
    parser.add_argument("--spread", type=float_option(0.0, maximum=0.9), default=0.1, help="relative half-width of the factors (default 0.1)")
    parser.add_argument("--seed", type=int_option(0), default=0, help="random seed (default 0)")
    parser.add_argument("--parameters", nargs="+", default=None, metavar="P", choices=("EI", "GJ", "mass", "I_alpha"),
                        help="scaled properties among EI GJ mass I_alpha (default all)")
    parser.add_argument("--speeds", type=float_option(0.0, strict=True), nargs="+", default=None, help="closed-loop speeds [m/s] (default V_d)")
    parser.add_argument("--delays", type=float_option(0.0), nargs="+", default=None, help="closed-loop delays [s] (default tau_d)")
    parser.add_argument("--controller", default=None,
                        help="controller .npz with A, B, C, D, or 'paper' (Appendix H) / a controller .toml "
                             "(default: the design's reduced controller)")
    parser.add_argument("--workers", type=int_option(1), default=None, help="worker processes (default: CPU count)")
    parser.add_argument("--dask", action="store_true", help="evaluate on a dask.distributed LocalCluster")
    parser.add_argument("--scheduler", default=None, help="address of a running dask scheduler (implies --dask)")
    parser.add_argument("--no-cache", action="store_true", help="recompute the GAFs")
    parser.add_argument("--no-figures", action="store_true", help="skip the figure")


def _controller(args, problem, cache):
    if args.controller:
        if args.controller == "paper" or str(args.controller).endswith(".toml"):
            from ..controllers import load_controller  # inputs in the problem's accelerometer order

            Kp = load_controller(args.controller, problem=problem)
            return Kp.arrays(), f"{args.controller} ({Kp.source})"
        K = load_statespace(args.controller, "--controller")
        return (K.A, K.B, K.C, K.D), str(args.controller)
    from ..pipeline.design import run_design

    with tempfile.TemporaryDirectory() as tmp:
        run = run_design(problem, out_dir=Path(tmp) / problem.name, cache=cache, figures=False, stop_after="reduction",
                         progress=lambda line: print(line, file=sys.stderr, flush=True),
                         blas_threads=args.blas_threads)
        return run.objects["controller_reduced"], "design: reduced controller"


def run(args) -> dict:
    from ..pipeline.cache import Cache
    from ..pipeline.figures import montecarlo_figure
    from ..pipeline.robustness import (
        PARAMETERS,
        cached_dof_gafs,
        monte_carlo_study,
        robustness_context,
    )
    from ._common import figure_backend

    if args.dask or args.scheduler:  # before any computation: a missing dask is one line, not a traceback
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            from ..errors import MissingDependencyError

            raise MissingDependencyError("dask[distributed]", "montecarlo --dask/--scheduler",
                                         "run without --dask: local processes") from None
    problem = load(args)
    out = output_dir(args, problem.name)
    cache = Cache(out.parent / ".cache", enabled=not args.no_cache)
    K, ksrc = _controller(args, problem, cache)
    gafs, hit = cached_dof_gafs(problem, cache)
    ctx = robustness_context(problem, K, speeds=args.speeds, delays=args.delays, gafs=gafs)
    params = tuple(args.parameters) if args.parameters else PARAMETERS
    print(f"montecarlo: {args.samples} samples of {', '.join(params)} +-{100 * args.spread:g} %, "
          f"controller: {ksrc}, DOF GAFs {'cached' if hit else 'computed'}", file=sys.stderr, flush=True)
    if args.dask or args.scheduler:
        import logging

        from dask.distributed import Client, LocalCluster

        if not getattr(args, "verbose", 0):  # the cluster's start/stop messages only with -v
            logging.getLogger("distributed").setLevel(logging.WARNING)

        if args.scheduler:
            with Client(args.scheduler) as client:
                res = monte_carlo_study(ctx, args.samples, spread=args.spread, seed=args.seed, parameters=params,
                                        executor=client)
        else:
            with LocalCluster(n_workers=2 if args.workers is None else args.workers, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster, Client(cluster) as client:
                res = monte_carlo_study(ctx, args.samples, spread=args.spread, seed=args.seed, parameters=params,
                                        executor=client)
    else:
        res = monte_carlo_study(ctx, args.samples, spread=args.spread, seed=args.seed, parameters=params,
                                max_workers=args.workers)
    summary = {"problem": problem.name, "controller": ksrc, "spread": args.spread, "seed": args.seed, **res.to_dict()}
    path = out / "montecarlo.json"
    from ..pipeline.cache import atomic_write_text

    atomic_write_text(path, json.dumps(summary, indent=2, default=float) + "\n")
    summary["file"] = str(path)
    if not args.no_figures:
        import io

        from ..pipeline.cache import atomic_write_bytes

        figure_backend()
        buf = io.BytesIO()
        montecarlo_figure(res).savefig(buf, format="png", dpi=110)
        atomic_write_bytes(out / "montecarlo.png", buf.getvalue())
        summary["figure"] = str(out / "montecarlo.png")
    st = res.flutter_speed_stats()
    args.echo(f"{problem.name}: {len(res.cases)} samples ({', '.join(params)} +-{100 * args.spread:g} %), "
              f"{res.seconds:.1f} s on {res.executor}")
    if st.get("n"):
        args.echo(f"open-loop flutter speed [m/s]: nominal {res.nominal.flutter_speed_m_s:.3f}, "
                  f"min {st['min']:.3f}, mean {st['mean']:.3f}, max {st['max']:.3f}, std {st['std']:.3f} "
                  f"({st['n']} of {len(res.cases)} flutter in range)")
    args.echo(f"closed loop at V = {', '.join(f'{v:g}' for v in res.speeds)} m/s, tau = "
              f"{', '.join(f'{t:g}' for t in res.delays)} s: stable in {100 * res.fraction_stable:.1f} % of the samples; "
              f"max Re(lambda) from {np.min(res.abscissa):.4g} to {np.max(res.abscissa):.4g} 1/s "
              f"(nominal {np.max(res.nominal.abscissa):.4g}); all roots verified: {bool(np.all(res.verified))}")
    args.echo(f"results: {path}")
    return summary
