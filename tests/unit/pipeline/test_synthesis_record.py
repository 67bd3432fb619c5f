"""The synthesis record's two gammas: the certified bound and the optimum (requirement (c)'s reference)."""
import numpy as np

from asedesign.pipeline.stages import Synthesis


def _record(summary):
    z = np.zeros((1, 1))
    return Synthesis(z, z, z, z, summary)


def test_gamma_opt_is_the_optimum_not_the_backed_off_bound():
    # LMI with lmi_backoff = 0.2: bound 1.2 x the optimum, the closed loop near the optimum
    s = _record({"gamma": 0.5660171, "gamma_opt": 0.4716801, "closed_loop_hinf": 0.4723859})
    assert s.gamma == 0.5660171
    assert s.gamma_opt == 0.4716801


def test_gamma_opt_falls_back_to_the_bound_when_no_optimum_is_stated():
    s = _record({"gamma": 0.4717, "closed_loop_hinf": 0.4716})
    assert s.gamma_opt == s.gamma == 0.4717
    assert _record({"gamma": 0.4717, "gamma_opt": None}).gamma_opt == 0.4717
    assert _record({"gamma": 0.4717, "gamma_opt": 0.0}).gamma_opt == 0.0  # 0 is a value, not "unset"
