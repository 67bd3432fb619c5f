"""Run every stage benchmark ``scripts/bench_*.py`` and summarise them in ``benchmarks/README.md``.

Usage::

    python scripts/bench_all.py                       # all benchmarks, 900 s limit each
    python scripts/bench_all.py --only rfa delay      # a selection (names without bench_ / .py)
    python scripts/bench_all.py --skip lmi tuning     # all but these
    python scripts/bench_all.py --timeout 300 --quick # pass --quick to the scripts that accept it
    python scripts/bench_all.py --list                # what would run

Each script runs in its own subprocess (its own process group, killed when it exceeds the time
limit) with single-threaded BLAS and ``PYTHONPATH`` set to the checkout; it writes its own
``benchmarks/<stage>.md``. This script writes ``benchmarks/README.md``: script, wall time, status
(ok / failed (exit code) / timeout) and the last line of its error output, and keeps each run's
output in ``<logs>/<name>.log`` (``--logs``, default a new temporary folder). Times are wall-clock on the current machine; a shared
machine inflates them.
"""
from __future__ import annotations

import argparse
import datetime
import os
import platform
import signal
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SELF = Path(__file__).resolve().name


def discover() -> dict[str, Path]:
    """``{name: path}`` of every ``scripts/bench_<name>.py`` except this one."""
    out = {}
    for p in sorted((REPO / "scripts").glob("bench_*.py")):
        if p.name == SELF:
            continue
        out[p.stem[len("bench_"):]] = p
    return out


def accepts(path: Path, option: str) -> bool:
    """Whether a script defines the command-line option (by its source)."""
    return f'"{option}"' in path.read_text(encoding="utf-8")


def run_one(path: Path, *, timeout: float, extra: list[str], log: Path) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1", MPLBACKEND="Agg")
    env["PYTHONPATH"] = str(REPO) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    cmd = [sys.executable, str(path), *extra]
    t0 = time.perf_counter()
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "w", encoding="utf-8") as fh:
        fh.write("$ " + " ".join(cmd) + "\n")
        fh.flush()
        proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            rc = proc.wait(timeout=timeout)
            status = "ok" if rc == 0 else f"failed (exit {rc})"
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGTERM)  # the script's own process group (started above)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
            status = f"timeout ({timeout:g} s)"
    wall = time.perf_counter() - t0
    tail = ""
    if status != "ok":
        lines = [ln.strip() for ln in log.read_text(encoding="utf-8", errors="replace").splitlines() if ln.strip()]
        tail = lines[-1][:160] if len(lines) > 1 else ""
    return {"wall_s": wall, "status": status, "note": tail}


def write_summary(rows: list[tuple[str, dict]], path: Path, *, args) -> str:
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        "# Benchmarks",
        "",
        f"`python scripts/bench_all.py` on {platform.node()} ({os.cpu_count()} cores, Python "
        f"{platform.python_version()}), {now}; per-script limit {args.timeout:g} s"
        + (", `--quick` where accepted" if args.quick else "") + ".",
        "Wall times include interpreter start-up and imports; on a shared machine they are inflated.",
        "",
        "| script | wall time [s] | status | result | note |",
        "|---|---:|---|---|---|",
    ]
    for name, r in rows:
        md = f"[{name}.md]({name}.md)" if (path.parent / f"{name}.md").is_file() else "—"
        note = r["note"].replace("|", "\\|")
        lines.append(f"| `scripts/bench_{name}.py` | {r['wall_s']:.1f} | {r['status']} | {md} | {note} |")
    done = {n for n, _ in rows}
    for name in discover():
        if name in done:
            continue
        f = path.parent / f"{name}.md"
        when = (datetime.datetime.fromtimestamp(f.stat().st_mtime, datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
                if f.is_file() else "")
        md = f"[{name}.md]({name}.md)" if f.is_file() else "—"
        lines.append(f"| `scripts/bench_{name}.py` | — | not run in this invocation | {md} | "
                     f"{'table from ' + when if when else ''} |")
    text = "\n".join(lines) + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".md.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", default=None, metavar="NAME", help="run only these benchmarks")
    ap.add_argument("--skip", nargs="+", default=[], metavar="NAME", help="skip these benchmarks")
    ap.add_argument("--timeout", type=float, default=900.0, help="time limit per script [s] (default 900)")
    ap.add_argument("--quick", action="store_true", help="pass --quick to the scripts that accept it")
    ap.add_argument("--list", action="store_true", help="list the benchmarks and exit")
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "README.md"), help="summary file")
    ap.add_argument("--logs", default=None, help="folder for the scripts' output (default: a temporary folder)")
    args = ap.parse_args(argv)
    found = discover()
    names = list(found) if args.only is None else args.only
    unknown = [n for n in names + args.skip if n not in found]
    if unknown:
        ap.error(f"unknown benchmark(s) {unknown}; available: {', '.join(found)}")
    names = [n for n in names if n not in args.skip]
    if args.list:
        for n in names:
            print(f"{n:12s} {found[n].relative_to(REPO)}{'  (--quick)' if accepts(found[n], '--quick') else ''}")
        return 0
    out = Path(args.out)
    import tempfile

    logs = Path(args.logs) if args.logs else Path(tempfile.mkdtemp(prefix="asedesign-bench-"))
    print(f"logs: {logs}", file=sys.stderr, flush=True)
    rows = []
    for n in names:
        extra = ["--quick"] if args.quick and accepts(found[n], "--quick") else []
        print(f"[{len(rows) + 1}/{len(names)}] bench_{n}.py {' '.join(extra)} ...", file=sys.stderr, flush=True)
        r = run_one(found[n], timeout=args.timeout, extra=extra, log=logs / f"{n}.log")
        print(f"    {r['status']}, {r['wall_s']:.1f} s", file=sys.stderr, flush=True)
        rows.append((n, r))
        write_summary(rows, out, args=args)  # after each script: a crash keeps what is done
    print(write_summary(rows, out, args=args))
    return 0 if all(r["status"] == "ok" for _, r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
