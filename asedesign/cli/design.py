"""``asedesign design [PROBLEM.toml]``: the whole design chain -> ``results/<problem>/``.

Runs :func:`asedesign.pipeline.design.run_design` with a progress display on stderr and
prints the headline table (or the JSON summary with ``--json``).
"""
from __future__ import annotations

import sys
from pathlib import Path

from ._common import load, output_dir

NAME = "design"
HELP = "run the whole design chain on a problem and write results/<problem>/ (summary, models, figures, report)"


def add_arguments(parser) -> None:
    parser.add_argument("--no-cache", action="store_true",
                        help="recompute every cached stage (GAF, RFA, synthesis, reduction, delay, tuning)")
    parser.add_argument("--cache-dir", default=None, help="stage cache folder (default: results/.cache)")
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")


def run(args) -> dict:
    from ..errors import InputError
    from ..pipeline.cache import Cache
    from ..pipeline.design import run_design

    problem = load(args)
    out = output_dir(args, problem.name)
    cache_dir = Path(args.cache_dir) if args.cache_dir else out.parent / ".cache"
    if cache_dir.exists() and not cache_dir.is_dir():
        raise InputError("--cache-dir", str(cache_dir), "must be a folder (a file of that name exists)")
    cache = Cache(cache_dir, enabled=not args.no_cache)
    res = run_design(problem, out_dir=out, cache=cache, figures=not args.no_figures, blas_threads=args.blas_threads,
                     progress=lambda line: print(line, file=sys.stderr, flush=True))
    args.echo((out / "report.md").read_text(encoding="utf-8"))
    args.echo(f"results: {out}")
    return res.summary
