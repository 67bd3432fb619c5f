"""Problem files: the bundled seed wing, the Goland wing, and refusal of bad input."""
from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

from asedesign.conventions import SURFACES
from asedesign.errors import InputError
from locations import REPO
from asedesign.settings import ActuatorSettings, DesignSettings, WeightSettings
from asedesign.problem import (
    BeamProperties,
    check_name,
    load_problem,
    loads_problem,
    parse_problem,
    seed_wing_path,
)



@pytest.fixture(scope="module")
def seed_dict():
    return tomllib.loads(seed_wing_path().read_text())


def test_bundled_seed_identical_to_problems_folder():
    assert (REPO / "problems" / "seed_wing.toml").read_bytes() == seed_wing_path().read_bytes()


def test_seed_wing_contents():
    p = load_problem()
    assert p.name == "seed_wing"
    assert p.planform.chord == 0.2 and p.planform.semispan == 1.2
    assert p.planform.semichord == pytest.approx(0.1)
    assert p.beam.n_elements == 12
    assert p.beam.EI.shape == (12,) and not p.beam.EI.flags.writeable
    assert np.allclose(p.beam.a_bar, 2 * p.beam.x_ea - 1)
    assert [s.name for s in p.surfaces] == list(SURFACES)
    assert p.surface("TEO").c_bar == pytest.approx(0.4)
    assert p.surface("LEI").c_bar == pytest.approx(-0.4)
    assert p.sensors.accel_nodes == (7, 12)
    assert p.sensors.performance_node == 11 and p.sensors.response_node == 10
    assert p.sensors.accel_chord == pytest.approx(p.beam.x_ea[6])  # default: on the elastic axis
    assert p.flight.rho == 1.225 and p.flight.mach == 0.0
    a = p.aero
    assert (a.model, a.n_span, a.n_chord_le, a.n_chord_main, a.n_chord_te) == ("dlm", 96, 6, 8, 6)
    assert a.n_boxes == 1920 and a.n_modes == 6 and a.wall and a.kernel == "quartic"
    assert len(a.k_values) == 16 and a.k_values[0] == 0.0 and a.k_values[-1] == 1.0
    # surfaces on element boundaries and on the 96 spanwise box boundaries
    le, box = 1.2 / 12, 1.2 / 96
    for s in p.surfaces:
        for y in (s.y_start, s.y_end):
            assert abs(y / le - round(y / le)) < 1e-9
            assert abs(y / box - round(y / box)) < 1e-9
    assert load_problem(REPO / "problems" / "seed_wing.toml").name == "seed_wing"


def test_goland_file():
    p = load_problem(REPO / "problems" / "goland.toml")
    assert p.planform.semispan == pytest.approx(6.096) and p.planform.chord == pytest.approx(1.8288)
    assert np.allclose(p.beam.x_ea, 0.33) and np.allclose(p.beam.x_cg, 0.43)
    assert np.allclose(p.beam.EI, 9.77e6) and np.allclose(p.beam.GJ, 0.987e6)
    assert p.flight.rho == pytest.approx(1.02) and p.flight.mach == 0.0
    assert p.surfaces == () and p.sensors is None
    assert p.aero.n_chord_le == 0 and p.aero.n_chord_te == 0


def test_control_sections_are_typed_and_frozen(seed_dict):
    d = copy.deepcopy(seed_dict)
    d["actuators"] = {"mixing": [1.0, 0.5, 1.0, 0.5]}
    d["weights"] = {"dist_gain": 0.2}
    d["design"] = {"speed": 22.0, "delay_speeds": [20, 21]}
    p = parse_problem(d)
    assert isinstance(p.actuators, ActuatorSettings) and p.actuators.mixing == (1.0, 0.5, 1.0, 0.5)
    assert isinstance(p.weights, WeightSettings) and p.weights.dist_gain == 0.2
    assert isinstance(p.design, DesignSettings) and p.design.speed == 22.0
    assert p.design.delay_speeds == (20.0, 21.0)  # lists become tuples of floats
    assert p.design.rfa_lags == DesignSettings().rfa_lags  # unset keys: the class default
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.design.speed = 3.0
    for sec, key in (("actuators", "omega"), ("weights", "w"), ("design", "foo")):
        dd = copy.deepcopy(seed_dict)
        dd[sec] = {key: 1.0}
        with pytest.raises(InputError, match=rf"^{sec}\.{key} .*unknown key"):
            parse_problem(dd)


def test_with_overrides_validates_like_a_file():
    p = load_problem()
    q = p.with_overrides(design={"synthesis": "riccati", "delay_speeds": (20.0, 21.0)}, weights={"dist_gain": 0.0})
    assert q.design.synthesis == "riccati" and q.design.delay_speeds == (20.0, 21.0) and q.weights.dist_gain == 0.0
    assert p.design.synthesis == "lmi" and p.weights.dist_gain == 0.1  # the original is unchanged
    assert q.source == p.source and q.beam is p.beam
    assert p.with_overrides() is p and p.with_overrides(design={}) is p
    for over, key in (({"design": {"rfa_lags": 0}}, "design.rfa_lags"), ({"design": {"bogus": 1}}, "design.bogus"),
                      ({"design": {"synthesis": "hinf"}}, "design.synthesis"),
                      ({"design": {"check_speeds": [10.0, float("nan")]}}, "design.check_speeds[1]"),
                      ({"weights": {"per_scale": [1.0, 2.0, 3.0]}}, "weights.per_scale"),
                      ({"actuators": {"a3": 1e9}}, "actuators.a3")):
        with pytest.raises(InputError) as e:
            p.with_overrides(**over)
        assert str(e.value).startswith(key + " "), str(e.value)


def test_non_utf8_file_refused(tmp_path):
    f = tmp_path / "latin1.toml"
    f.write_bytes(seed_wing_path().read_bytes().replace(b"Seed-paper", b"Seed-paper \xe9"))
    with pytest.raises(InputError, match="UTF-8"):
        load_problem(f)
    with pytest.raises(InputError, match="existing TOML"):
        load_problem(tmp_path)  # a folder


@pytest.mark.parametrize("name", ["a\u0000b", "x" * 300, "..", ".", ".cache", "a b", " seed", "a/b", "a\\b", "",
                                  "NUL", "con.txt", "-rf", "naïve"])
def test_unsafe_names_refused(seed_dict, name):
    d = copy.deepcopy(seed_dict)
    d["name"] = name
    with pytest.raises(InputError, match="^name ") as e:
        parse_problem(d)
    assert "results folder" in str(e.value)


@pytest.mark.parametrize("name", ["seed_wing", "goland", "wing-2", "w.v2", "A" * 64])
def test_safe_names_accepted(seed_dict, name):
    d = copy.deepcopy(seed_dict)
    d["name"] = name
    assert parse_problem(d).name == name and check_name(name) == name


def test_memory_estimate_scales_with_sizes():
    p = load_problem()
    est = p.memory_estimate()
    assert est["aero"] == pytest.approx(48.0 * 1920**2)  # 1920 boxes: ~177 MB
    assert est["structure"] == pytest.approx(40.0 * 39**2)


def test_defaults_for_optional_keys(seed_dict):
    d = copy.deepcopy(seed_dict)
    del d["aero"], d["beam"]["damping_ratio"], d["flight"]["mach"], d["surfaces"]["LEI"]["inertia"]
    d["surfaces"]["LEI"]["mass"] = 0.0
    d["surfaces"]["LEI"]["static_moment"] = 0.0
    p = parse_problem(d)
    assert p.beam.damping_ratio == 0.01 and p.flight.mach == 0.0
    assert p.aero.n_span == 96 and len(p.aero.k_values) == 16
    assert p.surface("LEI").inertia == 0.0


def test_per_element_arrays(seed_dict):
    d = copy.deepcopy(seed_dict)
    d["beam"]["EI"] = [20.0 + i for i in range(12)]
    p = parse_problem(d)
    assert np.allclose(p.beam.EI, 20.0 + np.arange(12))


def test_frozen(seed_dict):
    p = parse_problem(seed_dict)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.name = "x"
    with pytest.raises(ValueError):
        p.beam.GJ[0] = 1.0


def _set(path, value):
    def mut(d):
        keys = path.split(".")
        t = d
        for k in keys[:-1]:
            t = t[k]
        if value is _DELETE:
            del t[keys[-1]]
        else:
            t[keys[-1]] = value
    return mut


_DELETE = object()

# (mutation, dotted key expected in the message, fragment of the rule)
BAD = {
    "unknown top-level section": (_set("extras", {"a": 1}), "extras", "unknown key"),
    "unknown key in a section": (_set("beam.EA", 1.0), "beam.EA", "unknown key"),
    "missing key": (_set("beam.GJ", _DELETE), "beam.GJ", "missing"),
    "missing section": (_set("flight", _DELETE), "flight", "missing"),
    "wrong type (string)": (_set("planform.chord", "0.2"), "planform.chord", "number"),
    "wrong type (bool)": (_set("beam.mass", True), "beam.mass", "number"),
    "non-integer element count": (_set("beam.n_elements", 12.0), "beam.n_elements", "integer"),
    "non-positive length": (_set("planform.semispan", 0.0), "planform.semispan", "> 0"),
    "non-positive stiffness": (_set("beam.EI", -1.0), "beam.EI", "> 0"),
    "per-element array of wrong length": (_set("beam.GJ", [1.0] * 11), "beam.GJ", "n_elements = 12"),
    "entry of per-element array": (_set("beam.mass", [1.0] * 5 + [0.0] + [1.0] * 6), "beam.mass[5]", "> 0"),
    "elastic axis outside chord": (_set("beam.x_ea", 1.2), "beam.x_ea", "(0, 1)"),
    "inertia below parallel-axis term": (_set("beam.I_alpha", 1e-5), "beam.I_alpha", "centre of mass"),
    "damping ratio": (_set("beam.damping_ratio", 1.5), "beam.damping_ratio", "[0, 1)"),
    "surface beyond the span": (_set("surfaces.TEO.y_end", 1.3), "surfaces.TEO.y_end", "semispan"),
    "surface negative start": (_set("surfaces.LEI.y_start", -0.1), "surfaces.LEI.y_start", "semispan"),
    "y_start >= y_end": (_set("surfaces.TEI.y_end", 0.3), "surfaces.TEI.y_end", "> y_start"),
    "surfaces overlap on one edge": (_set("surfaces.LEO.y_start", 0.5), "surfaces.LEO.y_start", "overlap"),
    "hinge outside (0,1)": (_set("surfaces.TEI.hinge", 1.0), "surfaces.TEI.hinge", "(0, 1)"),
    "LE hinge aft of TE hinge": (_set("surfaces.LEO.hinge", 0.8), "surfaces.LEO.hinge", "TEO hinge"),
    "missing surface": (_set("surfaces.TEO", _DELETE), "surfaces.TEO", "missing"),
    "unknown surface": (_set("surfaces.MID", {"y_start": 0.0, "y_end": 0.1, "hinge": 0.5}), "surfaces.MID", "unknown"),
    "surface mass negative": (_set("surfaces.LEI.mass", -0.1), "surfaces.LEI.mass", ">= 0"),
    "node that does not exist": (_set("sensors.performance_node", 13), "sensors.performance_node", "1..12"),
    "clamped node as sensor": (_set("sensors.accel_nodes", [0, 12]), "sensors.accel_nodes[0]", "clamped"),
    "repeated sensor node": (_set("sensors.accel_nodes", [7, 7]), "sensors.accel_nodes", "repeat"),
    "density <= 0": (_set("flight.rho", 0.0), "flight.rho", "> 0"),
    "Mach >= 1": (_set("flight.mach", 1.0), "flight.mach", "[0, 1)"),
    "negative Mach": (_set("flight.mach", -0.1), "flight.mach", "[0, 1)"),
    "unknown aero model": (_set("aero.model", "panel"), "aero.model", "dlm"),
    "k not increasing": (_set("aero.k_values", [0.0, 0.5, 0.5, 1.0]), "aero.k_values[2]", "increasing"),
    "negative k": (_set("aero.k_values", [-0.1, 0.5]), "aero.k_values[0]", ">= 0"),
    "more modes than DOFs": (_set("aero.n_modes", 37), "aero.n_modes", "36"),
    "zero boxes": (_set("aero.n_chord_te", 0), "aero.n_chord_te", ">= 1"),
    "wall not bool": (_set("aero.wall", 1), "aero.wall", "true or false"),
    "name with slash": (_set("name", "a/b"), "name", "results folder"),
    "name not a string": (_set("name", 3), "name", "string"),
    "section not a table": (_set("design", 3), "design", "table"),
    "design value of the wrong type": (_set("design", {"rfa_lags": 6.0}), "design.rfa_lags", "integer"),
    "LMI back-off 0 (a value, not unset)": (_set("design", {"lmi_backoff": 0.0}), "design.lmi_backoff", "> 0"),
    "design list of strings": (_set("design", {"delay_speeds": ["20"]}), "design.delay_speeds[0]", "number"),
    "weights unstable": (_set("weights", {"per_den": [1.0, -20.0]}), "weights.per_den", "stable"),
    "weights per_scale length": (_set("weights", {"per_scale": [10.0]}), "weights.per_scale", "2 numbers"),
    "actuator mixing length": (_set("actuators", {"mixing": [1.0, 1.0]}), "actuators.mixing", "4 numbers"),
    "actuator unstable servo": (_set("actuators", {"a3": 1e9}), "actuators.a3", "Routh"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_refused(seed_dict, case):
    mutate, key, rule = BAD[case]
    d = copy.deepcopy(seed_dict)
    mutate(d)
    with pytest.raises(InputError) as err:
        parse_problem(d)
    msg = str(err.value)
    assert msg.startswith((key + " ", key + "[")), msg
    assert rule in msg, msg


def test_bad_files(tmp_path):
    with pytest.raises(InputError, match="existing TOML"):
        load_problem(tmp_path / "nope.toml")
    f = tmp_path / "bad.toml"
    f.write_text("name = [")
    with pytest.raises(InputError, match="valid TOML"):
        load_problem(f)
    with pytest.raises(InputError, match="valid TOML"):
        loads_problem("[beam\n")


def test_beam_properties_direct():
    b = BeamProperties(4, EI=2.0, GJ=1.0, mass=1.0, I_alpha=0.1, x_ea=0.4, x_cg=0.5, chord=1.0)
    assert b.EI.shape == (4,)
    assert np.allclose(b.offset, 0.1) and np.allclose(b.static_moment, 0.1)
    with pytest.raises(InputError, match="beam.EI"):
        BeamProperties(4, EI=[1.0, 2.0], GJ=1.0, mass=1.0, I_alpha=0.1, x_ea=0.4, x_cg=0.5)
    with pytest.raises(InputError, match="beam.n_elements"):
        BeamProperties(0, EI=1.0, GJ=1.0, mass=1.0, I_alpha=0.1, x_ea=0.4, x_cg=0.5)
    with pytest.raises(InputError, match="beam.GJ"):
        BeamProperties(2, EI=1.0, GJ=float("nan"), mass=1.0, I_alpha=0.1, x_ea=0.4, x_cg=0.5)


@settings(max_examples=60, deadline=None)
@given(a=st.floats(0.0, 1.2), b=st.floats(0.0, 1.2), c=st.floats(0.0, 1.2), d=st.floats(0.0, 1.2))
@example(a=0.0, b=0.5 + 1e-13, c=0.5, d=1.0)  # touching within the tolerance: accepted
@example(a=0.0, b=0.5 + 1e-9, c=0.5, d=1.0)  # a real overlap: refused
def test_property_surface_spans(seed_dict, a, b, c, d):
    """Inner [a, b] and outer [c, d] trailing-edge spans: accepted exactly when the rules hold."""
    dd = copy.deepcopy(seed_dict)
    dd["surfaces"]["TEI"].update(y_start=a, y_end=b)
    dd["surfaces"]["TEO"].update(y_start=c, y_end=d)
    # keep the leading-edge surfaces out of the way of the hinge-order rule (hinges differ anyway)
    # the parser lets surfaces on one edge touch within 1e-12 x semispan (rounding of shared edges)
    valid = (0 <= a < 1.2) and (a < b <= 1.2) and (0 <= c < 1.2) and (c < d <= 1.2) and b <= c + 1e-12 * 1.2
    if valid:
        p = parse_problem(dd)
        assert p.surface("TEI").span == pytest.approx(b - a)
    else:
        with pytest.raises(InputError, match=r"^surfaces\.TE[IO]\."):
            parse_problem(dd)
