"""asedesign.reduction: model and controller order reduction.

* :func:`hankel_singular_values` -- square-root Hankel singular values (stable part).
* :func:`balanced_truncation` -- square-root / balancing-free square-root balanced truncation,
  optional singular perturbation (DC matching).
* :func:`hankel_norm_approximation` -- Glover's optimal Hankel-norm approximation with the
  feed-through chosen for the tighter H-infinity bound.
* :func:`stable_unstable_decomposition` -- ordered Schur + Sylvester additive split; every
  reduction keeps the unstable part exactly.
* :func:`reduce_controller` -- reduce a controller and certify the closed loop with the plant
  (lower LFT, convention of ``control.hinfsyn``), optionally closed-loop (frequency) weighted.

Methods, formulas and choices: ``docs/reduction.md``.
"""
from .balanced import balanced_truncation
from .controller import (
    ControllerReduction,
    controller_order_scan,
    lower_lft,
    lower_lft_arrays,
    reduce_controller,
    reduction_error,
)
from .decompose import Decomposition, stable_unstable_decomposition
from .gramians import hankel_norm, hankel_singular_values
from .hankel import hankel_norm_approximation
from .result import ReductionResult

__all__ = [
    "ControllerReduction",
    "Decomposition",
    "ReductionResult",
    "balanced_truncation",
    "controller_order_scan",
    "hankel_norm",
    "hankel_norm_approximation",
    "hankel_singular_values",
    "lower_lft",
    "lower_lft_arrays",
    "reduce_controller",
    "reduction_error",
    "stable_unstable_decomposition",
]
