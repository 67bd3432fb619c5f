"""Parameter sweeps through a ``concurrent.futures``-style executor.

:func:`run_sweep` maps a picklable, pure function over a grid of cases with any executor that
has ``submit`` and returns futures with ``result()``: a local
``concurrent.futures.ProcessPoolExecutor`` by default, or a ``dask.distributed.Client`` when the
user passes one (its ``submit``/``result`` API is the same). Results are returned in the order
of the cases, so the outcome does not depend on the executor or on completion order.
"""
from __future__ import annotations

import itertools
import logging
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..errors import InputError

__all__ = ["grid", "monte_carlo", "run_sweep", "SweepResult"]

log = logging.getLogger(__name__)


def grid(**axes: Sequence[Any]) -> list[dict[str, Any]]:
    """Cartesian product of named axes: ``grid(speed=[20, 21], delay=[0.01, 0.02])``."""
    if not axes:
        raise InputError("axes", axes, "at least one axis is needed")
    names = list(axes)
    for k, v in axes.items():
        if len(v) == 0:
            raise InputError(k, v, "axis must not be empty")
    return [dict(zip(names, combo)) for combo in itertools.product(*(axes[k] for k in names))]


def monte_carlo(n: int, *, seed: int, **relative_spread: float) -> list[dict[str, float]]:
    """``n`` cases of multiplicative factors ``1 + U(-s, s)`` per named parameter.

    Example: ``monte_carlo(50, seed=1, EI=0.1, mass=0.1)`` for +-10 % stiffness and mass.
    The generator is seeded, so the cases are reproducible.
    """
    if n < 1:
        raise InputError("n", n, "must be >= 1")
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        out.append({k: float(1.0 + rng.uniform(-s, s)) for k, s in relative_spread.items()})
    return out


@dataclass(frozen=True)
class SweepResult:
    """Cases and their results, in case order."""

    cases: tuple
    results: tuple


def run_sweep(func: Callable[[Mapping[str, Any]], Any], cases: Sequence[Mapping[str, Any]], *,
              executor=None, max_workers: int | None = None, blas_threads: int | None = 1) -> SweepResult:
    """Evaluate ``func(case)`` for every case, in parallel.

    Parameters
    ----------
    func : callable
        Pure, picklable (module-level) function of one case.
    cases : sequence of mappings
    executor : optional
        Anything with ``submit(fn, *args)`` returning futures with ``.result()``
        (``concurrent.futures`` executors, ``dask.distributed.Client``). Default: a local
        ``ProcessPoolExecutor`` created and shut down here.
    max_workers : int, optional
        For the default executor.
    blas_threads : int or None
        BLAS threads of each worker of the default executor (default 1, as in
        :func:`~asedesign.pipeline.design.run_design`: results independent of the core count, no
        oversubscription); ``None`` leaves them. Other executors configure their own workers.
    """
    from ..reproducibility import check_blas_threads, pin_blas_threads

    n_blas = check_blas_threads(blas_threads)
    cases = tuple(dict(c) for c in cases)
    own = executor is None
    if own:
        executor = (ProcessPoolExecutor(max_workers=max_workers) if n_blas is None else
                    ProcessPoolExecutor(max_workers=max_workers, initializer=pin_blas_threads, initargs=(n_blas,)))
    try:
        futures = [executor.submit(func, c) for c in cases]
        results = tuple(f.result() for f in futures)
    finally:
        if own:
            executor.shutdown()
    return SweepResult(cases=cases, results=results)
