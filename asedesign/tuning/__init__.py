"""asedesign.tuning -- delay-aware fixed-order controller optimisation.

* :mod:`~asedesign.tuning.sensitivity` -- characteristic-root sensitivities
  ``d lambda/dp = -u^H T_p v / (u^H T' v)``, Newton polishing, contour-moment roots of
  (nearly) multiple clusters.
* :mod:`~asedesign.tuning.nonsmooth` -- weak-Wolfe BFGS (Lewis & Overton 2013), gradient
  sampling, and their HANSO-like combination for the spectral abscissa.
* :mod:`~asedesign.tuning.spectral` -- parametrised DDE scenarios and the rightmost
  roots with gradients (constraints ``Re lambda <= -delta`` root by root).
* :mod:`~asedesign.tuning.delayed` -- delayed state-space systems and their exact
  (``e^{-j omega tau}``) peak gain with gradients.
* :mod:`~asedesign.tuning.fixed_order` -- modal controller parametrisation, delayed
  closed loop (eq. 47) and scenario builder.
* :mod:`~asedesign.tuning.tune` -- the IPOPT driver with iterate-by-iterate feasibility
  and an independent verification.
* :mod:`~asedesign.tuning.casadi_bridge` -- CasADi callbacks with user Jacobians.
* :mod:`~asedesign.tuning.barrier` -- peak-gain minimisation under the root constraints by
  an exact-penalty then log-barrier weak-Wolfe BFGS (every barrier iterate feasible).
* :mod:`~asedesign.tuning.epigraph` -- the same problem as a trust-region SQP on the epigraph
  of the local peaks (each peak a constraint), optionally with critical-delay constraints.
* :mod:`~asedesign.tuning.wing` -- issue 10's requirements (a)-(c) on a wing: scenarios,
  cutting-plane loop, independent verification on the delay module's loop.
"""
from .barrier import tune_barrier
from .delayed import (
    DelayedHinf,
    DelaySystem,
    delayed_freqresp,
    delayed_hinf,
    grid_gains,
)
from .epigraph import EpigraphResult, local_peaks, tune_epigraph
from .fixed_order import DelayedPlant, ModalParametrization, closed_loop, make_scenarios
from .nonsmooth import (
    NonsmoothResult,
    bfgs_weak_wolfe,
    gradient_sampling,
    minimize_nonsmooth,
)
from .sensitivity import cluster_roots, delay_sensitivity, polish_root, root_sensitivity
from .spectral import RootEvaluator, Scenario
from .tune import IterateRecord, TuningResult, Verification, tune, verify_design
from .wing import (
    WingCheck,
    WingTuning,
    WingVerification,
    check_controller,
    tune_wing,
    verify_wing_controller,
)

__all__ = [
    "DelaySystem",
    "DelayedHinf",
    "DelayedPlant",
    "EpigraphResult",
    "IterateRecord",
    "ModalParametrization",
    "NonsmoothResult",
    "RootEvaluator",
    "Scenario",
    "TuningResult",
    "Verification",
    "WingCheck",
    "WingTuning",
    "WingVerification",
    "bfgs_weak_wolfe",
    "check_controller",
    "closed_loop",
    "cluster_roots",
    "delay_sensitivity",
    "delayed_freqresp",
    "delayed_hinf",
    "gradient_sampling",
    "grid_gains",
    "local_peaks",
    "make_scenarios",
    "minimize_nonsmooth",
    "polish_root",
    "root_sensitivity",
    "tune",
    "tune_barrier",
    "tune_epigraph",
    "tune_wing",
    "verify_design",
    "verify_wing_controller",
]
