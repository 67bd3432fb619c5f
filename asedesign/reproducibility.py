"""Reproducible numerics: the BLAS thread count, and the environment a result was computed in.

A multi-threaded BLAS splits a matrix product over threads and sums the parts in another order,
so results differ at the rounding level with the number of threads. Most of the chain does not
care, but the seed-wing design does: the local optimum of its nonsmooth tuning moves with its start,
and -- with the LMI's own controller (``lmi_controller = "lmi"``), one member of a degenerate
suboptimal family -- so do the full-order and reduced controllers. Measured on the same machine
(2026-12-22, 2 cores, OpenBLAS 0.3.31), LMI's own controller: tuned exact-delay H-infinity at V_d
0.7363 with 2 BLAS threads (requirement (c) not met), 0.5407 with 1 (met); with the default central
controller 0.5173 and 0.4883 (docs/pipeline.md, "Reproducibility"). Every certificate holds either
way; what the design *delivers* differs.

:func:`run_design <asedesign.pipeline.design.run_design>` and the command line therefore run with
**one BLAS thread** by default (``blas_threads=1``; ``None`` leaves the process as it is). The
matrices of this toolkit are small (at most a few hundred rows), where one thread is as fast as two
(cold seed-wing design on 2 cores: 1 min 50 s with one thread, 1 min 55 s with two). Library calls
outside the pipeline (``hinf_lmi``, ``tune_epigraph``, ...) leave the thread count to the caller:
wrap them in :func:`blas_threads` for the same guarantee.

The limit is applied with ``threadpoolctl`` to every BLAS/OpenMP pool loaded in the process (numpy's,
scipy's, SCS's and slycot's OpenBLAS -- slycot, which ships its own, is imported first so that its pool
is loaded and covered) and restored on exit; ``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS`` and
``MKL_NUM_THREADS`` are set inside the block for a library first loaded there (its pool then keeps the
limit after the block).
"""
from __future__ import annotations

import contextlib
import os
import platform
import sys
from collections.abc import Iterator

from .errors import InputError

__all__ = ["blas_threads", "check_blas_threads", "environment", "pin_blas_threads"]

#: Packages whose versions decide the numbers (recorded by :func:`environment`).
PACKAGES = ("numpy", "scipy", "casadi", "cvxpy", "clarabel", "control", "slycot", "threadpoolctl")


def check_blas_threads(n) -> int | None:
    """``n`` as the thread count (``None`` = leave unchanged); :class:`InputError` unless an integer >= 1."""
    if n is None:
        return None
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InputError("blas_threads", n, "must be an integer >= 1 (or None to leave the BLAS threads as they are)")
    return int(n)


@contextlib.contextmanager
def blas_threads(n: int | None = 1) -> Iterator[int | None]:
    """Run the block with at most ``n`` threads in every BLAS (and OpenMP) pool of the process.

    Parameters
    ----------
    n : int or None
        Thread limit (``>= 1``); ``None`` changes nothing.

    Yields
    ------
    int or None
        The limit in force.

    Raises
    ------
    InputError
        ``n`` not an integer >= 1 or None.
    """
    n = check_blas_threads(n)
    if n is None:
        yield None
        return
    from threadpoolctl import threadpool_limits

    _load_lazy_pools()
    saved = {k: os.environ.get(k) for k in _THREAD_VARS}
    os.environ.update({k: str(n) for k in _THREAD_VARS})  # for any library first loaded inside the block
    try:
        with threadpool_limits(limits=n):
            yield n
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


#: Environment variables read by a BLAS / OpenMP runtime when it is first loaded.
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")

#: Modules that bring their own BLAS and are otherwise imported only when needed (slycot ships its own
#: OpenBLAS, measured: a pool the limit missed, whose 2 threads changed the seed-wing design's tuned
#: H-inf from 0.4883 to 0.5142): imported before the limit is applied, so that it covers (and restores) them.
_LAZY_BLAS_MODULES = ("scipy.linalg", "slycot", "scs")


def _load_lazy_pools() -> None:
    import importlib

    for name in _LAZY_BLAS_MODULES:
        try:
            importlib.import_module(name)
        except ImportError:  # optional: not installed, nothing to limit
            pass


def pin_blas_threads(n: int) -> None:
    """At most ``n`` BLAS threads for the rest of the process (worker processes; not restored): the
    pools of :func:`blas_threads`, the late ones included, and the thread variables.

    Raises
    ------
    InputError
        ``n`` not an integer >= 1.
    """
    if check_blas_threads(n) is None:
        raise InputError("blas_threads", n, "must be an integer >= 1")
    from threadpoolctl import threadpool_limits

    _load_lazy_pools()
    os.environ.update({k: str(n) for k in _THREAD_VARS})
    threadpool_limits(limits=n)


def environment(blas_threads_in_force: int | None = None) -> dict:
    """Versions of Python and of the numerical packages, the machine, and the BLAS pools.

    Parameters
    ----------
    blas_threads_in_force : int or None
        The limit a run used (recorded as given).

    Returns
    -------
    dict
        ``{"python", "machine", "packages": {name: version}, "blas": [{"library", "version",
        "num_threads"}], "blas_threads"}``.
    """
    from importlib import metadata

    from threadpoolctl import threadpool_info

    pk = {}
    for name in PACKAGES:
        try:
            pk[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pk[name] = None
    pools = [{"library": i.get("internal_api"), "version": i.get("version"), "num_threads": i.get("num_threads")}
             for i in threadpool_info()]
    return {"python": sys.version.split()[0], "machine": f"{platform.system()} {platform.machine()}",
            "packages": pk, "blas": pools, "blas_threads": blas_threads_in_force}
