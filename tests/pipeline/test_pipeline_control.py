"""Control stages of the pipeline on a coarse seed wing: synthesis, reduction, delay, tuning.

Every number the pipeline reports is re-checked here by an independent computation.
"""
from __future__ import annotations

import json

import control
import numpy as np
import pytest

from asedesign.cli import main
from asedesign.delay import rightmost_roots
from asedesign.wing.delay import wing_delayed_loop
from asedesign.pipeline.cache import Cache
from asedesign.pipeline.design import run_design
from asedesign.problem import loads_problem
from asedesign.reduction import lower_lft
from test_pipeline_design import small_seed_text


#: a short tuning (the stage's own tests live in tests/unit/tuning/)
TUNE_FAST = "tune_rounds = 1\ntune_epigraph_iter = 10\ntune_check_speeds = [10.0, 20.0, 23.0]\n"


@pytest.fixture(scope="module")
def coarse_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("coarse")
    p = loads_problem(small_seed_text('[design]\nsynthesis = "riccati"\n' + TUNE_FAST))
    return run_design(p, out_dir=d / "seed", cache=Cache(d / "cache"), figures=False)


def test_synthesis_certificate_and_speed_checks(coarse_run):
    S = coarse_run.summary["synthesis"]
    K = coarse_run.objects["controller"]
    gp = coarse_run.objects["generalized_plant"]
    cl = lower_lft(gp.sys, K, nmeas=2, ncon=2)
    assert np.max(np.linalg.eigvals(cl.A).real) < 0
    # norm by a frequency sweep (independent of the Hamiltonian method used in the certificate)
    w = np.logspace(-1, 4, 3000)
    peak = max(np.linalg.svd(cl(1j * x), compute_uv=False)[0] for x in w)
    assert peak <= S["closed_loop_hinf"] * (1 + 1e-6)
    assert peak >= S["closed_loop_hinf"] * (1 - 1e-2)
    assert S["closed_loop_hinf"] <= S["gamma"] * (1 + 1e-3)


def test_reduction_reports_true_stability(coarse_run):
    R = coarse_run.summary["reduction"]
    Kr = coarse_run.objects["controller_reduced"]
    gp = coarse_run.objects["generalized_plant"]
    assert Kr.nstates == R["order"] == 5
    cl = lower_lft(gp.sys, Kr, nmeas=2, ncon=2)
    assert (np.max(np.linalg.eigvals(cl.A).real) < 0) == R["closed_loop_stable"]


def test_critical_delay_brackets_a_stability_switch(coarse_run):
    D = coarse_run.summary["delay"]
    V0 = 20.0
    tc = D["critical_delay_s"][f"{V0:g}"]
    assert np.isfinite(tc) and tc > 0
    loop = wing_delayed_loop(coarse_run.objects["system"], coarse_run.objects["actuators"],
                             coarse_run.objects["controller_reduced"], V0, 1.225)
    below = rightmost_roots(loop.matrices(), [0.0, 0.98 * tc], count=6).spectral_abscissa
    above = rightmost_roots(loop.matrices(), [0.0, 1.02 * tc], count=6).spectral_abscissa
    assert below < 0 < above
    sims = D["simulations_at_20_m_s"]
    assert sims["0.5tc"]["decays"] and sims["0.9tc"]["decays"] and not sims["1.2tc"]["decays"]
    g = sims["1.2tc"]
    # coarse mesh, slow growth: 15 % here; the seed wing at full mesh is checked to 2 % in the slow
    # end-to-end test
    assert g["envelope_rate"] == pytest.approx(g["spectral_abscissa"], rel=0.15)


def test_tuning_reports_status_and_verification(coarse_run):
    T = coarse_run.summary["tuning"]
    assert T["order"] == 5 and T["status"] in {"optimal", "optimal_inaccurate", "max_iterations", "failed",
                                               "numerical_error", "infeasible"}
    assert set(T["critical_delay_s"]) == {"20", "21", "22", "23"}
    assert T["margin_model"] == "interval"  # the default way the SQP sees (b)


@pytest.mark.slow  # three commands, each running the chain up to its stage (about 25 s)
def test_stage_commands(tmp_path, capsys):
    f = tmp_path / "coarse.toml"
    f.write_text(small_seed_text())
    assert main(["synthesize", str(f), "--riccati", "--json", "--out", str(tmp_path / "o")]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["closed_loop_hinf"] <= s["gamma"] * (1 + 1e-3) and s["controller_order"] > 5
    assert main(["delay", str(f), "--riccati", "--json", "--out", str(tmp_path / "o"), "--speeds", "20", "23"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d["critical_delay_s"]) == {"20", "23"}
    # without --controller, reduce works on the wing's own synthesized controller
    assert main(["reduce", str(f), "--riccati", "--order", "5", "--json", "--out", str(tmp_path / "o")]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["order"] == 5 and r["closed_loop_stable"] is True and r["hinf_reduced"] >= r["hinf_full"] * (1 - 1e-9)


def test_rerun_takes_tuning_from_cache_and_writes_every_figure(coarse_run, tmp_path):
    from asedesign.wing.delay import wing_critical_delays

    cache = Cache(coarse_run.out_dir.parent / "cache")
    r2 = run_design(coarse_run.problem, out_dir=tmp_path / "seed", cache=cache, figures=True)
    cached = {s.name: s.cached for s in r2.stages}
    for name in ("coupling: GAFs", "rfa: minimum state", "synthesis: H-infinity (riccati)", "reduction: balanced truncation",
                 "delay: critical delays", "tuning: fixed order, exact delay"):
        assert cached[name], name
    assert not cached["structure: modes"]
    # the cached stages give the numbers the computed ones gave
    s1 = json.loads((coarse_run.out_dir / "summary.json").read_text())
    s2 = json.loads((tmp_path / "seed" / "summary.json").read_text())
    for stage in ("synthesis", "reduction", "delay"):
        assert {k: v for k, v in s2[stage].items() if k != "cached"} == {k: v for k, v in s1[stage].items() if k != "cached"}
    for name in ("controller_full.npz", "controller_reduced.npz"):
        with np.load(coarse_run.out_dir / name) as a, np.load(tmp_path / "seed" / name) as b:
            for m in "ABCD":
                np.testing.assert_array_equal(a[m], b[m])
    T1, T2 = coarse_run.summary["tuning"], r2.summary["tuning"]
    assert T2["cached"] and not T1["cached"]
    for k in ("status", "feasible", "critical_delay_s", "abscissa", "order"):
        assert T2[k] == T1[k]
    with np.load(coarse_run.out_dir / "controller_tuned.npz") as a, np.load(tmp_path / "seed" / "controller_tuned.npz") as b:
        for m in "ABCD":
            np.testing.assert_array_equal(a[m], b[m])
    # the restored controller really has the stored critical delay (recomputed by the crossing method)
    tc = wing_critical_delays(r2.objects["system"], r2.objects["actuators"], r2.objects["controller_tuned"], [20.0],
                              1.225).critical_delay_s[20.0]
    assert tc == pytest.approx(T2["critical_delay_s"]["20"], rel=1e-9, abs=1e-12)
    # before/after grid: the "before" column at tau_d, V_d is the reduced controller's abscissa
    C = r2.summary["tuning_comparison"]
    loop = wing_delayed_loop(r2.objects["system"], r2.objects["actuators"], r2.objects["controller_reduced"], 23.0, 1.225)
    ref = rightmost_roots(loop.matrices(), [0.0, 0.014], count=4).spectral_abscissa
    assert C["abscissa_at_design_before"] == pytest.approx(ref, abs=1e-9)
    figs = {"modes.png", "cp_maps.png", "rfa_fit.png", "root_locus.png", "vg.png", "hsv.png", "rightmost_roots.png",
            "time_histories.png", "tuning_before_after.png"}
    assert figs <= {p.name for p in (tmp_path / "seed").glob("*.png")}
    report = (tmp_path / "seed" / "report.md").read_text()
    assert all(f"]({f})" in report for f in figs)


def test_tuning_cache_key_follows_inputs(coarse_run):
    from asedesign.pipeline.design import DesignRun, control_cache_key, tuning_cache_key

    p = coarse_run.problem
    c0 = control_cache_key(p, "rfa-a")
    assert control_cache_key(loads_problem(small_seed_text('[design]\nsynthesis = "riccati"\n' + TUNE_FAST)),
                             "rfa-a") == c0
    assert control_cache_key(loads_problem(small_seed_text(
        '[weights]\nnoise_num = [0.02]\n[design]\nsynthesis = "riccati"\n' + TUNE_FAST)), "rfa-a") != c0
    assert control_cache_key(p, "rfa-b") != c0
    assert control_cache_key(loads_problem(small_seed_text('[design]\nsynthesis = "riccati"\ntune_margin_factor = 1.4\n' + TUNE_FAST)),
                             "rfa-a") == c0  # a tuning-only setting does not rerun synthesis
    run = DesignRun(problem=p, out_dir=coarse_run.out_dir, objects=dict(coarse_run.objects))
    k0 = tuning_cache_key(run, p, "rfa-a")
    assert tuning_cache_key(run, loads_problem(small_seed_text('[design]\nsynthesis = "riccati"\n' + TUNE_FAST)),
                            "rfa-a") == k0
    pw = loads_problem(small_seed_text('[weights]\nnoise_num = [0.02]\n[design]\nsynthesis = "riccati"\n' + TUNE_FAST))
    assert tuning_cache_key(run, pw, "rfa-a") != k0           # a weight
    assert tuning_cache_key(run, p, "rfa-b") != k0            # the aerodynamics
    Kr = run.objects["controller_reduced"]
    run.objects["controller_reduced"] = control.ss(Kr.A, Kr.B, 1.001 * Kr.C, Kr.D)
    assert tuning_cache_key(run, p, "rfa-a") != k0            # the controller being tuned


def test_weight_change_reruns_synthesis_onward(coarse_run, tmp_path):
    cache = Cache(coarse_run.out_dir.parent / "cache")  # warm: every entry of the coarse run
    p = loads_problem(small_seed_text('[weights]\nnoise_num = [0.02]\n[design]\nsynthesis = "riccati"\n'
                                      + TUNE_FAST))
    r = run_design(p, out_dir=tmp_path / "w", cache=cache, figures=False, stop_after="synthesis")
    cached = {s.name: s.cached for s in r.stages}
    assert cached["coupling: GAFs"] and cached["rfa: minimum state"]
    assert not cached["synthesis: H-infinity (riccati)"]
    # a new controller for the new weight (not the cached one)
    K0, K1 = coarse_run.objects["controller"], r.objects["controller"]
    assert K1.nstates == K0.nstates
    resp = [np.array([K(1j * w) for w in (1.0, 30.0, 100.0)]) for K in (K0, K1)]  # realization-independent
    assert np.max(np.abs(resp[1] - resp[0])) > 1e-3 * np.max(np.abs(resp[0]))


def _tuning_entry(cache_dir):
    (f,) = sorted(cache_dir.glob("tuning-*.npz"))
    return f


def test_edited_tuning_entry_is_recomputed(coarse_run, tmp_path, caplog):
    """A cached tuned controller edited (D + 5, claims unchanged, digest not recomputed) is a miss
    with one warning naming the file; the tuning reruns and gives the clean run's numbers."""
    import logging
    import shutil

    from asedesign.pipeline.cache import npz_bytes, read_npz

    shutil.copytree(coarse_run.out_dir.parent / "cache", tmp_path / "cache")
    f = _tuning_entry(tmp_path / "cache")
    arr = read_npz(f)
    arr["D"] = arr["D"] + 5.0
    f.write_bytes(npz_bytes(arr))
    caplog.set_level(logging.WARNING)
    r = run_design(coarse_run.problem, out_dir=tmp_path / "seed", cache=Cache(tmp_path / "cache"), figures=False)
    w = [x for x in caplog.records if x.levelno >= logging.WARNING]
    assert len(w) == 1 and str(f) in w[0].getMessage()
    assert not {s.name: s.cached for s in r.stages}["tuning: fixed order, exact delay"]
    T0, T1 = coarse_run.summary["tuning"], r.summary["tuning"]
    assert T1["order"] == T0["order"] and T1["status"] == T0["status"] and T1["feasible"] == T0["feasible"]
    for k in ("critical_delay_s", "abscissa_at_tau_d"):
        assert T1[k] == pytest.approx(T0[k], rel=1e-6, abs=1e-9)
    with np.load(coarse_run.out_dir / "controller_tuned.npz") as a, np.load(tmp_path / "seed" / "controller_tuned.npz") as b:
        np.testing.assert_allclose(b["D"], a["D"], rtol=1e-6, atol=1e-9)


def test_resigned_tuning_entry_fails_recertification(coarse_run):
    """Edits that keep the digest valid are caught by re-certifying the tuned controller on the
    delay module's loop: a changed controller, a false stability claim."""
    from asedesign.pipeline.stages import Tuning, certify_tuning
    from asedesign.settings import design_settings

    from asedesign.pipeline.cache import read_npz

    arr = Tuning.from_arrays(read_npz(_tuning_entry(coarse_run.out_dir.parent / "cache")))
    d = design_settings(coarse_run.problem)
    args = (coarse_run.objects["system"], coarse_run.objects["actuators"], d, 1.225)
    assert certify_tuning(arr, *args) == ""
    bad = Tuning(arr.A, arr.B, arr.C, arr.D + 5.0, arr.summary)
    assert "spectral abscissa" in certify_tuning(bad, *args)
    lie = {**arr.summary, "abscissa_at_tau_d": {k: v + 0.5 for k, v in arr.summary["abscissa_at_tau_d"].items()}}
    assert certify_tuning(Tuning(arr.A, arr.B, arr.C, arr.D, lie), *args) != ""


# --- issue 21: certificates behind the report, signal names in the files ----------------------------
def test_design_delay_certificate_agrees_with_the_critical_delays(coarse_run):
    """The stability table's verdict for the reduced and the tuned controller at tau_d is that of
    the crossing method's critical delays (another algorithm): stable at V iff tau_d < tau_c(V)."""
    cert = coarse_run.summary["certificates"]
    tau = cert["tau_d_s"]
    assert tau == 0.014 and set(cert["controllers"]) == {"full", "reduced", "tuned"}
    d = coarse_run.problem.design
    assert cert["speeds_m_s"] == sorted(set(d.check_speeds) | set(d.delay_speeds) | {d.speed} | set(d.tune_check_speeds))
    for name, tc in (("reduced", coarse_run.summary["delay"]["critical_delay_s"]),
                     ("tuned", coarse_run.summary["tuning"]["critical_delay_s"])):
        c = cert["controllers"][name]
        for V, t in tc.items():
            if isinstance(t, (int, float)) and np.isfinite(t) and abs(t - tau) > 1e-4:
                assert (float(V) in c["stable_at_m_s"]) == (tau < t), (name, V, t)
        assert sorted(c["stable_at_m_s"] + c["unstable_at_m_s"]) == cert["speeds_m_s"]


def test_controller_poles_are_told_apart_from_loop_roots(coarse_run):
    """At V_d a loop root labelled a controller pole is within 1 % of an eigenvalue of A_K, and the
    reported aeroelastic root is none."""
    for name, key in (("full", "controller"), ("reduced", "controller_reduced"), ("tuned", "controller_tuned")):
        a = coarse_run.summary["certificates"]["controllers"][name]["at_design"]
        poles = np.linalg.eigvals(coarse_run.objects[key].A)
        for (re_, im), own in zip(a["roots"], a["roots_are_controller_poles"]):
            near = np.min(np.abs(poles - complex(re_, im))) <= 0.01 * np.abs(poles[np.argmin(np.abs(poles - complex(re_, im)))])
            assert near == own
        if a["aeroelastic_root"] is not None:
            z = complex(*a["aeroelastic_root"])
            assert not a["roots_are_controller_poles"][a["roots"].index(a["aeroelastic_root"])]
            assert z.real <= a["loop_abscissa"] + 1e-12


def test_report_states_checked_speeds_warnings_and_solver_status(coarse_run):
    report = (coarse_run.out_dir / "report.md").read_text()
    cert = coarse_run.summary["certificates"]
    assert "## Claims and the certificate behind each" in report
    assert f"## Stability of every delivered controller at the design delay tau_d = {cert['tau_d_s']:g} s" in report
    section = report.split("## Stability of every delivered controller")[1].split("###")[0]
    rows = [ln.split("|")[1].strip().split(" ")[0] for ln in section.splitlines() if ln.startswith("| ")][1:]
    assert rows == [f"{V:g}" for V in cert["speeds_m_s"]]  # one row per checked speed, nothing else
    unstable = [c for c in cert["controllers"].values() if c["unstable_at_m_s"]]
    assert ("## Warnings" in report) == bool(unstable or any(
        r != "optimal" for r in (coarse_run.summary["rfa"]["status"], coarse_run.summary["tuning"]["status"])))
    for c in unstable:
        assert f"The **{c['label']} controller ({c['order']} states) is unstable at" in report
        assert report.index("## Warnings") < report.index("## Headline numbers")
    assert f"`{coarse_run.summary['tuning']['status']}`" in report
    assert "from 10 to 25" not in report and "stable from" not in report


def test_report_warnings_name_every_failure():
    from asedesign.pipeline.report import report_warnings

    S = {"certificates": {"tau_d_s": 0.014, "controllers": {"reduced": {
        "label": "reduced", "order": 5, "unstable_at_m_s": [20.0], "stable_at_m_s": [21.0],
        "rightmost_root": {"20": [0.227, 36.85], "21": [-0.1, 30.0]}, "verified": {"20": True, "21": False}}}},
        "delay": {"critical_delay_s": {"20": 0.0117}},
        "rfa": {"status": "optimal_inaccurate", "raw_status": "solved_inaccurate"},
        "tuning": {"status": "optimal", "raw_status": "x", "requirements": {"a_stable": False}, "verification_passed": True}}
    w = "\n".join(report_warnings(S))
    assert "reduced controller (5 states) is unstable at 20 m/s" in w and "+0.227 ± 36.85j" in w and "0.0117 s" in w
    assert "not complete at 21 m/s" in w
    assert "rfa solver" in w and "`optimal_inaccurate`" in w and "tuning solver" not in w
    assert "a stable is not met" in w
    assert report_warnings({}) == []


def test_npz_files_carry_signal_names(coarse_run):
    from asedesign.controllers import load_controller

    sensors = ["acc_node7", "acc_node12"]
    for name in ("controller_full.npz", "controller_reduced.npz", "controller_tuned.npz"):
        with np.load(coarse_run.out_dir / name) as a:
            assert list(a["inputs"]) == sensors and list(a["outputs"]) == ["beta_ac_EI", "beta_ac_EO"]
        spec = load_controller(coarse_run.out_dir / name, problem=coarse_run.problem)
        assert list(spec.inputs) == sensors
    with np.load(coarse_run.out_dir / "generalized_plant.npz") as g:
        n_in, n_out = g["B"].shape[1], g["C"].shape[0]
        assert len(g["inputs"]) == n_in and len(g["outputs"]) == n_out and len(g["states"]) == g["A"].shape[0]
        y = [str(n) for n in g["outputs"][-int(g["nmeas"]):]]  # measured outputs, named after the sensors
        assert len(y) == 2 and all(n.endswith(sn) for n, sn in zip(y, sensors)), y
    K = coarse_run.objects["controller_reduced"]
    assert list(K.input_labels) == sensors and list(K.output_labels) == ["beta_ac_EI", "beta_ac_EO"]


def test_report_states_the_riccati_cross_check_of_an_lmi_design():
    from asedesign.pipeline.report import checked_claims

    sy = {"controller_order": 38, "method": "lmi", "closed_loop_hinf": 0.4717, "gamma": 0.4731, "status": "optimal",
          "stable_at_speeds_m_s": [23.0], "closed_loop_max_real_pole_pade": {"23": -0.04}, "gamma_opt": 0.47169,
          "gamma_riccati": 0.47168}
    rows = [c for c, _ in checked_claims({"synthesis": sy})]
    assert any("gamma_opt = 0.47169 against the Riccati optimum 0.47168 (relative difference +2.1e-05)" in c for c in rows)
    rows = [r for r in checked_claims({"synthesis": {**sy, "gamma_riccati": None}}) if "Riccati" in r[0]]
    assert rows == [("Riccati cross-check of the LMI optimum not available (control.hinfsyn failed on this plant)",
                     "not checked")]
    assert not any("Riccati" in c for c, _ in checked_claims({"synthesis": {**sy, "method": "riccati"}}))


def test_report_says_which_full_order_controller_was_delivered():
    from asedesign.pipeline.report import checked_claims

    sy = {"controller_order": 38, "method": "lmi", "closed_loop_hinf": 0.47304, "gamma": 0.473096, "status": "optimal",
          "stable_at_speeds_m_s": [23.0], "closed_loop_max_real_pole_pade": {"23": -0.04}, "gamma_opt": 0.47168,
          "gamma_riccati": 0.47168, "source": "central",
          "lmi_reconstruction": {"source": "direct", "order": 36, "closed_loop_hinf": 0.4716803, "delivered": False}}
    rows = [c for c, _ in checked_claims({"synthesis": sy})]
    assert any("central controller at the LMI's level gamma_b = 0.473096" in c and "(`direct`, 36 states" in c for c in rows)
    refused = {**sy, "source": "direct", "lmi_reconstruction": {**sy["lmi_reconstruction"], "delivered": True,
                                                                "central_refused": "P.D21 = rank 0"}}
    rows = [c for c, _ in checked_claims({"synthesis": refused})]
    assert any("the central controller was refused: P.D21 = rank 0" in c for c in rows)
    assert not any("delivered:" in c for c, _ in checked_claims({"synthesis": {**sy, "lmi_reconstruction": None}}))
