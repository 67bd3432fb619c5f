"""Slow: the seed wing's default synthesis (issue 17, session 10) -- gamma_opt by the LMI, the central
controller at gamma_b delivered, the LMI's own recorded, and the delivered full-order loop stable with the
exact design delay at the ends of 0.5-25 m/s (the LMI's own reconstruction was unstable at 25 m/s)."""
from __future__ import annotations

import numpy as np
import pytest

from asedesign.lti import hinf_norm
from asedesign.pipeline import Cache
from asedesign.pipeline.design import run_design
from asedesign.problem import load_problem
from asedesign.reduction import lower_lft
from asedesign.wing.tuning import verify_wing_controller

pytestmark = pytest.mark.slow


def test_seed_wing_delivers_the_central_controller_at_the_lmi_level(tmp_path):
    problem = load_problem()
    run = run_design(problem, out_dir=tmp_path / "o", cache=Cache(tmp_path / "c"), figures=False,
                     stop_after="synthesis")
    sy = run.summary["synthesis"]
    assert sy["method"] == "lmi" and sy["source"] == "central"
    assert sy["gamma_opt"] == pytest.approx(sy["gamma_riccati"], rel=1e-6)  # LMI optimum = Riccati optimum
    assert sy["gamma"] == pytest.approx(1.003 * sy["gamma_opt"] + 1e-6, rel=1e-6)  # gamma_b (+ hinf_lmi's floor)
    own = sy["lmi_reconstruction"]
    assert not own["delivered"] and own["closed_loop_hinf"] <= sy["gamma"]
    # the delivered certificate, recomputed here on the generalized plant
    gp, K = run.objects["generalized_plant"], run.objects["controller"]
    cl = lower_lft(gp.sys, K, nmeas=gp.nmeas, ncon=gp.ncon)
    assert np.max(np.linalg.eigvals(cl.A).real) < 0
    assert sy["gamma_opt"] <= hinf_norm(cl).value <= sy["gamma"] * (1 + 1e-3)
    # exact-delay loop (eq. 47) at tau_d on the delay module's own wing loop, at both ends of the range
    d = problem.design
    ver = verify_wing_controller(run.objects["system"], run.objects["actuators"], K, rho=problem.flight.rho,
                                 tau_d=d.delay, speeds=[0.5, 25.0], margin_speeds=[])
    assert ver.stable, ver.abscissa_tau_d
