"""``asedesign tune --robust N [--robust-seed S] [--robust-spread F]`` (issue 18, item 4).

Bad values are refused with one line naming the option, before any heavy work (the design chain
and the sampled wings are tripwired). The plumbing -- N sampled wings at V_d reach the tuning stage
as ``extra_plants``, and ``tuning.json`` records the cases, their abscissae and the wall times -- is
checked with stand-ins for the chain, the samples and the tuning (none of them runs here).
"""
from __future__ import annotations

import argparse
import json
import re
import types

import numpy as np
import pytest

from asedesign.cli import main
from asedesign.cli.tune import robust_options
from asedesign.errors import InputError
from asedesign.problem import seed_wing_path


class HeavyWork(BaseException):
    """Raised by the tripwires (a BaseException: the CLI's catch-all does not catch it)."""


@pytest.fixture
def small(tmp_path):
    text = seed_wing_path().read_text(encoding="utf-8")
    for key, n in (("n_span", 24), ("n_chord_le", 2), ("n_chord_main", 3), ("n_chord_te", 2)):
        text = re.sub(rf"{key} = \d+", f"{key} = {n}", text)
    f = tmp_path / "small.toml"
    f.write_text(text, encoding="utf-8")
    return str(f)


@pytest.fixture
def tripwire(monkeypatch):
    import asedesign.pipeline.design as design
    import asedesign.pipeline.robustness as robustness
    import asedesign.pipeline.stages as stages

    def boom(*a, **k):
        raise HeavyWork("heavy computation started before the options were checked")

    for mod, name in ((design, "run_design"), (robustness, "cached_dof_gafs"), (robustness, "sampled_wings"),
                      (robustness, "robustness_context"), (stages, "tuning_stage")):
        monkeypatch.setattr(mod, name, boom)


@pytest.mark.parametrize("argv, option, rule", [
    (["--robust", "-1"], "--robust", ">= 0"),
    (["--robust", "2.5"], "--robust", "integer"),
    (["--robust", "many"], "--robust", "integer"),
    (["--robust", "3", "--robust-spread", "1"], "--robust-spread", "(0, 1)"),
    (["--robust", "3", "--robust-spread", "1.5"], "--robust-spread", "(0, 1)"),
    (["--robust", "3", "--robust-spread", "0"], "--robust-spread", "> 0"),
    (["--robust", "3", "--robust-spread", "nan"], "--robust-spread", "finite"),
    (["--robust", "3", "--robust-seed", "-2"], "--robust-seed", ">= 0"),
    (["--robust", "3", "--robust-seed", "0.5"], "--robust-seed", "integer"),
    (["--robust-seed", "4"], "--robust-seed", "needs --robust N"),
    (["--robust", "0", "--robust-spread", "0.2"], "--robust-spread", "needs --robust N"),
])
def test_bad_robust_options_are_one_line_exit_2_before_any_work(argv, option, rule, small, tripwire, capsys,
                                                               tmp_path):
    rc = main(["tune", small, "--out", str(tmp_path / "o"), *argv])
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert option in lines[0] and rule in lines[0], lines[0]


def _ns(**kw):
    return argparse.Namespace(**{"robust": 0, "robust_seed": None, "robust_spread": None, **kw})


def test_robust_options_defaults_and_values():
    assert robust_options(_ns()) == (0, 0, 0.1)  # nominal only
    assert robust_options(_ns(robust=8)) == (8, 0, 0.1)
    assert robust_options(_ns(robust=8, robust_seed=3, robust_spread=0.05)) == (8, 3, 0.05)
    with pytest.raises(InputError) as e:
        robust_options(_ns(robust=True))  # a bool is not a count
    assert e.value.name == "--robust"


def test_robust_n_sampled_wings_reach_the_tuning_stage_and_the_record(small, monkeypatch, capsys, tmp_path):
    """Stand-ins for the chain, the sampled wings, the tuning and the abscissae: what ``tune --robust 3``
    passes on and records (the real ones are checked in tests/unit/pipeline/test_robustness_sampling.py
    and by scripts/robust_wing.py)."""
    import asedesign.pipeline.design as design
    import asedesign.pipeline.robustness as robustness
    import asedesign.pipeline.stages as stages
    from asedesign.pipeline.robustness import SampledWings, sample_cases

    seen = {}
    system = types.SimpleNamespace(data=types.SimpleNamespace(accel_names=("a7", "a12")))
    Kr = types.SimpleNamespace(A=-np.eye(2), B=np.ones((2, 2)), C=np.ones((2, 2)), D=np.zeros((2, 2)))

    def fake_design(problem, *, stop_after, **kw):
        seen["stop_after"] = stop_after
        return types.SimpleNamespace(objects={
            "system": system, "actuators": "act", "controller": "K_full", "controller_reduced": Kr,
            "hinf": types.SimpleNamespace(gamma=0.47, gamma_opt=0.47), "critical_delays_reduced": {23.0: 0.025}})

    def fake_wings(ctx, n, *, spread, seed, **kw):
        seen["wings"] = (n, seed, spread)
        cases = tuple(sample_cases(n, spread=spread, seed=seed))
        return SampledWings(cases=cases, systems=tuple(f"sys{i}" for i in range(n)), seed=seed, spread=spread,
                            seconds=1.5)

    def fake_tuning(*args, extra_plants=(), **kw):
        seen["extra"] = extra_plants
        summary = {"order": 2, "critical_delay_s": {}, "hinf": [0.6], "solve_s": 2.0, "status": "optimal",
                   "feasible": True, "critical_delay_before_s": {}, "requirements": {}}
        return stages.Tuning(-np.eye(2), np.ones((2, 2)), np.ones((2, 2)), np.zeros((2, 2)), summary)

    def fake_abscissa(systems, act, K, *, speed, delay, rho):
        seen["abscissa"] = (tuple(systems), speed, delay)
        return np.array([-0.02, np.nan, -0.03])

    monkeypatch.setattr(design, "run_design", fake_design)
    monkeypatch.setattr(robustness, "cached_dof_gafs", lambda p, c: ("gafs", True))
    monkeypatch.setattr(robustness, "robustness_context", lambda p, K, gafs: "ctx")
    monkeypatch.setattr(robustness, "sampled_wings", fake_wings)
    monkeypatch.setattr(SampledWings, "plants", lambda self, act, w, *, speed, rho:
                        tuple(f"plant({s}, V={speed:g})" for s in self.systems))
    monkeypatch.setattr(stages, "tuning_stage", fake_tuning)
    monkeypatch.setattr(robustness, "sampled_abscissa", fake_abscissa)
    out = tmp_path / "o"
    rc = main(["tune", small, "--out", str(out), "--robust", "3", "--robust-seed", "7", "--json"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert seen["stop_after"] == "delay" and seen["wings"] == (3, 7, 0.1)
    assert seen["extra"] == ("plant(sys0, V=23)", "plant(sys1, V=23)", "plant(sys2, V=23)")
    assert seen["abscissa"] == (("sys0", "sys1", "sys2"), 23.0, 0.014)
    rec = json.loads((out / "tuning.json").read_text())
    r = rec["robust"]
    assert r["n"] == 3 and r["seed"] == 7 and r["spread"] == 0.1
    assert r["cases"] == [dict(c) for c in sample_cases(3, spread=0.1, seed=7)]
    assert r["abscissa_tau_d"] == [-0.02, None, -0.03] and r["all_stable"] is False  # unverified = not stable
    assert r["samples_s"] == 1.5 and rec["tuning_wall_s"] >= 0
    js = json.loads(captured.out)
    assert js["robust"]["cases"] == r["cases"] and js["tuning_wall_s"] == rec["tuning_wall_s"]
    assert np.load(out / "controller_tuned.npz")["A"].shape == (2, 2)
