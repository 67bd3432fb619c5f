"""The tuning keys of [design]: defaults and refusals."""
from __future__ import annotations

import pytest

from asedesign.errors import InputError
from asedesign.problem import loads_problem, seed_wing_path
from asedesign.settings import design_settings


def _design(extra: str):
    return design_settings(loads_problem(seed_wing_path().read_text() + "\n[design]\n" + extra + "\n"))


def test_tuning_defaults_and_overrides():
    d = _design("")
    assert d.tune_margin_factor == 1.5 and d.tune_hinf_factor == 1.2 and d.tune_rounds == 3
    assert min(d.tune_check_speeds) > 0 and max(d.tune_check_speeds) == 25.0
    assert d.tune_delays[0] == d.delay
    assert d.tune_method == "epigraph" and d.tune_epigraph_iter == 300 and d.tune_margin_model == "interval"
    assert d.tune_time_limit == 0.0  # no wall-time cap by default: the result must not depend on machine load
    d = _design("tune_check_speeds = [5, 10]\ntune_margin_factor = 1.3\ntune_time_limit = 30\ntune_max_iter = 3")
    assert d.tune_check_speeds == (5.0, 10.0) and d.tune_margin_factor == 1.3 and d.tune_time_limit == 30.0
    assert d.tune_max_iter == 3
    d = _design('tune_method = "barrier+epigraph"\ntune_epigraph_iter = 7')
    assert d.tune_method == "barrier+epigraph" and d.tune_epigraph_iter == 7


@pytest.mark.parametrize("extra, key", [
    ("tune_check_speeds = [0.0, 5.0]", "design.tune_check_speeds[0]"),
    ("tune_check_speeds = []", "design.tune_check_speeds"),
    ("tune_margin_factor = -1.5", "design.tune_margin_factor"),
    ("tune_hinf_factor = 0", "design.tune_hinf_factor"),
    ("tune_rounds = 0", "design.tune_rounds"),
    ("tune_time_limit = -5", "design.tune_time_limit"),
    ("tune_margin = -0.1", "design.tune_margin"),
    ('tune_method = "ipopt"', "design.tune_method"),
    ("tune_epigraph_iter = 0", "design.tune_epigraph_iter"),
    ('tune_margin_model = "tau_c"', "design.tune_margin_model"),
])
def test_bad_tuning_keys_are_refused_by_name(extra, key):
    with pytest.raises(InputError) as e:
        _design(extra)
    assert key in str(e.value)
