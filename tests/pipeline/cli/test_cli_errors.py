"""Bad input on the command line: one line naming the parameter, the value and the rule, exit 2,
before any heavy work (issue 16, items 4-5: the reliability sweep re-created as tests).

Every case runs the CLI in-process with a tripwire on the heavy stages (GAFs, modal analysis, the
design pipeline, the reductions, the DLM): a case that reaches one fails with ``HeavyWork``.
"""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import asedesign
from asedesign.cli import main
from asedesign.problem import seed_wing_path
from locations import REPO



class HeavyWork(BaseException):
    """Raised by the tripwires (a BaseException: the CLI's catch-all for bugs does not catch it)."""


def _small_text(**subs) -> str:
    """The seed wing on a coarse mesh (168 boxes), with ``old -> new`` text substitutions."""
    text = seed_wing_path().read_text(encoding="utf-8")
    for pat, rep in (("n_span = 96", "n_span = 24"), ("n_chord_le = 6", "n_chord_le = 2"),
                     ("n_chord_main = 8", "n_chord_main = 3"), ("n_chord_te = 6", "n_chord_te = 2")):
        text = text.replace(pat, rep)
    for old, new in subs.items():
        assert old in text, old
        text = text.replace(old, new)
    return text


@pytest.fixture
def files(tmp_path):
    """Problem files, controller files and paths the cases refer to (``{name}`` in an argv)."""
    f = {"tmp": tmp_path}

    def prob(name, text=None, raw=None):
        p = tmp_path / f"{name}.toml"
        if raw is not None:
            p.write_bytes(raw)
        else:
            p.write_text(text, encoding="utf-8")
        f[name] = p

    prob("small", _small_text())
    prob("latin1", raw=_small_text().replace("Seed-paper", "Seed-paper \u00e9").encode("latin-1"))
    prob("nul_name", _small_text(**{'name = "seed_wing"': 'name = "a\\u0000b"'}))
    prob("long_name", _small_text(**{'name = "seed_wing"': f'name = "{"w" * 300}"'}))
    prob("dotdot_name", _small_text(**{'name = "seed_wing"': 'name = ".."'}))
    prob("cache_name", _small_text(**{'name = "seed_wing"': 'name = ".cache"'}))
    prob("huge_span", _small_text(**{"n_span = 24": "n_span = 50000"}))
    prob("absurd_span", _small_text(**{"n_span = 24": "n_span = 1000000"}))
    prob("huge_beam", _small_text(**{"n_elements = 12 ": "n_elements = 50000 "}))
    prob("absurd_beam", _small_text(**{"n_elements = 12 ": "n_elements = 20000000000000 "}))
    prob("bad_toml", "name = [\n")
    prob("deep_toml", "a = " + "[" * 100000 + "]" * 100000 + "\n")
    prob("bad_design", _small_text() + "\n[design]\nrfa_lags = 0\n")
    prob("bad_weights", _small_text() + "\n[weights]\nper_den = [1.0, -20.0]\n")
    rng = np.random.default_rng(0)
    A, B, C, D = -np.eye(4) + 0.1 * rng.standard_normal((4, 4)), rng.standard_normal((4, 2)), \
        rng.standard_normal((2, 4)), np.zeros((2, 2))
    np.savez(tmp_path / "k.npz", A=A, B=B, C=C, D=D)
    np.savez(tmp_path / "complex.npz", A=A + 1j * np.eye(4), B=B, C=C, D=D)
    np.savez(tmp_path / "nan.npz", A=np.where(np.eye(4) > 0, np.nan, A), B=B, C=C, D=D)
    np.savez(tmp_path / "no_d.npz", A=A, B=B, C=C)
    np.savez(tmp_path / "object.npz", A=np.array([None, 1], dtype=object), B=B, C=C, D=D)
    np.savez(tmp_path / "badshape.npz", A=A, B=B[:3], C=C, D=D)
    data = (tmp_path / "k.npz").read_bytes()
    (tmp_path / "truncated.npz").write_bytes(data[: len(data) // 2])
    (tmp_path / "empty.npz").write_bytes(b"")
    np.save(tmp_path / "plain.npy", A)
    (tmp_path / "...npz").write_bytes(data)  # stem ".."
    (tmp_path / "afile").write_text("x")
    f["afile"] = tmp_path / "afile"
    for k in list(f):
        f[k] = str(f[k])
    return f


@pytest.fixture
def tripwire(monkeypatch):
    """Make every heavy stage raise HeavyWork."""

    def boom(*a, **k):
        raise HeavyWork("heavy computation started before the input was checked")

    import asedesign.cli.flutter as cli_flutter
    import asedesign.cli.modes as cli_modes
    import asedesign.coupling as coupling
    import asedesign.coupling.gaf as gaf
    import asedesign.pipeline.design as design
    import asedesign.pipeline.robustness as robustness
    import asedesign.reduction as reduction

    for mod, name in ((gaf, "gaf_set"), (coupling, "gaf_set"), (cli_flutter, "gaf_set"),
                      (cli_modes, "modal_analysis"),
                      (design, "run_design"), (robustness, "cached_dof_gafs"), (robustness, "robustness_context"),
                      (reduction, "reduce_controller"), (reduction, "balanced_truncation"),
                      (reduction, "hankel_norm_approximation")):
        monkeypatch.setattr(mod, name, boom)
    import asedesign.aero as aero

    monkeypatch.setattr(aero, "influence_matrix", boom)


# (id, argv, parameter named in the message, fragment of the rule). {x} = files["x"].
CASES = [
    # problem files
    ("problem not UTF-8", ["modes", "{latin1}"], "problem", "UTF-8"),
    ("problem missing", ["modes", "{tmp}/nope.toml"], "problem", "existing TOML"),
    ("problem is a folder", ["flutter", "{tmp}"], "problem", "existing TOML"),
    ("problem not TOML", ["modes", "{bad_toml}"], "problem", "valid TOML"),
    ("problem nested too deeply", ["modes", "{deep_toml}"], "problem", "TOML"),
    ("name with NUL", ["modes", "{nul_name}"], "name", "results folder"),
    ("name of 300 characters", ["modes", "{long_name}"], "name", "1-64 characters"),
    ("name ..", ["modes", "{dotdot_name}"], "name", "results folder"),
    ("name .cache", ["design", "{cache_name}"], "name", "results folder"),
    ("n_span = 1000000", ["flutter", "{absurd_span}"], "aero.n_span", "<= 100000"),
    ("n_span = 50000", ["flutter", "{huge_span}"], "aero.n_span", "memory limit"),
    ("n_span = 50000 (design)", ["design", "{huge_span}", "--out", "{tmp}/o"], "aero.n_span", "--max-memory"),
    ("n_span = 50000 (env limit)", ["rfa", "{huge_span}", "--out", "{tmp}/o"], "aero.n_span", "ASEDESIGN_MAX_MEMORY"),
    ("n_elements = 50000", ["modes", "{huge_beam}"], "beam.n_elements", "memory limit"),
    ("n_elements = 2e13 (hypothesis)", ["modes", "{absurd_beam}"], "beam.n_elements", "<= 100000"),
    ("memory limit lowered", ["flutter", "{small}", "--max-memory", "1M"], "aero.n_span", "limit 1 MiB"),
    ("memory limit lowered (structure)", ["modes", "{small}", "--max-memory", "1K"], "beam.n_elements",
     "limit 1 KiB"),
    ("memory limit not a size", ["modes", "{small}", "--max-memory", "lots"], "--max-memory", "size"),
    ("--blas-threads 0", ["modes", "{small}", "--blas-threads", "0"], "--blas-threads", ">= 1"),
    ("--blas-threads 1.5", ["design", "{small}", "--blas-threads", "1.5"], "--blas-threads", ">= 1"),
    ("bad [design] key, stage command", ["synthesize", "{bad_design}", "--out", "{tmp}/o"], "design.rfa_lags", ">= 1"),
    ("unstable weight, design", ["design", "{bad_weights}", "--out", "{tmp}/o"], "weights.per_den", "stable"),
    # output folders
    ("--out is a file", ["modes", "{small}", "--out", "{afile}"], "--out", "must be a folder"),
    ("--out under a file", ["flutter", "{small}", "--out", "{afile}/sub"], "--out", "can be created"),
    ("--out is a file (design)", ["design", "{small}", "--out", "{afile}"], "--out", "must be a folder"),
    ("--cache-dir is a file", ["design", "{small}", "--out", "{tmp}/o", "--cache-dir", "{afile}"], "--cache-dir",
     "must be a folder"),
    ("reduce output named ..", ["reduce", "--controller", "{tmp}/...npz", "--order", "2"], "--controller",
     "safe results-folder"),
    # controller files
    ("montecarlo controller missing", ["montecarlo", "{small}", "--controller", "{tmp}/missing.npz", "--out", "{tmp}/o"],
     "--controller", "not found"),
    ("montecarlo controller truncated",
     ["montecarlo", "{small}", "--controller", "{tmp}/truncated.npz", "--out", "{tmp}/o"], "--controller", "readable"),
    ("montecarlo controller complex", ["montecarlo", "{small}", "--controller", "{tmp}/complex.npz", "--out", "{tmp}/o"],
     "--controller.A", "real"),
    ("delay --controller missing", ["delay", "{small}", "--controller", "{tmp}/missing.npz", "--out", "{tmp}/o"],
     "controller", "existing .npz"),
    ("delay --controller complex", ["delay", "{small}", "--controller", "{tmp}/complex.npz", "--out", "{tmp}/o"],
     "controller", "real"),
    ("delay --controller unknown name", ["delay", "{small}", "--controller", "paperr", "--out", "{tmp}/o"],
     "controller", "paper"),
    ("montecarlo --workers 0", ["montecarlo", "{small}", "--workers", "0"], "--workers", ">= 1"),
    ("montecarlo --samples 0", ["montecarlo", "{small}", "--samples", "0"], "--samples", ">= 1"),
    ("montecarlo --spread -0.1", ["montecarlo", "{small}", "--spread", "-0.1"], "--spread", ">= 0"),
    ("montecarlo --delays -1", ["montecarlo", "{small}", "--delays", "-1"], "--delays", ">= 0"),
    ("montecarlo --parameters XX", ["montecarlo", "{small}", "--parameters", "XX"], "--parameters", "choice"),
    ("reduce truncated", ["reduce", "--controller", "{tmp}/truncated.npz", "--out", "{tmp}/o"], "--controller",
     "readable"),
    ("reduce empty file", ["reduce", "--controller", "{tmp}/empty.npz", "--out", "{tmp}/o"], "--controller", "readable"),
    ("reduce .npy not .npz", ["reduce", "--controller", "{tmp}/plain.npy", "--out", "{tmp}/o"], "--controller",
     "readable"),
    ("reduce complex A", ["reduce", "--controller", "{tmp}/complex.npz", "--out", "{tmp}/o"], "--controller.A", "real"),
    ("reduce NaN in A", ["reduce", "--controller", "{tmp}/nan.npz", "--out", "{tmp}/o"], "--controller.A", "finite"),
    ("reduce missing D", ["reduce", "--controller", "{tmp}/no_d.npz", "--out", "{tmp}/o"], "--controller", "missing D"),
    ("reduce pickled object array", ["reduce", "--controller", "{tmp}/object.npz", "--out", "{tmp}/o"], "--controller",
     "readable"),
    ("reduce inconsistent sizes", ["reduce", "--controller", "{tmp}/badshape.npz", "--out", "{tmp}/o"],
     "--controller", ""),
    ("reduce --plant truncated",
     ["reduce", "--controller", "{tmp}/k.npz", "--plant", "{tmp}/truncated.npz", "--out", "{tmp}/o"], "--plant",
     "readable"),
    ("reduce --order >= states", ["reduce", "--controller", "{tmp}/k.npz", "--order", "4", "--out", "{tmp}/o"],
     "--order", "< the controller's 4 states"),
    ("reduce --weighted without --plant", ["reduce", "--controller", "{tmp}/k.npz", "--order", "2", "--weighted",
                                           "--out", "{tmp}/o"], "--weighted", "needs --plant"),
    ("reduce --order 0", ["reduce", "--controller", "{tmp}/k.npz", "--order", "0"], "--order", ">= 1"),
    # numeric options: 0 is a value, counts are integers, NaN is refused
    ("rootlocus N = 2.7", ["rootlocus", "{small}", "--speeds", "1", "30", "2.7"], "--speeds N", "integer"),
    ("rootlocus V_MIN = nan", ["rootlocus", "{small}", "--speeds", "nan", "30", "20"], "--speeds V_MIN", "finite"),
    ("rootlocus V_MAX = inf", ["rootlocus", "{small}", "--speeds", "1", "inf", "20"], "--speeds V_MAX", "finite"),
    ("rootlocus V_MAX < V_MIN", ["rootlocus", "{small}", "--speeds", "30", "1", "20"], "--speeds V_MAX", "> V_MIN"),
    ("rootlocus N = 1", ["rootlocus", "{small}", "--speeds", "1", "30", "1"], "--speeds N", ">= 2"),
    ("rootlocus N huge", ["rootlocus", "{small}", "--speeds", "1", "30", "100000000000"], "--speeds N", "memory"),
    ("rootlocus --lags 0", ["rootlocus", "{small}", "--lags", "0"], "--lags", ">= 1"),
    ("rfa --lags 0", ["rfa", "{small}", "--lags", "0"], "--lags", ">= 1"),
    ("tune --order 0", ["tune", "{small}", "--order", "0"], "--order", ">= 1"),
    ("tune --order 2.5", ["tune", "{small}", "--order", "2.5"], "--order", "integer"),
    ("modes --n-modes 0", ["modes", "{small}", "--n-modes", "0"], "--n-modes", ">= 1"),
    ("modes --n-modes > DOFs", ["modes", "{small}", "--n-modes", "1000"], "--n-modes", "36 free"),
    ("flutter --nv 100000000", ["flutter", "{small}", "--nv", "100000000"], "--nv", "memory limit"),
    ("flutter --nv 1", ["flutter", "{small}", "--nv", "1"], "--nv", ">= 2"),
    ("flutter --nv 2.7", ["flutter", "{small}", "--nv", "2.7"], "--nv", "integer"),
    ("flutter --rho 0", ["flutter", "{small}", "--rho", "0"], "--rho", "> 0"),
    ("flutter --vmin nan", ["flutter", "{small}", "--vmin", "nan"], "--vmin", "finite"),
    ("flutter --vmax < --vmin", ["flutter", "{small}", "--vmin", "20", "--vmax", "10"], "--vmax", "> --vmin"),
    ("pressures --k nan", ["pressures", "{small}", "--k", "nan"], "--k", "finite"),
    ("pressures --k -1", ["pressures", "{small}", "--k", "-1"], "--k", ">= 0"),
    ("pressures --mach 1", ["pressures", "{small}", "--mach", "1.0"], "--mach", "[0, 1)"),
    ("delay --speeds 0", ["delay", "{small}", "--speeds", "0"], "--speeds", "> 0"),
    ("delay --speeds nan", ["delay", "{small}", "--speeds", "20", "nan"], "--speeds", "finite"),
    # exclusive options, unknown things
    ("synthesize --lmi --riccati", ["synthesize", "{small}", "--lmi", "--riccati"], "--riccati", "not allowed"),
    ("tune --riccati --lmi", ["tune", "{small}", "--riccati", "--lmi"], "--lmi", "not allowed"),
    ("unknown option", ["modes", "{small}", "--bogus"], None, "unrecognized"),
    ("unknown command", ["frobnicate"], "COMMAND", "invalid choice"),
    ("--model unknown", ["flutter", "{small}", "--model", "panel"], "--model", "invalid choice"),
]


def _argv(argv, files):
    return [a.format(**files) for a in argv]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_exit_2(case, files, tripwire, capsys, monkeypatch, tmp_path):
    _, argv, param, rule = case
    monkeypatch.chdir(tmp_path)  # default results/ folders land in tmp
    rc = main(_argv(argv, files))
    out, err = capsys.readouterr()
    assert rc == 2, (rc, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err and "error:" in lines[0]
    if param:
        assert param in lines[0], lines[0]
    assert rule in lines[0], lines[0]
    # the same with --json: one JSON object on stdout, same exit code
    rc = main(_argv(argv, files) + ["--json"])
    out, err = capsys.readouterr()
    assert rc == 2
    msg = json.loads(out)
    assert set(msg) >= {"error", "parameter"} and rule in msg["error"]
    if param:
        assert msg["parameter"] is not None and (param.startswith(msg["parameter"]) or msg["parameter"] in param
                                                  or param in msg["error"])


def test_unwritable_out_refused_first(files, tripwire, capsys, monkeypatch, tmp_path):
    """A folder without write permission (simulated: the tests may run as root, who can write anywhere)."""
    ro = tmp_path / "ro"
    ro.mkdir()
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **k: False if Path(p) == ro else real(p, mode, **k))
    assert main(["modes", files["small"], "--out", str(ro)]) == 2
    assert "--out" in capsys.readouterr().err
    assert main(["design", files["small"], "--out", str(ro)]) == 2
    assert "must be a writable folder" in capsys.readouterr().err


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root can write to a read-only folder")
def test_unwritable_out_refused_really(files, capsys, tmp_path):  # pragma: no cover - not as root
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o500)
    assert main(["modes", files["small"], "--out", str(ro)]) == 2
    assert "writable" in capsys.readouterr().err


def test_ctrl_c_is_one_line_exit_130(files, monkeypatch, capsys, tmp_path):
    import asedesign.cli.modes as cli_modes

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_modes, "compute", interrupted)
    assert main(["modes", files["small"], "--out", str(tmp_path)]) == 130
    assert capsys.readouterr().err.strip() == "asedesign modes: interrupted"
    assert main(["modes", files["small"], "--out", str(tmp_path), "--json"]) == 130
    assert json.loads(capsys.readouterr().out)["error"] == "interrupted"


def test_ctrl_c_real_signal(files, tmp_path):
    """SIGINT to a running ``asedesign rootlocus`` of the seed wing (its 1920-box GAFs take well over a
    second on any machine): one line, exit 130."""
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=str(REPO))
    proc = subprocess.Popen([sys.executable, "-u", "-c", "import signal, sys, asedesign.cli as c, asedesign.coupling.gaf, asedesign.wing.plant; "
                             # a child of a background job inherits SIGINT ignored (then Python installs
                             # no KeyboardInterrupt handler): restore it, as an interactive shell would have it
                             "signal.signal(signal.SIGINT, signal.default_int_handler); "
                             "c.build_parser(); print('ready', flush=True); sys.exit(c.main(sys.argv[1:]))", "rootlocus", "--out",
                             str(tmp_path / "o")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    assert proc.stdout.readline().strip() == "ready"
    import time

    time.sleep(1.0)  # inside the command
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, (proc.returncode, err[-2000:])
    assert err.strip().splitlines()[-1] == "asedesign rootlocus: interrupted"
    assert "Traceback" not in err


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"asedesign {asedesign.__version__}"


def test_internal_error_is_one_line_exit_1(files, monkeypatch, capsys, tmp_path):
    """A bug (any other exception) is not shown as a bad input: exit 1, one line, the traceback with -v."""
    import asedesign.cli.modes as cli_modes

    monkeypatch.setattr(cli_modes, "compute", lambda *a, **k: 1 / 0)
    assert main(["modes", files["small"], "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "internal error: ZeroDivisionError" in err[0]
    with pytest.raises(ZeroDivisionError):
        main(["-v", "modes", files["small"], "--out", str(tmp_path)])


# ---------------------------------------------------------------------------------------------
# cases of the sweep that were silently wrong and are now right (real computations, small mesh)
# ---------------------------------------------------------------------------------------------
def test_rootlocus_coarse_grid_is_refined_not_false(capsys, tmp_path):
    """``--speeds 1 30 2`` reported flutter at 1.40 m/s with exit 0 (tracking across one 29 m/s step):
    now the grid is refined to the automatic spacing and the flutter speed is the automatic grid's."""
    tiny = tmp_path / "tiny.toml"  # 48 boxes, 3 lags: the GAFs and the RFA in about a second
    tiny.write_text(_small_text(**{"n_span = 24": "n_span = 12", "n_chord_le = 2": "n_chord_le = 1",
                                   "n_chord_main = 3": "n_chord_main = 2", "n_chord_te = 2": "n_chord_te = 1"}))
    base = ["rootlocus", str(tiny), "--json", "--lags", "3"]
    assert main(base + ["--out", str(tmp_path / "a")]) == 0
    auto = json.loads(capsys.readouterr().out)
    assert main(base + ["--out", str(tmp_path / "b"), "--speeds", "1", "30", "2"]) == 0
    out, err = capsys.readouterr()
    coarse = json.loads(out)
    assert "refined" in err and coarse["speeds_refined"] and coarse["n_speeds"] > 100
    assert 10.0 < auto["flutter_speed_m_s"] < 30.0
    assert coarse["flutter_speed_m_s"] == pytest.approx(auto["flutter_speed_m_s"], rel=1e-4)


def test_rootlocus_refinement_rule():
    from asedesign.cli.rootlocus import refined_count

    assert refined_count(15.0, 25.0, 60, 0.228) == 60  # fine enough: used as given
    assert refined_count(1.0, 30.0, 2, 0.228) == 129  # ceil(29 / 0.228) + 1
    assert refined_count(0.0, 1.0, 2, 0.5) == 3  # exact multiple: no extra point


def test_reduce_output_folder_from_a_parent_path(files, capsys, tmp_path, monkeypatch):
    """``reduce --controller ../x.npz`` writes to results/x/, not to ``..``."""
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    assert main(["reduce", "--controller", "../k.npz", "--order", "2", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert all(Path(f).resolve().parent == (work / "results" / "k").resolve() for f in s["figures"])


def test_stage_overrides_reach_the_pipeline_as_data(files, monkeypatch, tmp_path):
    """--lmi/--riccati, --speeds, --order become Problem.with_overrides (the file is not rewritten)."""
    seen = {}

    class Res:
        summary = {"synthesis": {k: 0 for k in ("gamma", "controller_order", "closed_loop_hinf", "solver", "solve_s",
                                                "status", "stable_at_speeds_m_s")},
                   "delay": {"critical_delay_s": 0, "critical_delay_full_order_s": 0},
                   "tuning": {k: 0 for k in ("order", "critical_delay_s", "hinf", "solve_s", "status", "feasible")}}

    def fake_run_design(problem, **kw):
        seen["design"] = problem.design
        seen["stop_after"] = kw["stop_after"]
        seen["blas_threads"] = kw["blas_threads"]
        return Res()

    import asedesign.pipeline.design as design

    monkeypatch.setattr(design, "run_design", fake_run_design)
    before = Path(files["small"]).read_bytes()
    assert main(["synthesize", files["small"], "--lmi", "--out", str(tmp_path / "o"), "--json"]) == 0
    assert seen["design"].synthesis == "lmi" and seen["stop_after"] == "synthesis"
    assert main(["delay", files["small"], "--speeds", "20", "22.5", "--out", str(tmp_path / "o"), "--json"]) == 0
    assert seen["design"].delay_speeds == (20.0, 22.5) and seen["design"].synthesis == "lmi"  # the default
    assert main(["tune", files["small"], "--order", "3", "--riccati", "--out", str(tmp_path / "o"), "--json"]) == 0
    assert seen["design"].controller_order == 3 and seen["design"].tune is True and seen["design"].synthesis == "riccati"
    assert seen["blas_threads"] == 1  # the default pin reaches the pipeline ...
    assert main(["synthesize", files["small"], "--blas-threads", "2", "--out", str(tmp_path / "o"), "--json"]) == 0
    assert seen["blas_threads"] == 2  # ... and so does --blas-threads (run_design would otherwise pin 1 again)
    assert Path(files["small"]).read_bytes() == before


def test_cli_has_no_or_default_pattern():
    """``args.x or default`` turns a given 0 into the default: none left in the CLI."""
    for f in (REPO / "asedesign" / "cli").glob("*.py"):
        for i, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1):
            assert not re.search(r"args\.\w+ or (?!args\.)", line), f"{f.name}:{i}: {line.strip()}"


def test_output_files_follow_the_umask(tmp_path):
    """Atomically written outputs get the mode ``open()`` would give (they were 0600 whatever the umask)."""
    from asedesign.pipeline.cache import atomic_write_text

    old = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "a.json", "{}")
        os.umask(0o077)
        atomic_write_text(tmp_path / "b.json", "{}")
    finally:
        os.umask(old)
    assert (tmp_path / "a.json").stat().st_mode & 0o777 == 0o644
    assert (tmp_path / "b.json").stat().st_mode & 0o777 == 0o600


def test_memory_limit_sources(files, tripwire, capsys, monkeypatch):
    """The limit comes from --max-memory, else $ASEDESIGN_MAX_MEMORY, else half the physical memory."""
    monkeypatch.setenv("ASEDESIGN_MAX_MEMORY", "1M")
    assert main(["flutter", files["small"]]) == 2
    assert "(ASEDESIGN_MAX_MEMORY)" in capsys.readouterr().err
    with pytest.raises(HeavyWork):  # raised by --max-memory: the check passes, the computation would start
        main(["flutter", files["small"], "--max-memory", "1G", "--out", files["tmp"] + "/o"])
    monkeypatch.setenv("ASEDESIGN_MAX_MEMORY", "lots")
    assert main(["flutter", files["small"]]) == 2
    assert "ASEDESIGN_MAX_MEMORY = 'lots'" in capsys.readouterr().err
    monkeypatch.delenv("ASEDESIGN_MAX_MEMORY")
    from asedesign.cli._common import default_memory_limit, parse_memory

    assert 0 < default_memory_limit() < 2**60
    assert parse_memory("16G", "x") == 16 * 2**30 and parse_memory("2e9", "x") == 2e9
    assert parse_memory("512MiB", "x") == 512 * 2**20
