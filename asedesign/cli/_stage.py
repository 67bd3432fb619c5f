"""Shared body of the stage commands (synthesize, delay, tune, reduce): run the chain up to a stage.

Command-line settings reach the pipeline as data: :meth:`asedesign.problem.Problem.with_overrides`
returns a new, validated problem with some ``[design]`` keys changed (the problem file is never
rewritten).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ._common import load, output_dir


def add_common(parser) -> None:
    """``--riccati`` / ``--lmi`` (mutually exclusive) and ``--no-cache``."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--riccati", action="store_const", dest="synthesis", const="riccati", default=None,
                       help="synthesize with control.hinfsyn (fast; same certificate)")
    group.add_argument("--lmi", action="store_const", dest="synthesis", const="lmi",
                       help="synthesize with the LMI (cvxpy + Clarabel; minutes on the wing)")
    parser.add_argument("--no-cache", action="store_true", help="recompute the cached stages")


def design_overrides(args, **more) -> dict:
    """The ``[design]`` keys the options change (``None`` = not given, so the file's value stays)."""
    over = {"synthesis": getattr(args, "synthesis", None), **more}
    return {k: v for k, v in over.items() if v is not None}


def prepare(args, **design):
    """``(problem with the overrides, output folder)``: everything checked before any heavy work."""
    problem = load(args).with_overrides(design=design_overrides(args, **design))
    return problem, output_dir(args, problem.name)


def run_until(args, stage: str, *, problem=None, out: Path | None = None, **design) -> dict:
    """Run the design chain up to ``stage`` and return its summary.

    ``design`` are ``[design]`` keys to override (e.g. ``delay_speeds=(20.0, 21.0)``).
    """
    from ..pipeline.cache import Cache
    from ..pipeline.design import run_design

    if problem is None:
        problem, out = prepare(args, **design)
    cache = Cache(out.parent / ".cache", enabled=not getattr(args, "no_cache", False))
    res = run_design(problem, out_dir=out, cache=cache, stop_after=stage,
                     progress=lambda line: print(line, file=sys.stderr, flush=True),
                     blas_threads=args.blas_threads)
    return res.summary


def dump(obj) -> str:
    return json.dumps(obj, indent=2, default=str)
