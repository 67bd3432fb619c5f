"""Benchmark of the README's main command ``asedesign design`` (seed wing): cold and warm cache.

Usage::

    python scripts/bench_pipeline.py                      # cold, warm-GAF, warm runs
    python scripts/bench_pipeline.py --runs cold warm     # a selection
    python scripts/bench_pipeline.py --out benchmarks/pipeline.md

The package (``asedesign/``, without ``__pycache__``) is copied to a new temporary folder, so each
run starts like a fresh clone: no byte code, an empty ``results/`` and an empty cache. The
command runs there as a subprocess, ``python -m asedesign design``, writing
``results/seed_wing/`` and its cache ``results/.cache``. Runs:

* ``cold``: empty cache (the fresh-clone case; goal <= 3 min on the 2-core machine);
* ``warm-gaf``: only the GAF cache entry kept: the RFA
  and everything after it (synthesis, reduction, delay, tuning) is recomputed, as after a change
  of the RFA or design settings;
* ``warm``: every cache entry kept (a rerun with unchanged inputs: GAF, RFA, synthesis,
  reduction, delay and tuning come from the cache).

Per-stage timings come from each run's ``summary.json``; peak memory from ``getrusage`` of the
child. Prints a table and writes it to ``benchmarks/pipeline.md``. Times are wall-clock on the
current machine (a shared machine inflates them).
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RUNS = ("cold", "warm-gaf", "warm")


def fresh_tree(dst: Path) -> Path:
    """Copy the package (no byte code) and the problem files into ``dst``."""
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(REPO / "asedesign", dst / "asedesign", ignore=ignore)
    if (REPO / "problems").is_dir():
        shutil.copytree(REPO / "problems", dst / "problems", ignore=ignore)
    return dst


def run_design(tree: Path, *, timeout: float) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"),
               OPENBLAS_NUM_THREADS=os.environ.get("OPENBLAS_NUM_THREADS", "1"), MPLBACKEND="Agg",
               PYTHONPATH=str(tree))
    cmd = [sys.executable, "-m", "asedesign", "design"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, timeout=timeout, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    summary_path = tree / "results" / "seed_wing" / "summary.json"
    out = {"wall_s": wall, "rc": proc.returncode, "stderr": proc.stderr,
           "cpu_s": (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime),
           "peak_mb": after.ru_maxrss / 1024.0}
    if proc.returncode == 0 and summary_path.is_file():
        s = json.loads(summary_path.read_text())
        out["stages"] = [(st["name"], st["seconds"], st["cached"]) for st in s["stages"]]
        out["n_figures"] = len(list((tree / "results" / "seed_wing").glob("*.png")))
        out["flutter_speed_m_s"] = s.get("pk_flutter", {}).get("flutter_speed_m_s")
    return out


def prune_cache(tree: Path, keep: tuple[str, ...]) -> list[str]:
    """Keep only cache entries whose name starts with one of ``keep``; also remove old results."""
    cache = tree / "results" / ".cache"
    kept = []
    for f in cache.glob("*.npz"):
        if f.name.startswith(keep):
            kept.append(f.name)
        else:
            f.unlink()
    shutil.rmtree(tree / "results" / "seed_wing", ignore_errors=True)
    return kept


def table(results: dict) -> str:
    names = []
    for r in results.values():
        for n, _, _ in r.get("stages", []):
            if n not in names:
                names.append(n)
    head = "| stage | " + " | ".join(results) + " |"
    lines = [head, "|---|" + "---:|" * len(results)]
    for n in names:
        cells = []
        for r in results.values():
            d = {a: (b, c) for a, b, c in r.get("stages", [])}
            cells.append(f"{d[n][0]:.1f}{' (cached)' if d[n][1] else ''}" if n in d else "—")
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    lines.append("| **sum of stages** | " + " | ".join(f"{sum(b for _, b, _ in r.get('stages', [])):.1f}"
                                                   for r in results.values()) + " |")
    lines.append("| **wall time of the command** (incl. start-up, imports, report) | "
                 + " | ".join(f"**{r['wall_s']:.1f}**" for r in results.values()) + " |")
    lines.append("| CPU time (user + system) | " + " | ".join(f"{r['cpu_s']:.1f}" for r in results.values()) + " |")
    lines.append("| peak memory [MB] | " + " | ".join(f"{r['peak_mb']:.0f}" for r in results.values()) + " |")
    lines.append("| figures written | " + " | ".join(str(r.get("n_figures", "—")) for r in results.values()) + " |")
    lines.append("| exit code | " + " | ".join(str(r["rc"]) for r in results.values()) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", nargs="+", choices=RUNS, default=list(RUNS))
    ap.add_argument("--timeout", type=float, default=900.0, help="limit per run [s]")
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "pipeline.md"))
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder")
    args = ap.parse_args(argv)
    # terminated (e.g. by bench_all's time limit): unwind, so the temporary folder is removed
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    tmp = Path(tempfile.mkdtemp(prefix="asedesign-pipeline-"))
    results = {}
    load = os.getloadavg()
    try:
        tree = fresh_tree(tmp / "clone")
        order = [r for r in RUNS if r in args.runs]
        for i, name in enumerate(order):
            if name == "warm-gaf":
                if i == 0:  # needs a GAF entry: make one with a cold run first (not reported)
                    run_design(tree, timeout=args.timeout)
                prune_cache(tree, ("gaf-",))
            elif name == "warm":
                if i == 0:
                    run_design(tree, timeout=args.timeout)
                prune_cache(tree, ("",))  # every entry
            else:
                shutil.rmtree(tree / "results", ignore_errors=True)
            print(f"{name} ...", file=sys.stderr, flush=True)
            r = run_design(tree, timeout=args.timeout)
            results[name] = r
            print(f"{name}: {r['wall_s']:.1f} s, exit {r['rc']}", file=sys.stderr, flush=True)
            if r["rc"] != 0:
                print(r["stderr"][-2000:], file=sys.stderr)
    finally:
        if not args.keep:
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            print(f"kept {tmp}", file=sys.stderr)
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    text = "\n".join([
        "# Pipeline benchmark: `asedesign design` on the seed wing",
        "",
        (f"`python scripts/bench_pipeline.py` on {platform.node()} ({os.cpu_count()} cores), {now}; "
         f"load average at start {load[0]:.1f} (other jobs running inflate the times)."),
        ("Each run starts from a copy of the package without byte code, in an empty folder "
         "(`results/` and its cache `results/.cache` created by the run)."),
        "",
        "* **cold**: empty cache (fresh clone). Goal <= 180 s.",
        "* **warm-gaf**: only the GAF cache entry present (the RFA and every later stage recomputed).",
        ("* **warm**: every cache entry present (rerun with unchanged inputs: GAF, RFA, synthesis, reduction, "
         "delay and tuning from the cache). Goal <= 30 s."),
        "",
        "Times in seconds; per-stage times from `summary.json`.",
        "",
        table(results),
        "",
    ])
    print(text)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    tmpf = Path(args.out).with_suffix(".md.tmp")
    tmpf.write_text(text, encoding="utf-8")
    os.replace(tmpf, args.out)
    return 0 if all(r["rc"] == 0 for r in results.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
