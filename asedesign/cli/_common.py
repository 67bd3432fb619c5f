"""Helpers shared by CLI commands: checked options, problem loading, output folders, ``.npz`` files.

Everything here runs **before** a command's heavy work, so a bad input costs nothing: each
refusal is an :class:`~asedesign.errors.InputError` naming the option, the value and the rule
(the entry point prints it on one line and exits 2).
"""
from __future__ import annotations

import argparse
import math
import os
import re
from pathlib import Path

from ..errors import InputError

#: Environment variable with the memory limit (e.g. ``16G``); ``--max-memory`` wins over it.
MEMORY_ENV = "ASEDESIGN_MAX_MEMORY"
_UNITS = {"": 1, "B": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}


# ----------------------------------------------------------------------------------------
# option types (argparse ``type=``): the message names the rule, argparse adds the option
# ----------------------------------------------------------------------------------------
def int_option(minimum: int, maximum: int | None = None):
    """An integer option in ``[minimum, maximum]`` (``2.7`` and ``nan`` refused; 0 is a value)."""

    def conv(text: str) -> int:
        try:
            v = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: must be an integer") from None
        if v < minimum or (maximum is not None and v > maximum):
            rng = f">= {minimum}" if maximum is None else f"in {minimum}..{maximum}"
            raise argparse.ArgumentTypeError(f"{text!r}: must be an integer {rng}")
        return v

    conv.__name__ = "integer"
    return conv


def float_option(minimum: float | None = None, *, strict: bool = False, maximum: float | None = None):
    """A finite real option (``nan``/``inf`` refused), optionally ``>``/``>=`` ``minimum``, ``<= maximum``."""

    def conv(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: must be a number") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{text!r}: must be finite")
        if minimum is not None and ((strict and not v > minimum) or (not strict and not v >= minimum)):
            raise argparse.ArgumentTypeError(f"{text!r}: must be {'>' if strict else '>='} {minimum:g}")
        if maximum is not None and v > maximum:
            raise argparse.ArgumentTypeError(f"{text!r}: must be <= {maximum:g}")
        return v

    conv.__name__ = "number"
    return conv


def memory_option(text: str) -> float:
    """A memory size: bytes, or a number with K, M, G, T (powers of 1024), e.g. ``16G``."""
    try:
        return parse_memory(text, "--max-memory")
    except InputError as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: {exc.rule}") from None


def threads_option(text: str) -> int:
    """``--blas-threads``: an integer >= 1."""
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1 or str(text).strip() != str(n):
        raise argparse.ArgumentTypeError(f"{text!r}: must be an integer >= 1")
    return n


def parse_memory(text: str, name: str) -> float:
    """Bytes of a size such as ``"2e9"``, ``"512M"`` or ``"16G"``."""
    m = re.fullmatch(r"\s*([0-9.eE+]+)\s*([KMGT]?)i?B?\s*", str(text), flags=re.IGNORECASE)
    try:
        v = float(m.group(1)) * _UNITS[m.group(2).upper()] if m else math.nan
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v > 0):
        raise InputError(name, text, "must be a size > 0 such as 2e9, 512M or 16G")
    return v


# ----------------------------------------------------------------------------------------
# memory
# ----------------------------------------------------------------------------------------
def default_memory_limit() -> float:
    """Half the machine's physical memory (8 GiB when it cannot be read) [bytes]."""
    try:
        return 0.5 * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):  # pragma: no cover - non-POSIX
        return 8.0 * 2**30


def memory_limit(args) -> tuple[float, str]:
    """``(limit [bytes], where it came from)``: ``--max-memory``, ``$ASEDESIGN_MAX_MEMORY`` or the default."""
    if getattr(args, "max_memory", None) is not None:
        return float(args.max_memory), "--max-memory"
    env = os.environ.get(MEMORY_ENV)
    if env:
        return parse_memory(env, MEMORY_ENV), MEMORY_ENV
    return default_memory_limit(), "default: half the physical memory"


def _size(x: float) -> str:
    """``1.5 GiB``-style size."""
    for unit, f in (("PiB", 2**50), ("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if x >= f:
            return f"{x / f:.3g} {unit}"
    return f"{x:.0f} B"


def check_memory(args, needs: dict[str, tuple[str, object, float]]) -> None:
    """Refuse a run whose largest arrays would not fit the memory limit.

    Parameters
    ----------
    needs : dict
        ``{what: (parameter, value, bytes)}``: the estimate of each large array and the
        parameter that sets its size.
    """
    limit, origin = memory_limit(args)
    for what, (param, value, nbytes) in needs.items():
        if nbytes > limit:
            raise InputError(param, value,
                             f"the {what} would need ~{_size(nbytes)}, above the memory limit {_size(limit)} ({origin}); "
                             f"lower it or raise the limit with --max-memory SIZE or {MEMORY_ENV}=SIZE")


def load(args, parts: tuple[str, ...] = ("structure", "aero")):
    """The command's problem (``None`` = the bundled seed wing), refused if the arrays of the
    ``parts`` it will compute (see :meth:`asedesign.problem.Problem.memory_estimate`) exceed the
    memory limit."""
    from ..problem import load_problem

    problem = load_problem(args.problem)
    est = problem.memory_estimate()
    a = problem.aero
    needs = {
        "structure": (f"structural matrices of {problem.beam.n_elements} elements",
                      ("beam.n_elements", problem.beam.n_elements, est["structure"])),
        "aero": (f"DLM influence matrix of {a.n_boxes} boxes", ("aero.n_span", a.n_span, est["aero"])),
    }
    check_memory(args, dict(needs[p] for p in parts))
    return problem


# ----------------------------------------------------------------------------------------
# output folders
# ----------------------------------------------------------------------------------------
def output_dir(args, problem_name: str) -> Path:
    """The folder for a command's files (``--out`` or ``results/<problem>/``), created and checked
    writable -- call it before the heavy work."""
    from ..problem import check_name

    if getattr(args, "out", None):
        out, param = Path(args.out), "--out"
    else:
        out, param = Path("results") / check_name(problem_name), "results folder"
    if out.exists() and not out.is_dir():
        raise InputError(param, str(out), "must be a folder (a file of that name exists)")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(param, str(out), f"must be a folder that can be created ({exc.strerror or exc})") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise InputError(param, str(out), "must be a writable folder")
    return out


def figure_backend() -> None:
    """Select a non-interactive matplotlib backend (no screen on servers/CI)."""
    import matplotlib

    matplotlib.use("Agg")


# ----------------------------------------------------------------------------------------
# state-space .npz files
# ----------------------------------------------------------------------------------------
def load_statespace(path: str, name: str):
    """A real, finite state-space model from an ``.npz`` with arrays ``A, B, C, D``.

    Refused (InputError naming ``name``): missing file, not a readable ``.npz`` (truncated,
    empty, pickled objects), missing arrays, complex or non-finite entries, inconsistent sizes.
    """
    import zipfile

    import numpy as np

    p = Path(path)
    if not p.is_file():
        raise InputError(name, str(path), "must be an existing .npz file (file not found)")
    try:
        d = np.load(p, allow_pickle=False)
        if not isinstance(d, np.lib.npyio.NpzFile):
            raise ValueError("a single .npy array, not an .npz archive")
        with d:
            missing = [k for k in "ABCD" if k not in d.files]
            if missing:
                raise InputError(name, str(path), f"must contain arrays A, B, C, D (missing {', '.join(missing)})")
            raw = {k: np.asarray(d[k]) for k in "ABCD"}
    except InputError:
        raise
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, RuntimeError) as exc:
        raise InputError(name, str(path), f"must be a readable .npz file ({type(exc).__name__}: {exc})") from None
    mats = {}
    for k, a in raw.items():
        if a.dtype.kind == "c":
            raise InputError(f"{name}.{k}", str(path), "must be real (a complex matrix is not a real controller)")
        if a.dtype.kind not in "biuf":
            raise InputError(f"{name}.{k}", str(path), f"must be a numeric array (dtype {a.dtype})")
        a = np.atleast_2d(a.astype(float))
        if a.ndim != 2:
            raise InputError(f"{name}.{k}", f"array of shape {a.shape}", "must be a matrix")
        if not np.all(np.isfinite(a)):
            raise InputError(f"{name}.{k}", str(path), "must have finite entries")
        mats[k] = a
    from ..lti import as_statespace, ss_arrays

    try:
        A, B, C, D = ss_arrays(tuple(mats[k] for k in "ABCD"))
    except InputError as exc:
        raise InputError(f"{name}.{exc.name}", exc.value, exc.rule) from None
    return as_statespace(A, B, C, D)


def stem_name(path: str, name: str) -> str:
    """A results-folder name from a file path's stem (``../x.npz`` -> ``x``), refused if unsafe."""
    from ..problem import check_name

    stem = Path(path).stem
    try:
        return check_name(stem)
    except InputError:
        raise InputError(name, str(path), "its file name must give a safe results-folder name "
                                          "(letters, digits, '_', '-', '.'; not starting with '.'); "
                                          "or pass --out") from None
