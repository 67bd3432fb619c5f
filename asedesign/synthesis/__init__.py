"""asedesign.synthesis -- H-infinity synthesis by LMIs and the generalized plant of figs. 4-5.

* :func:`hinf_lmi` -- full-order H-infinity output feedback (projected LMIs in cvxpy, Clarabel by
  default), gamma minimised directly, back-off + conditioned reconstruction, independent certificate.
* :func:`closed_loop` -- lower LFT with ``D22``.
* :func:`hinf_riccati` -- full-order H-infinity output feedback by the Riccati (DGKF) formulas
  (``control.hinfsyn``, slycot), certified like :func:`hinf_lmi`; a plant outside the DGKF
  assumptions (rank-deficient ``D12``/``D21``, imaginary-axis zeros, discrete time) is refused by
  :func:`check_regular` before slycot runs.
* :func:`central_controller` -- the central (Glover-Doyle, slycot ``sb10fd``) controller at a given
  gamma, certified: the unique member of the suboptimal family (the design's default with the LMI's
  gamma_opt, ``[design] lmi_controller``).
* :func:`hinf_lmi_crosscheck` -- the LMI design with the Riccati gamma as a cross-check.
* :func:`load_compleib` -- COMPleib benchmark plants in the ``hinfsyn`` partition convention.
"""
from .compleib import CompleibPlant, compleib_names, load_compleib
from .crosscheck import HinfCrossCheck, hinf_lmi_crosscheck
from .lmi import HinfResult, closed_loop, hinf_lmi
from .riccati import central_controller, check_regular, hinf_riccati

__all__ = ["HinfResult", "hinf_lmi", "hinf_riccati", "check_regular", "central_controller", "closed_loop", "HinfCrossCheck", "hinf_lmi_crosscheck", "CompleibPlant", "load_compleib", "compleib_names"]
