"""Thin command-line interface over the library: ``asedesign <command> [PROBLEM.toml]``.

Every command lives in its own module in this package and defines::

    NAME = "modes"                      # the sub-command
    HELP = "one-line help"
    POSITIONAL = ("PLANT", "help")      # optional: metavar and help of the positional (PROBLEM.toml)
    def add_arguments(parser): ...      # argparse arguments (PROBLEM is added for you)
    def run(args) -> dict: ...          # does the work, returns a JSON-able summary;
                                        # also writes figures; prints its own table
                                        # only through ``args.echo`` (suppressed with --json)

A command checks every input before its heavy work: option types from ``_common``
(``int_option``, ``float_option``: 0 is a value, NaN refused), the problem through
``_common.load`` (validated, sizes against the memory limit), the output folder through
``_common.output_dir``. :func:`main` turns an InputError into one line and exit 2 (exit codes:
``docs/cli.md``). The library never imports this package.
"""
from __future__ import annotations

import argparse
import importlib
import json
import logging
import pkgutil
import sys

from .. import __version__
from ..errors import InputError, MissingDependencyError, SolverError

__all__ = ["main", "build_parser", "EXIT_INPUT", "EXIT_SOLVER", "EXIT_INTERRUPTED", "EXIT_INTERNAL"]

#: Exit codes: bad input or usage (also: out of memory), a solver failure, Ctrl-C, a bug.
EXIT_INPUT, EXIT_SOLVER, EXIT_INTERRUPTED, EXIT_INTERNAL = 2, 3, 130, 1


class UsageError(Exception):
    """A command-line mistake found by argparse (unknown option, bad option value, ...)."""

    def __init__(self, message: str, parameter: str | None = None):
        super().__init__(message)
        self.parameter = parameter


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises :class:`UsageError` instead of printing usage and exiting."""

    def error(self, message):
        param = None
        if message.startswith("argument "):
            param = message[len("argument "):].split(":", 1)[0].split("/")[0]
        raise UsageError(message, param)


def _command_modules():
    mods = []
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"{__name__}.{info.name}")
        if hasattr(mod, "NAME") and hasattr(mod, "run"):
            mods.append(mod)
    return mods


def build_parser() -> argparse.ArgumentParser:
    from ._common import memory_option, threads_option

    parser = _Parser(
        prog="asedesign",
        description="Active flutter-suppression design for flexible wings (structure, DLM, RFA, H-infinity, delay).",
    )
    parser.add_argument("--version", action="version", version=f"asedesign {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for mod in _command_modules():
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP)
        metavar, phelp = getattr(mod, "POSITIONAL", ("PROBLEM.toml", "problem file (default: the bundled seed wing)"))
        p.add_argument("problem", nargs="?", default=None, metavar=metavar, help=phelp)
        p.add_argument("--json", action="store_true",
                       help="print a JSON summary instead of tables (errors: {\"error\", \"parameter\"} on stdout)")
        p.add_argument("--out", default=None,
                       help="output folder (default: results/<problem>/); checked writable before any work")
        p.add_argument("--max-memory", type=memory_option, default=None, metavar="SIZE",
                       help="refuse problems whose largest arrays exceed SIZE (e.g. 16G; default: "
                            "$ASEDESIGN_MAX_MEMORY or half the physical memory)")
        p.add_argument("--blas-threads", type=threads_option, default=1, metavar="N",
                       help="BLAS threads (default 1: results then do not depend on the machine's core count, "
                            "see asedesign.reproducibility)")
        if hasattr(mod, "add_arguments"):
            mod.add_arguments(p)
        p.set_defaults(_module=mod)
    return parser


def _fail(argv, command: str | None, code: int, kind: str, message: str, parameter=None) -> int:
    """Print one line (or a JSON object on stdout with ``--json``) and return the exit code."""
    if command is None:  # a usage error of a sub-command: name it (module names, nothing imported)
        names = {m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_")}
        command = next((a for a in argv if a in names), None)
    if "--json" in argv:
        print(json.dumps({"error": message, "parameter": parameter, "kind": kind, "exit_code": code}))
    else:
        prefix = f"asedesign {command}" if command else "asedesign"
        text = " ".join(message.split())  # one line
        print(f"{prefix}: {kind}: {text}" if kind != "interrupted" else f"{prefix}: interrupted", file=sys.stderr)
    return code


def main(argv=None) -> int:
    """Run ``asedesign <command> ...``; returns the exit code.

    Exit codes: 0 success; 2 bad input or usage (one line naming the parameter, the value and
    the rule; also a missing optional package and running out of memory); 3 a solver failed or its
    result was not certified; 130 interrupted (Ctrl-C); 1 an internal error (a bug: the traceback
    is shown with ``-v``).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    command = None
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        command = getattr(args, "command", None)
        if not command:
            parser.print_help()
            return EXIT_INPUT
        level = logging.WARNING - 10 * args.verbose
        logging.basicConfig(level=max(level, logging.DEBUG), format="%(levelname)s %(name)s: %(message)s")
        args.echo = (lambda *a, **k: None) if args.json else (lambda *a, **k: print(*a, **k))
        from ..reproducibility import blas_threads

        with blas_threads(args.blas_threads):
            summary = args._module.run(args)
        if args.json:
            print(json.dumps(summary, indent=2, default=_json_default))
        return 0
    except SystemExit as exc:  # --help / --version
        return int(exc.code or 0) if isinstance(exc.code, (int, type(None))) else EXIT_INPUT
    except UsageError as exc:
        return _fail(argv, command, EXIT_INPUT, "error", str(exc), exc.parameter)
    except InputError as exc:
        return _fail(argv, command, EXIT_INPUT, "error", str(exc), exc.name)
    except MissingDependencyError as exc:
        return _fail(argv, command, EXIT_INPUT, "error", str(exc), exc.package)
    except SolverError as exc:
        return _fail(argv, command, EXIT_SOLVER, "solver failed", str(exc))
    except KeyboardInterrupt:
        return _fail(argv, command, EXIT_INTERRUPTED, "interrupted", "interrupted")
    except MemoryError:
        return _fail(argv, command, EXIT_INPUT, "error",
                     "out of memory: lower the problem's sizes (aero.n_span, n_chord_*, beam.n_elements) "
                     "or the command's counts", "memory")
    except Exception as exc:  # a bug: one line, the traceback with -v
        if "-v" in argv or "--verbose" in argv or any(a.startswith("-vv") for a in argv):
            raise
        return _fail(argv, command, EXIT_INTERNAL, "internal error",
                     f"{type(exc).__name__}: {exc} (a bug; rerun with -v for the traceback and report it)")


def _json_default(obj):
    import numpy as np

    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, complex):
        return [obj.real, obj.imag]
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
