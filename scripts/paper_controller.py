"""The paper's Appendix H controller on our seed wing (issue 20): reproduce, diagnose, calibrate, beat.

Usage::

    OMP_NUM_THREADS=1 python scripts/paper_controller.py reproduce     # issue's numbers
    OMP_NUM_THREADS=1 python scripts/paper_controller.py causes [--only NAME ...]
    OMP_NUM_THREADS=1 python scripts/paper_controller.py structure     # frequency+flutter family
    OMP_NUM_THREADS=1 python scripts/paper_controller.py geometry      # surface spans / hinges
    OMP_NUM_THREADS=1 python scripts/paper_controller.py calibrate --out results/paper_controller.json
    OMP_NUM_THREADS=1 python scripts/paper_controller.py refine    --out results/paper_controller.json
    OMP_NUM_THREADS=1 python scripts/paper_controller.py verify    --out results/paper_controller.json
    OMP_NUM_THREADS=1 python scripts/paper_controller.py fig13     # residuals of problems/seed_wing*.toml
    OMP_NUM_THREADS=1 python scripts/paper_controller.py beat --factor 1.25 --tag b125   # item 4, from the paper's
    OMP_NUM_THREADS=1 python scripts/paper_controller.py beat --start results/paper_beat/b125.npz --factor 1.5 --tag b150
    OMP_NUM_THREADS=1 python scripts/paper_controller.py beat --evaluate results/paper_beat/b150.npz --figures
    OMP_NUM_THREADS=1 python scripts/paper_controller.py bound --orders 3 4 5 8 --time-limit 240 --interval   # 1.2 gamma reachable?

Tables are printed in Markdown (benchmarks/paper_controller.md collects them); ``--out`` merges
the rows into a JSON file. DLM blocks and calibrated beams are cached in ``results/.cache``.

Everything goes through library calls: structure (modes), DOF-level DLM GAFs
(:func:`asedesign.pipeline.robustness.cached_dof_gafs`, cached in ``results/.cache``) projected
exactly on each variant's modes, the minimum-state RFA (6 lags), the plant of eq. (45), the
delayed loop of eq. (47) and :func:`asedesign.delay.critical_delays` (exact delay).

A "variant" changes one thing at a time against today's seed wing; each prints tau_c(V) for
V = 19 ... 23 m/s next to the open-loop flutter point. Geometry changes (surface spans, hinges,
elastic axis) need new DLM runs (one DOF-level GAF set per geometry, cached).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SPEEDS = (19.0, 19.5, 20.0, 20.5, 21.0, 22.0, 23.0)
PAPER = {"frequencies_hz": (1.76, 8.71, 11.2, 25.03, 31.57, 43.78), "flutter_speed": 19.2, "flutter_hz": 5.0,
         "tau_c_20": 0.0315}


# ---------------------------------------------------------------------------------------------
# building blocks
# ---------------------------------------------------------------------------------------------
def seed_problem():
    from asedesign.problem import load_problem

    return load_problem()


def replace_beam(problem, **kw):
    """The problem with beam fields replaced (scalars broadcast over the elements)."""
    beam = problem.beam
    n = beam.n_elements
    new = {}
    for k, v in kw.items():
        if k == "damping_ratio":
            new[k] = float(v)
        else:
            new[k] = np.full(n, float(v)) if np.ndim(v) == 0 else np.asarray(v, float)
    return dataclasses.replace(problem, beam=dataclasses.replace(beam, **new))


def replace_sensors(problem, **kw):
    return dataclasses.replace(problem, sensors=dataclasses.replace(problem.sensors, **kw))


def replace_surfaces(problem, **per_surface):
    """``per_surface = {"LEI": {"y_start": ..}, ...}``."""
    surfs = tuple(dataclasses.replace(s, **per_surface.get(s.name, {})) for s in problem.surfaces)
    return dataclasses.replace(problem, surfaces=surfs)


_CACHE = None


def cache():
    global _CACHE
    if _CACHE is None:
        from asedesign.pipeline.cache import Cache

        _CACHE = Cache(ROOT / "results" / ".cache")
    return _CACHE


def dof_gafs_for(problem):
    """DOF-level DLM GAFs of the problem's geometry (cached: the key covers beam, surfaces, aero)."""
    from asedesign.pipeline.robustness import cached_dof_gafs

    # the DOF-level GAFs depend on the beam only through its mesh and elastic axis: key them on
    # a beam with the other properties fixed so that stiffness/mass variants share one DLM run
    b = problem.beam
    geo = dataclasses.replace(b, EI=np.ones(b.n_elements), GJ=np.ones(b.n_elements), mass=np.ones(b.n_elements),
                              I_alpha=np.full(b.n_elements, 1e-2), x_cg=b.x_ea, damping_ratio=0.0)
    t0 = time.perf_counter()
    g, hit = cached_dof_gafs(dataclasses.replace(problem, beam=geo), cache())
    if not hit:
        print(f"  [DLM DOF-level GAFs computed in {time.perf_counter() - t0:.1f} s]", file=sys.stderr)
    return g


@dataclasses.dataclass
class Wing:
    problem: object
    system: object
    frequencies_hz: np.ndarray
    flutter_speed: float
    flutter_hz: float
    rfa_rms: float


def build_wing(problem, *, n_lags=6, a2=True, gafs=None, flutter=True):
    """Modes -> projected GAFs -> RFA -> aeroelastic system (and its open-loop flutter)."""
    from asedesign.coupling.gaf import structural_modes
    from asedesign.plant import build_aeroelastic, root_locus
    from asedesign.wing.plant import aeroelastic_data
    from asedesign.rfa.minimum_state import fit_minimum_state
    from asedesign.rfa.model import GafData

    model, modes = structural_modes(problem)
    if callable(gafs):  # e.g. AeroBlocks.gafs(model, modes)
        g = gafs(model, modes)
    else:
        dg = gafs if gafs is not None else dof_gafs_for(problem)
        g = dg.modal(modes)
    rfa = fit_minimum_state(GafData(g.k, g.Q, g.b_ref, g.n_modes), n_lags, a2=a2)
    system = build_aeroelastic(aeroelastic_data(problem, model, modes, g, rfa))
    Vf = ff = float("nan")
    if flutter:
        rl = root_locus(system, np.linspace(10.0, 30.0, 81), problem.flight.rho)
        if rl.flutter is not None:
            Vf, ff = rl.flutter.speed_m_s, rl.flutter.frequency_hz
    return Wing(problem, system, modes.frequencies_hz, Vf, ff, float(rfa.rms_error))


def actuators_for(problem, mixing=None, servo=None):
    """Eq. (G.1) servos and the eq. (38) mixing (default unit gains: the seed wing has no
    ``[actuators]`` table)."""
    from asedesign.plant import actuator_system

    return actuator_system(servo, None if mixing is None else np.asarray(mixing, float))


def paper_K(problem, **conv):
    from asedesign.controllers import load_controller

    return load_controller("paper", problem=problem, **conv).sys


def tau_c(wing, K, speeds=SPEEDS, *, act=None, tau_max=0.2):
    """``{V: tau_c [s]}`` (0: unstable without delay) of the delayed loop (eq. 47)."""
    from asedesign.wing.delay import wing_critical_delays

    act = act if act is not None else actuators_for(wing.problem)
    st = wing_critical_delays(wing.system, act, K, speeds, wing.problem.flight.rho, tau_max=tau_max)
    return st.critical_delay_s


def fmt_row(label, tc, wing=None):
    cells = " | ".join("unst" if t == 0 else ("inf" if not np.isfinite(t) else f"{t:.4f}") for t in tc.values())
    extra = "" if wing is None else f" | {wing.flutter_speed:.2f} | {wing.flutter_hz:.2f}"
    return f"| {label} | {cells}{extra} |"


def header():
    return ("| variant | " + " | ".join(f"{V:g}" for V in SPEEDS) + " | V_F [m/s] | f_F [Hz] |\n|---|"
            + "---|" * (len(SPEEDS) + 2))


# ---------------------------------------------------------------------------------------------
# item 2: one candidate cause at a time
# ---------------------------------------------------------------------------------------------
def _variants():
    """``{name: [(label, make)]}``; ``make()`` returns ``(problem, controller_overrides, extras)``
    with extras ``{"mixing": .., "gain": .., "n_lags": .., "a2": .., "K_signs": ..}``."""
    P = seed_problem
    swapped = {}  # the file's convention (inputs: printed column 1 = node 12, column 2 = node 7)
    printed = {"inputs": ["acc_node7", "acc_node12"]}
    V = {}
    V["baseline"] = [("file convention (B col 1 = node 12)", lambda: (P(), swapped, {})),
                     ("as printed (B col 1 = node 7)", lambda: (P(), printed, {}))]
    V["signs"] = [(f"u = diag({r0:+d},{r1:+d}) K diag({s0:+d},{s1:+d})",
                   lambda r0=r0, r1=r1, s0=s0, s1=s1: (P(), swapped, {"K_signs": ((r0, r1), (s0, s1))}))
                  for r0 in (1, -1) for r1 in (1, -1) for s0 in (1, -1) for s1 in (1, -1)
                  if (r0, r1, s0, s1) != (1, 1, 1, 1) and r0 == 1]
    V["output_swap"] = [("C rows swapped (row 1 = EO)", lambda: (P(), {**swapped, "outputs": ["beta_ac_EO", "beta_ac_EI"]}, {})),
                        ("C rows + B cols swapped", lambda: (P(), {**printed, "outputs": ["beta_ac_EO", "beta_ac_EI"]}, {}))]
    V["accel_chord"] = [(f"accel_chord = {x:g}", lambda x=x: (replace_sensors(P(), accel_chord=x), swapped, {}))
                        for x in (0.0, 0.15, 0.25, 0.5, 0.7, 0.85, 1.0)]
    V["units"] = [(f"{lab} (gain x {g:.4g})", lambda g=g: (P(), swapped, {"gain": g}))
                  for lab, g in (("inputs in g", 1 / 9.80665), ("outputs in deg", np.pi / 180),
                                 ("plant in deg (K x 180/pi)", 180 / np.pi), ("inputs in g, deg out", np.pi / 180 / 9.80665),
                                 ("gain 0.5", 0.5), ("gain 0.8", 0.8), ("gain 1.25", 1.25), ("gain 1.5", 1.5),
                                 ("gain 2", 2.0), ("gain 3", 3.0), ("gain 9.81 (plant in g)", 9.80665))]
    mix = []
    for m in ((1, 1, 1, 1), (-1, 1, -1, 1), (1, -1, 1, -1), (0, 1, 0, 1), (1, 0, 1, 0), (-1, 1, 1, 1), (1, 1, -1, 1),
              (0.5, 1, 0.5, 1), (1, 0.5, 1, 0.5), (1, 1, 1, -1), (1, -1, 1, 1)):
        mix.append((f"mixing k = {m}", lambda m=m: (P(), swapped, {"mixing": m})))
    V["mixing"] = mix
    V["actuator"] = [("servo with DC gain k_ac/a_ac = 1/20 (E.1 as printed, k_ac=1)", lambda: (P(), swapped, {"servo": "e1"})),
                     ("servo without the real pole (s^2 part only)", lambda: (P(), swapped, {"servo": "2nd"})),
                     ("servo 10x faster", lambda: (P(), swapped, {"servo": "fast"}))]
    V["damping"] = [(f"damping_ratio = {z:g}", lambda z=z: (replace_beam(P(), damping_ratio=z), swapped, {}))
                    for z in (0.0, 0.005, 0.02, 0.03, 0.05)]
    V["rfa"] = [(f"RFA {n} lags, A2 {a2}", lambda n=n, a2=a2: (P(), swapped, {"n_lags": n, "a2": a2}))
                for n, a2 in ((2, True), (4, True), (8, True), (6, False))]
    return V


def _servo(kind):
    from asedesign.plant import Servo

    if kind is None:
        return None
    if kind == "e1":  # (E.1) as printed: abar3 = k_ac w^2 with k_ac = 1 -> DC gain 1/a_ac
        return Servo(a1=420.0, a2=1.68e5, a3=3.2e6, abar3=1.6e5)
    if kind == "2nd":  # s^2 + 400 s + 400^2, unit DC gain, as a cubic with a fast real pole (2000 1/s)
        a, w, z = 2000.0, 400.0, 0.5
        return Servo(a1=a + 2 * z * w, a2=w * w + 2 * a * z * w, a3=a * w * w, abar3=a * w * w)
    if kind == "fast":
        a, w, z = 200.0, 4000.0, 0.5
        return Servo(a1=a + 2 * z * w, a2=w * w + 2 * a * z * w, a3=a * w * w, abar3=a * w * w)
    raise ValueError(kind)


def controller_for(problem, conv, extras):
    import control

    K = paper_K(problem, **conv)
    if "K_signs" in extras:
        (r0, r1), (s0, s1) = extras["K_signs"]
        K = control.ss(K.A, K.B @ np.diag([s0, s1]), np.diag([r0, r1]) @ K.C, np.diag([r0, r1]) @ K.D @ np.diag([s0, s1]),
                       inputs=K.input_labels, outputs=K.output_labels)
    if "gain" in extras:
        g = extras["gain"]
        K = control.ss(K.A, K.B, g * K.C, g * K.D, inputs=K.input_labels, outputs=K.output_labels)
    return K


def evaluate(problem, conv, extras, *, speeds=SPEEDS, flutter=True, gafs=None):
    w = build_wing(problem, n_lags=extras.get("n_lags", 6), a2=extras.get("a2", True), flutter=flutter, gafs=gafs)
    act = actuators_for(problem, mixing=extras.get("mixing"), servo=_servo(extras.get("servo")))
    return w, tau_c(w, controller_for(problem, conv, extras), speeds, act=act)


def run_causes(only=None, out=None):
    rows = {}
    for name, items in _variants().items():
        if only and name not in only:
            continue
        print(f"\n### {name}\n\n{header()}")
        for label, make in items:
            t0 = time.perf_counter()
            problem, conv, extras = make()
            w, tc = evaluate(problem, conv, extras)
            print(fmt_row(label, tc, w) + f"  <!-- {time.perf_counter() - t0:.1f} s -->", flush=True)
            rows.setdefault(name, []).append({"label": label, "tau_c": {f"{k:g}": v for k, v in tc.items()},
                                              "flutter_speed": w.flutter_speed, "flutter_hz": w.flutter_hz,
                                              "frequencies_hz": w.frequencies_hz.tolist()})
    if out:
        old = json.loads(Path(out).read_text()) if Path(out).is_file() else {}
        old.update(rows)
        Path(out).write_text(json.dumps(old, indent=1))
    return rows


# ---------------------------------------------------------------------------------------------
# structure: the family of wings that match the six frequencies and the flutter point
# ---------------------------------------------------------------------------------------------
_BLOCKS = {}


def aero_blocks(problem):
    """:class:`asedesign.coupling.calibration.AeroBlocks` of the problem's geometry (any uniform
    x_ea), kept in memory and on disk (``results/.cache``)."""
    from asedesign.coupling.calibration import AeroBlocks
    from asedesign.pipeline.cache import input_hash

    key = input_hash("pc-blocks-1", problem.planform, problem.surfaces, problem.aero, problem.flight.mach,
                     problem.beam.n_elements)
    if key in _BLOCKS:
        return _BLOCKS[key]
    path = ROOT / "results" / ".cache" / f"pc_blocks_{key}.npz"
    if path.is_file():
        blk = AeroBlocks.__new__(AeroBlocks)
        z = np.load(path)
        blk.problem, blk.mesh = problem, None
        blk.k, blk.G, blk.b, blk.b_ref = z["k"], z["G"], float(z["b"]), float(z["b_ref"])
        blk.n_dof, blk.n_surf = blk.G.shape[2], blk.G.shape[3] - blk.G.shape[2]
        blk.surfaces, blk.seconds = tuple(s.name for s in problem.surfaces), 0.0
    else:
        blk = AeroBlocks(problem)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, k=blk.k, G=blk.G, b=blk.b, b_ref=blk.b_ref)
        print(f"  [DLM blocks computed in {blk.seconds:.1f} s]", file=sys.stderr)
    _BLOCKS[key] = blk
    return blk


def calibrated_beam(problem, *, mass_scale=1.0, free=("x_ea", "inertia_scale"), start=None, blocks=None):
    """Beam matching the six frequencies (EI, GJ, x_cg refitted) and the p-k flutter point
    19.2 m/s, 5.0 Hz (outer unknowns ``free``) at a fixed ``mass_scale`` (x 1 kg/m)."""
    from asedesign.coupling.calibration import calibrate_flutter

    st = {"mass_scale": mass_scale, **(start or {})}
    cal = calibrate_flutter(problem, free=free, start=st, blocks=blocks or aero_blocks(problem),
                            speeds=np.linspace(8.0, 40.0, 97))
    return cal


def run_structure(out=None):
    p0 = seed_problem()
    blk = aero_blocks(p0)
    K = paper_K(p0)
    rows = []
    print(f"\n### structure family (frequencies +-1 %, p-k flutter 19.2 m/s / 5.0 Hz)\n")
    print("| mass [kg/m] | x_ea | x_cg | I_alpha [kg m] | " + " | ".join(f"{V:g}" for V in SPEEDS)
          + " | V_F [m/s] | f_F [Hz] | max freq err |\n|---|---|---|---|" + "---|" * (len(SPEEDS) + 3))
    w = build_wing(p0, gafs=blk.gafs)
    tc = tau_c(w, K)
    b = p0.beam
    print(f"| {b.mass[0]:.3g} (seed file) | {b.x_ea[0]:.4f} | {b.x_cg[0]:.4f} | {b.I_alpha[0]:.3e} | "
          + " | ".join(_cell(t) for t in tc.values()) + f" | {w.flutter_speed:.2f} | {w.flutter_hz:.2f} | - |", flush=True)
    for ms in (0.5, 0.7, 1.0, 1.5, 2.0, 3.0):
        t0 = time.perf_counter()
        try:
            cal = calibrated_beam(p0, mass_scale=ms, blocks=blk)
        except Exception as exc:  # noqa: BLE001 -- report and go on
            print(f"| x{ms:g} | calibration failed: {exc} |", flush=True)
            continue
        p = dataclasses.replace(p0, beam=cal.beam)
        w = build_wing(p, gafs=blk.gafs)
        tc = tau_c(w, K)
        bb = cal.beam
        err = float(np.max(np.abs(w.frequencies_hz / np.array(PAPER["frequencies_hz"]) - 1)))
        print(f"| {bb.mass[0]:.3g} | {bb.x_ea[0]:.4f} | {bb.x_cg[0]:.4f} | {bb.I_alpha[0]:.3e} | "
              + " | ".join(_cell(t) for t in tc.values())
              + f" | {w.flutter_speed:.2f} | {w.flutter_hz:.2f} | {err:.2%} |  <!-- {time.perf_counter() - t0:.0f} s -->",
              flush=True)
        rows.append({"mass_scale": ms, "beam": {k: np.asarray(getattr(bb, k)).tolist() for k in
                                                ("EI", "GJ", "mass", "I_alpha", "x_ea", "x_cg")},
                     "tau_c": {f"{k:g}": v for k, v in tc.items()}, "flutter_speed": w.flutter_speed,
                     "flutter_hz": w.flutter_hz, "frequencies_hz": w.frequencies_hz.tolist()})
    if out:
        old = json.loads(Path(out).read_text()) if Path(out).is_file() else {}
        old["structure"] = rows
        Path(out).write_text(json.dumps(old, indent=1))


GEOMETRIES = {
    "seed: inner 0.3-0.6, outer 0.8-1.1, hinges 0.3/0.7": {},
    "outer 0.8-1.2 (to the tip)": {"LEO": {"y_end": 1.2}, "TEO": {"y_end": 1.2}},
    "outer 0.9-1.2": {"LEO": {"y_start": 0.9, "y_end": 1.2}, "TEO": {"y_start": 0.9, "y_end": 1.2}},
    "inner 0.2-0.6, outer 0.7-1.1": {s: ({"y_start": 0.2} if s[2] == "I" else {"y_start": 0.7}) for s in
                                      ("LEI", "TEI", "LEO", "TEO")},
    "inner 0.4-0.7, outer 0.8-1.2": {s: ({"y_start": 0.4, "y_end": 0.7} if s[2] == "I" else {"y_end": 1.2})
                                      for s in ("LEI", "TEI", "LEO", "TEO")},
    "inner 0.1-0.5, outer 0.6-1.0": {s: ({"y_start": 0.1, "y_end": 0.5} if s[2] == "I" else
                                         {"y_start": 0.6, "y_end": 1.0}) for s in ("LEI", "TEI", "LEO", "TEO")},
    "hinges 0.2/0.8": {s: {"hinge": 0.2 if s.startswith("LE") else 0.8} for s in ("LEI", "TEI", "LEO", "TEO")},
    "hinges 0.25/0.75": {s: {"hinge": 0.25 if s.startswith("LE") else 0.75} for s in ("LEI", "TEI", "LEO", "TEO")},
}


def run_geometry(out=None, names=None):
    """Surface spans and hinge lines (not given by the paper): new DLM blocks per geometry; the
    beam is re-calibrated to the flutter point when the geometry changes it by > 0.2 m/s."""
    p0 = seed_problem()
    rows = []
    print("\n### control-surface geometry\n\n" + header())
    for label, change in GEOMETRIES.items():
        if names and label not in names:
            continue
        t0 = time.perf_counter()
        p = replace_surfaces(p0, **change)
        blk = aero_blocks(p)
        w = build_wing(p, gafs=blk.gafs)
        K = paper_K(p)
        tc = tau_c(w, K)
        print(fmt_row(label, tc, w) + f"  <!-- {time.perf_counter() - t0:.0f} s -->", flush=True)
        rows.append({"label": label, "change": change, "tau_c": {f"{k:g}": v for k, v in tc.items()},
                     "flutter_speed": w.flutter_speed, "flutter_hz": w.flutter_hz})
    if out:
        old = json.loads(Path(out).read_text()) if Path(out).is_file() else {}
        old["geometry"] = rows
        Path(out).write_text(json.dumps(old, indent=1))


# ---------------------------------------------------------------------------------------------
# item 3: calibration against the paper's controller
# ---------------------------------------------------------------------------------------------
#: Parameters and their plausible ranges (see docs/decisions.md).
RANGES = {
    "mass_scale": (0.7, 3.0),     # x 1 kg/m (with I_alpha): 0.7-3 kg/m for a 0.2 m chord model wing
    "accel_chord": (0.0, 1.0),    # accelerometer chordwise position, LE..TE
    "te_ratio": (-1.0, 1.0),      # k_TE / k_LE of eq. (38) (same inner and outer; k_LE = 1)
}
CAL_SPEEDS = (20.0, 21.0, 22.0, 23.0)


def loop_abscissa(wing, K, V, act):
    """max Re(lambda) [1/s] of the closed loop without delay (eq. 47 at tau = 0)."""
    from asedesign.wing.delay import wing_delayed_loop

    lp = wing_delayed_loop(wing.system, act, K, V, wing.problem.flight.rho)
    return float(np.max(np.linalg.eigvals(lp.A0 + lp.A1).real))


def calibration_residuals(wing, K, act, tc=None):
    """Residuals of the paper's closed-loop data (each scaled to its tolerance):
    tau_c(20) = 0.0315 s +- 5 %; stable without delay at 20-23 m/s (abscissa < 0, each positive
    abscissa scaled by 0.5 1/s); tau_c falling over 20-23 m/s (each rise scaled by 1 ms)."""
    tc = tau_c(wing, K, CAL_SPEEDS, act=act) if tc is None else {V: tc[V] for V in CAL_SPEEDS}
    r = {"tau_c_20": (tc[20.0] / PAPER["tau_c_20"] - 1.0) / 0.05}
    for V in CAL_SPEEDS:
        a = loop_abscissa(wing, K, V, act)
        r[f"stable_{V:g}"] = max(0.0, a) / 0.5
    for V0, V1 in zip(CAL_SPEEDS[:-1], CAL_SPEEDS[1:]):
        t0, t1 = tc[V0], tc[V1]
        r[f"falling_{V0:g}_{V1:g}"] = max(0.0, (t1 - t0)) / 1e-3 if np.isfinite(t0) and np.isfinite(t1) else 10.0
    return r, tc


def family_beam(ms, blk, p0, store):
    """Calibrated beam of mass scale ``ms`` (memoised in ``store``; start from the nearest)."""
    key = f"{ms:.4f}"
    if key in store:
        return dataclasses.replace(p0.beam, **{k: np.asarray(v) for k, v in store[key].items()})
    start = {}
    if store:
        near = min(store, key=lambda k: abs(float(k) - ms))
        b = store[near]
        start = {"x_ea": float(np.asarray(b["x_ea"])[0]) + 0.19 * (ms - float(near)),
                 "inertia_scale": float(np.asarray(b["I_alpha"])[0]) / (float(near) * float(p0.beam.I_alpha[0]))}
    cal = calibrated_beam(p0, mass_scale=ms, blocks=blk, start=start)
    store[key] = {k: np.asarray(getattr(cal.beam, k)).tolist() for k in ("EI", "GJ", "mass", "I_alpha", "x_ea", "x_cg")}
    return cal.beam


def run_calibration(out=None, mass_scales=(1.0, 1.25, 1.5, 1.75, 2.0), chords=(0.0, 0.27, 0.5, 0.75, 1.0),
                    ratios=(-1.0, -0.5, 0.0, 0.5, 1.0)):
    """Grid over the structure family x accelerometer chord x TE/LE mixing; prints the best rows."""
    import control  # noqa: F401

    p0 = seed_problem()
    blk = aero_blocks(p0)
    store_path = ROOT / "results" / ".cache" / "pc_family_beams.json"
    store = json.loads(store_path.read_text()) if store_path.is_file() else {}
    results = []
    for ms in mass_scales:
        t0 = time.perf_counter()
        try:
            beam = family_beam(ms, blk, p0, store)
        except Exception as exc:  # noqa: BLE001
            print(f"mass x{ms:g}: calibration failed ({exc})", flush=True)
            continue
        store_path.write_text(json.dumps(store))
        for xc in chords:
            p = replace_sensors(dataclasses.replace(p0, beam=beam), accel_chord=xc)
            w = build_wing(p, gafs=blk.gafs)
            K = paper_K(p)
            for r in ratios:
                act = actuators_for(p, mixing=(1.0, r, 1.0, r))
                res, tc = calibration_residuals(w, K, act)
                cost = float(sum(v * v for v in res.values()))
                results.append({"mass_scale": ms, "accel_chord": xc, "te_ratio": r, "cost": cost,
                                "residuals": res, "tau_c": {f"{k:g}": v for k, v in tc.items()},
                                "x_ea": float(beam.x_ea[0]), "x_cg": float(beam.x_cg[0]),
                                "I_alpha": float(beam.I_alpha[0]), "flutter_speed": w.flutter_speed,
                                "flutter_hz": w.flutter_hz, "frequencies_hz": w.frequencies_hz.tolist()})
        best = min((x for x in results if x["mass_scale"] == ms), key=lambda x: x["cost"])
        print(f"mass x{ms:g} (x_ea {beam.x_ea[0]:.3f}, x_cg {beam.x_cg[0]:.3f}): best chord {best['accel_chord']:g}, "
              f"ratio {best['te_ratio']:g}, cost {best['cost']:.3g}, tau_c {best['tau_c']}  "
              f"[{time.perf_counter() - t0:.0f} s]", flush=True)
    results.sort(key=lambda x: x["cost"])
    print("\n| mass [kg/m] | x_ea | accel_chord | k_TE/k_LE | cost | " + " | ".join(f"tau_c({V:g})" for V in CAL_SPEEDS)
          + " |\n|---|---|---|---|---|" + "---|" * len(CAL_SPEEDS))
    for x in results[:12]:
        print(f"| {x['mass_scale']:g} | {x['x_ea']:.3f} | {x['accel_chord']:g} | {x['te_ratio']:g} | {x['cost']:.3g} | "
              + " | ".join(_cell(x["tau_c"][f"{V:g}"]) for V in CAL_SPEEDS) + " |")
    if out:
        old = json.loads(Path(out).read_text()) if Path(out).is_file() else {}
        old["calibration_grid"] = results
        Path(out).write_text(json.dumps(old, indent=1))
    return results


def run_refine(out=None, mass_scales=None, starts=None, max_eval=40):
    """Nelder-Mead on (accel_chord, te_ratio) inside RANGES for the given family members
    (``starts``: ``{ms: (chord, ratio)}``, default the best points of the grid in ``out``)."""
    from scipy.optimize import minimize

    p0 = seed_problem()
    blk = aero_blocks(p0)
    store_path = ROOT / "results" / ".cache" / "pc_family_beams.json"
    store = json.loads(store_path.read_text()) if store_path.is_file() else {}
    grid = json.loads(Path(out).read_text()).get("calibration_grid", []) if out and Path(out).is_file() else []
    if starts is None:
        starts = {}
        for x in sorted(grid, key=lambda x: x["cost"]):
            if mass_scales is None or x["mass_scale"] in mass_scales:
                starts.setdefault(x["mass_scale"], (x["accel_chord"], x["te_ratio"]))
        starts = dict(list(starts.items())[:2])
    rows = []
    for ms, x0 in starts.items():
        beam = family_beam(ms, blk, p0, store)
        pb = dataclasses.replace(p0, beam=beam)
        memo = {}

        def f(x):
            xc = float(np.clip(x[0], *RANGES["accel_chord"]))
            r = float(np.clip(x[1], *RANGES["te_ratio"]))
            key = (round(xc, 5), round(r, 5))
            if key not in memo:
                p = replace_sensors(pb, accel_chord=xc)
                w = build_wing(p, gafs=blk.gafs, flutter=False)
                res, tc = calibration_residuals(w, paper_K(p), actuators_for(p, mixing=(1.0, r, 1.0, r)))
                pen = ((x[0] - xc) ** 2 + (x[1] - r) ** 2) * 1e3
                memo[key] = (float(sum(v * v for v in res.values())) + pen, res, tc)
            return memo[key][0]

        t0 = time.perf_counter()
        sol = minimize(f, np.asarray(x0, float), method="Nelder-Mead",
                       options={"maxfev": max_eval, "initial_simplex": np.array(x0) + np.array([[0, 0], [0.1, 0], [0, 0.2]]),
                                "xatol": 1e-3, "fatol": 1e-3})
        xc = float(np.clip(sol.x[0], *RANGES["accel_chord"]))
        r = float(np.clip(sol.x[1], *RANGES["te_ratio"]))
        cost, res, tc = memo[(round(xc, 5), round(r, 5))]
        print(f"refine mass x{ms:g}: chord {xc:.3f}, ratio {r:.3f}, cost {cost:.3g}, tau_c "
              + ", ".join(f"{V:g}: {_cell(t)}" for V, t in tc.items()) + f", residuals {res}  "
              f"[{sol.nfev} evals, {time.perf_counter() - t0:.0f} s]", flush=True)
        rows.append({"mass_scale": ms, "accel_chord": xc, "te_ratio": r, "cost": cost, "residuals": res,
                     "tau_c": {f"{k:g}": v for k, v in tc.items()}})
    if out:
        old = json.loads(Path(out).read_text()) if Path(out).is_file() else {}
        old["calibration_refined"] = rows
        Path(out).write_text(json.dumps(old, indent=1))
    return rows


#: Points reported in the residual table: (label, mass_scale, accel_chord, te_ratio).
POINTS = [
    ("today's seed wing (file convention)", None, None, 1.0),
    ("closest with unit mixing (grid)", 1.5, 0.75, 1.0),
]


def run_verify(out=None, points=None):
    """Residual table of chosen points: frequencies, flutter (root locus and p-k), tau_c(V)."""
    from asedesign.coupling.calibration import flutter_of_beam

    p0 = seed_problem()
    blk = aero_blocks(p0)
    store_path = ROOT / "results" / ".cache" / "pc_family_beams.json"
    store = json.loads(store_path.read_text()) if store_path.is_file() else {}
    if points is None and out and Path(out).is_file():
        ref = json.loads(Path(out).read_text()).get("calibration_refined", [])
        points = list(POINTS) + [(f"calibrated (refined, mass x{r['mass_scale']:g})", r["mass_scale"], r["accel_chord"],
                                  r["te_ratio"]) for r in ref]
    points = points or POINTS
    fr = np.array(PAPER["frequencies_hz"])
    rows = []
    print("\n| point | mass [kg/m] | x_ea | x_cg | I_alpha [kg m] | accel_chord | k_TE/k_LE | max freq err | "
          "V_F RL / p-k [m/s] | f_F [Hz] | " + " | ".join(f"tau_c({V:g})" for V in SPEEDS) + " | cost |\n"
          + "|---" * (11 + len(SPEEDS)) + "|")
    for label, ms, xc, r in points:
        beam = p0.beam if ms is None else family_beam(ms, blk, p0, store)
        p = dataclasses.replace(p0, beam=beam)
        if xc is not None:
            p = replace_sensors(p, accel_chord=xc)
        w = build_wing(p, gafs=blk.gafs)
        K = paper_K(p)
        act = actuators_for(p, mixing=(1.0, r, 1.0, r))
        tc = tau_c(w, K, SPEEDS, act=act)
        res, _ = calibration_residuals(w, K, act, tc)
        pk, _ = flutter_of_beam(blk, beam, speeds=np.linspace(8.0, 40.0, 97))
        ferr = w.frequencies_hz / fr - 1.0
        cost = float(sum(v * v for v in res.values()))
        print(f"| {label} | {beam.mass[0]:.3g} | {beam.x_ea[0]:.4f} | {beam.x_cg[0]:.4f} | {beam.I_alpha[0]:.4e} | "
              f"{p.sensors.accel_chord:.3f} | {r:.3f} | {np.max(np.abs(ferr)):.2%} | {w.flutter_speed:.2f} / "
              f"{pk.flutter_speed_m_s:.2f} | {w.flutter_hz:.2f} | " + " | ".join(_cell(t) for t in tc.values())
              + f" | {cost:.3g} |", flush=True)
        # the other sensor order on the same wing
        Kp = paper_K(p, inputs=["acc_node7", "acc_node12"])
        tcp = tau_c(w, Kp, SPEEDS, act=act)
        print(f"|   same, B columns as printed (col 1 = node 7) | | | | | | | | | | "
              + " | ".join(_cell(t) for t in tcp.values()) + " | |", flush=True)
        rows.append({"label": label, "mass_scale": ms, "accel_chord": float(p.sensors.accel_chord), "te_ratio": r,
                     "beam": {k: np.asarray(getattr(beam, k)).tolist() for k in ("EI", "GJ", "mass", "I_alpha", "x_ea", "x_cg")},
                     "frequencies_hz": w.frequencies_hz.tolist(), "frequency_errors": ferr.tolist(),
                     "flutter_rl": [w.flutter_speed, w.flutter_hz], "flutter_pk": [pk.flutter_speed_m_s, pk.flutter_frequency_hz],
                     "tau_c": {f"{k:g}": v for k, v in tc.items()}, "tau_c_printed_order": {f"{k:g}": v for k, v in tcp.items()},
                     "residuals": res, "cost": cost})
    if out:
        old = json.loads(Path(out).read_text()) if Path(out).is_file() else {}
        old["verify"] = rows
        Path(out).write_text(json.dumps(old, indent=1))
    return rows


# ---------------------------------------------------------------------------------------------
# item 4 ("beat it") and the fig. 13 residuals, through the pipeline's own stages
# ---------------------------------------------------------------------------------------------
#: speeds of the tau_c(V) comparison (item 4: >= 1.0 x the paper's from 15 to 20, >= 1.5 x from 20 to 23)
BEAT_SPEEDS = tuple(float(v) for v in range(15, 24))
#: margin speeds carried by the tuning as delay-interval constraints (the rest is verified)
BEAT_MARGIN = {15.0: 1.0, 16.0: 1.0, 17.0: 1.0, 18.0: 1.0, 19.0: 1.0, 20.0: 1.5, 21.0: 1.5, 22.0: 1.5, 23.0: 1.5}
FIG13_PROBLEM = ROOT / "problems" / "seed_wing_fig13.toml"


def pipeline_wing(path, *, stop_after="synthesis"):
    """``(problem, DesignRun)`` of a problem file up to ``stop_after`` (stages cached in
    ``results/.cache``; results in a temporary folder)."""
    import tempfile

    from asedesign.pipeline.design import run_design
    from asedesign.problem import load_problem

    problem = load_problem(path)
    with tempfile.TemporaryDirectory() as tmp:
        res = run_design(problem, out_dir=Path(tmp) / problem.name, cache=cache(), stop_after=stop_after,
                         figures=False, progress=lambda line: print("  " + line, file=sys.stderr, flush=True))
    return problem, res


def _tc(res, problem, K, speeds):
    from asedesign.wing.delay import wing_critical_delays

    from asedesign.settings import actuator_settings

    act = res.objects["actuators"] if "actuators" in res.objects else actuator_settings(problem).system()
    st = wing_critical_delays(res.objects["system"], act, K, list(speeds), problem.flight.rho)
    return {float(V): float(t) for V, t in st.critical_delay_s.items()}, all(r.verified for r in st.results)


def run_fig13(paths=None):
    """Residuals table of the paper's controller on problem files (default: seed and fig. 13 wing),
    each number measured here: frequencies (modes), p-k and root-locus flutter, tau_c(V)."""
    from asedesign.controllers import load_controller

    paths = paths or [ROOT / "problems" / "seed_wing.toml", FIG13_PROBLEM]
    fr = np.array(PAPER["frequencies_hz"])
    speeds = (19.0, 20.0, 21.0, 22.0, 23.0)
    print("\n| wing | " + " | ".join(f"f{i + 1} ({f:g})" for i, f in enumerate(fr)) + " | V_F p-k (19.2 +- 0.2) | "
          "f_F p-k (5.0 +- 0.1) | V_F / f_F root locus | " + " | ".join(f"tau_c({V:g})" for V in speeds)
          + " | tau_c(20) vs 0.0315 | stable 20-23 | tau_c falling |\n" + "|---" * (13 + len(speeds)) + "|")
    rows = []
    for path in paths:
        problem, res = pipeline_wing(path, stop_after="flutter")
        S = res.summary
        f = np.asarray(S["structure"]["frequencies_hz"])[:6]
        pk, pl = S["pk_flutter"], S["plant"]
        K = load_controller("paper", problem=problem).sys
        tc, ver = _tc(res, problem, K, speeds)
        t20 = tc[20.0]
        unst = [V for V in speeds if V >= 20 and tc[V] == 0]
        fin = [tc[V] for V in speeds if V >= 20]
        falling = not unst and all(b < a for a, b in zip(fin[:-1], fin[1:]))
        print(f"| {problem.name} | " + " | ".join(f"{x:.3f} ({x / y - 1:+.2%})" for x, y in zip(f, fr))
              + f" | {pk['flutter_speed_m_s']:.3f} | {pk['flutter_frequency_hz']:.3f} | "
              f"{pl['flutter_speed_m_s']:.2f} / {pl['flutter_frequency_hz']:.2f} | "
              + " | ".join(_cell(tc[V]) for V in speeds)
              + f" | {t20 / PAPER['tau_c_20'] - 1:+.1%} | {'yes' if not unst else 'no: ' + ', '.join(f'{V:g}' for V in unst)}"
              f" | {'yes' if falling else 'no'} |", flush=True)
        rows.append({"problem": problem.name, "frequencies_hz": f.tolist(), "pk_flutter": pk, "verified": ver,
                     "rl_flutter": [pl["flutter_speed_m_s"], pl["flutter_frequency_hz"]],
                     "tau_c": {f"{V:g}": t for V, t in tc.items()}})
    return rows


def _beat_required(tc0, factor_20_23):
    """``{V: tau_req}``: ``factor_20_23`` x the paper's tau_c at 20-23 m/s, ``min(1, factor_20_23)`` x
    at 15-19 m/s; none at all for ``factor_20_23 <= 0`` (requirement (a) alone)."""
    req = {}
    if factor_20_23 <= 0:
        return req
    for V, fac in BEAT_MARGIN.items():
        f = factor_20_23 if V >= 20.0 else min(fac, factor_20_23)
        t = tc0[V]
        req[V] = f * (0.2 if not np.isfinite(t) else t)  # inf: stable on [0, 0.2 s] (the search range)
    return req


def evaluate_controllers(problem, res, controllers, *, speeds=BEAT_SPEEDS):
    """Item 4's numbers of each ``{label: (A, B, C, D)}`` on the pipeline's own plant:
    tau_c(V) at ``speeds`` and the delay module's spectral abscissa at tau_d over the tuning
    check speeds (0.5-25 m/s, 0.5 m/s grid) -- both on the loop of eq. (47) rebuilt from the
    aeroelastic system -- and the exact-delay H-inf at V_d on the generalized plant."""
    import control

    from asedesign.pipeline.stages import tuning_speeds
    from asedesign.settings import design_settings, weight_settings
    from asedesign.tuning.delayed import delayed_hinf
    from asedesign.tuning.fixed_order import closed_loop
    from asedesign.wing.tuning import verify_wing_controller, wing_tuning_plant

    d, w = design_settings(problem), weight_settings(problem)
    system, act, rho = res.objects["system"], res.objects["actuators"], problem.flight.rho
    Pd = wing_tuning_plant(system, act, w, d.speed, rho)
    out = {}
    for label, (A, B, C, D) in controllers.items():
        K = control.ss(A, B, C, D)
        ver = verify_wing_controller(system, act, K, rho=rho, tau_d=d.delay, speeds=tuning_speeds(d),
                                     margin_speeds=list(speeds))
        ab = ver.abscissa_tau_d
        a_max = max(ab.values())
        h = float(delayed_hinf(closed_loop(Pd, A, B, C, D, d.delay), n_grid=3000).value) if ab[float(d.speed)] < 0 \
            else float("inf")
        out[label] = {"tau_c": dict(ver.critical_delay_s), "abscissa_tau_d_max": a_max,
                      "abscissa_tau_d_argmax": max(ab, key=ab.get), "stable_tau_d": bool(a_max < 0),
                      "hinf_vd": h}
    return out


def beat_figures(problem, res, controllers, ev, *, V0=20.0, taus=(0.014, 0.04), t_end=40.0, folder=None):
    """Fig. 13 style tau_c(V) of both controllers in one figure and fig. 14-15 style time histories
    at ``V0`` (mode-1 modal coordinate after a 0.01 initial displacement, control on at 0.5 s) at
    each delay of ``taus``, the controllers side by side. PNGs in ``folder`` (default benchmarks/)."""
    import control
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from asedesign.delay import simulate_closed_loop
    from asedesign.wing.delay import wing_delayed_loop

    folder = Path(folder or ROOT / "benchmarks")
    labels = list(controllers)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for l, mk in zip(labels, "os^d"):
        tc = ev[l]["tau_c"]
        V = [v for v in BEAT_SPEEDS if np.isfinite(tc[v])]
        ax.plot(V, [tc[v] for v in V], marker=mk, label=l)
        Vi = [v for v in BEAT_SPEEDS if not np.isfinite(tc[v])]
        if Vi:
            ax.plot(Vi, [0.2] * len(Vi), marker=mk, ls="none", mfc="none", color=ax.lines[-1].get_color())
    from asedesign.settings import design_settings

    tau_d = design_settings(problem).delay
    ax.axhline(tau_d, color="k", ls=":", lw=0.8, label=f"tau_d = {tau_d:g} s")
    ax.set_xlabel("speed V [m/s]")
    ax.set_ylabel("critical delay tau_c [s] (open marker: > 0.2 s)")
    ax.set_title(f"{problem.name}: critical delay of the delayed loop (eq. 47)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    f1 = folder / "paper_beat_tau_c.png"
    fig.savefig(f1, dpi=120)
    plt.close(fig)
    system, act, rho = res.objects["system"], res.objects["actuators"], problem.flight.rho
    fig, axes = plt.subplots(len(taus), len(labels), figsize=(4.2 * len(labels), 2.6 * len(taus)), squeeze=False,
                             sharex=True)
    for j, l in enumerate(labels):
        loop = wing_delayed_loop(system, act, control.ss(*controllers[l]), V0, rho)
        x0 = np.zeros(loop.n_plant)
        x0[0] = 1e-2
        for i, tau in enumerate(taus):
            sim = simulate_closed_loop(loop, tau, t_end, x0=x0, t_ctrl=0.5, dt=min(tau / 8, 2e-3))
            a = axes[i, j]
            a.plot(sim.t, sim.x[:, 0], lw=0.8)
            a.axvline(0.5, color="k", ls=":", lw=0.6)
            a.set_title(f"{l}: V = {V0:g} m/s, tau = {tau:g} s", fontsize=8)
            a.set_ylabel("q_1 [kg$^{1/2}$ m]")
            a.grid(alpha=0.3)
    for a in axes[-1]:
        a.set_xlabel("time [s]")
    fig.tight_layout()
    f2 = folder / "paper_beat_time_histories.png"
    fig.savefig(f2, dpi=110)
    plt.close(fig)
    return [str(f1), str(f2)]


def run_beat(out=None, start=None, factor=1.5, tag="beat", time_limit=480.0, max_rounds=3, max_iter=300,
             evaluate_only=None, figures=False):
    """Item 4: tune an order-5 controller on the fig. 13 wing from the paper's controller (or
    ``start``, an .npz) with tau_c >= ``factor`` x the paper's at 20-23 m/s and >= 1.0 x at
    15, 17, 19 m/s, stable at tau_d on 0.5-25 m/s, minimum exact-delay H-inf at V_d; then
    compare both on every speed 15-23 m/s. The tuned controller goes to ``results/paper_beat/``."""
    from asedesign.controllers import load_controller
    from asedesign.pipeline.stages import tuning_speeds
    from asedesign.settings import design_settings, weight_settings
    from asedesign.wing.tuning import WingTuningOptions, tune_wing, wing_tuning_plant

    problem, res = pipeline_wing(FIG13_PROBLEM)
    d, w = design_settings(problem), weight_settings(problem)
    system, act, rho = res.objects["system"], res.objects["actuators"], problem.flight.rho
    gamma = float(res.objects["hinf"].gamma_opt)
    accels = tuple(map(str, system.data.accel_names))
    Kp = load_controller("paper", problem=problem).for_inputs(accels)
    paper = tuple(np.asarray(m) for m in Kp.arrays())
    folder = ROOT / "results" / "paper_beat"
    folder.mkdir(parents=True, exist_ok=True)
    tc0_path = folder / "tc_paper.json"
    if tc0_path.is_file():
        tc0 = {float(k): v for k, v in json.loads(tc0_path.read_text()).items()}
    else:
        tc0, _ = _tc(res, problem, Kp.sys, BEAT_SPEEDS)
        tc0_path.write_text(json.dumps({f"{k:g}": v for k, v in tc0.items()}))
    ctrls = {"paper (Appendix H)": paper}
    if evaluate_only:
        for f in evaluate_only:
            with np.load(f) as z:
                ctrls[Path(f).stem] = tuple(np.asarray(z[k]) for k in "ABCD")
        label = None
    else:
        if start is not None:
            with np.load(start) as z:
                K0 = tuple(np.asarray(z[k]) for k in "ABC")
        else:
            K0 = paper[:3]
        req = _beat_required(tc0, factor)
        speeds = sorted(set(tuning_speeds(d)) | set(req))
        t0 = time.perf_counter()
        plants = {float(V): wing_tuning_plant(system, act, w, V, rho) for V in speeds}
        print(f"  [{len(plants)} plants in {time.perf_counter() - t0:.1f} s; required tau_c: "
              + ", ".join(f"{V:g}: {t:.4f}" for V, t in req.items()) + "]", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        tw = tune_wing(plants, K0, design_speed=float(d.speed), tau_d=float(d.delay), required=req,
                       options=WingTuningOptions(max_rounds=max_rounds, max_iter=max_iter, time_limit=time_limit))
        wall = time.perf_counter() - t0
        A, B, C, D = (np.asarray(m, float) for m in tw.controller)
        np.savez(folder / f"{tag}.npz", A=A, B=B, C=C, D=D, inputs=np.asarray(accels), outputs=np.asarray(Kp.outputs))
        info = {"tag": tag, "start": str(start or "paper"), "factor_20_23": factor, "required": {f"{k:g}": v for k, v in req.items()},
                "status": tw.result.info.status.value, "raw_status": tw.result.info.raw_status,
                "feasible": bool(tw.result.feasible), "rounds": list(tw.rounds), "wall_s": wall,
                "hinf_tuning": float(tw.check.hinf)}
        (folder / f"{tag}.json").write_text(json.dumps(info, indent=1, default=str))
        print(f"  [tuning {tag}: {info['raw_status']}, feasible {info['feasible']}, {len(tw.rounds)} rounds, "
              f"{wall:.0f} s wall]", file=sys.stderr, flush=True)
        label = f"ours ({tag}, order {A.shape[0]})"
        ctrls[label] = (A, B, C, D)
    ev = evaluate_controllers(problem, res, ctrls)
    labels = list(ctrls)
    print(f"\nFig. 13 wing ({FIG13_PROBLEM.name}), exact delay; gamma (order {res.objects['hinf'].A.shape[0]}) = "
          f"{gamma:.4f}, bound 1.2 gamma = {1.2 * gamma:.4f}\n")
    print("| V [m/s] | " + " | ".join(f"tau_c {l} [s]" for l in labels) + " | " +
          " | ".join(f"ratio {l}" for l in labels[1:]) + " | required ratio |\n" + "|---" * (2 * len(labels) + 1) + "|")
    tp = ev[labels[0]]["tau_c"]
    for V in BEAT_SPEEDS:
        ratios = []
        for l in labels[1:]:
            t = ev[l]["tau_c"][V]
            ratios.append("inf/inf" if not np.isfinite(t) and not np.isfinite(tp[V]) else f"{t / tp[V]:.3f}")
        print(f"| {V:g} | " + " | ".join(_cell(ev[l]["tau_c"][V]) for l in labels) + " | " + " | ".join(ratios)
              + f" | {1.5 if V >= 20 else 1.0} |")
    print("\n| controller | worst ratio 20-23 (>= 1.5) | worst ratio 15-20 (>= 1.0) | max Re lambda at tau_d, 0.5-25 m/s "
          "[1/s] (at V) | H-inf at V_d, tau_d (<= 1.2 gamma) |\n|---|---|---|---|---|")
    for l in labels:
        e = ev[l]
        r = {V: (e["tau_c"][V] / tp[V] if np.isfinite(tp[V]) else (1.0 if not np.isfinite(e["tau_c"][V]) else 0.0))
             for V in BEAT_SPEEDS}
        w1 = min(r[V] for V in BEAT_SPEEDS if V >= 20)
        w2 = min(r[V] for V in BEAT_SPEEDS if V <= 20)
        print(f"| {l} | {w1:.3f} | {w2:.3f} | {e['abscissa_tau_d_max']:.4g} ({e['abscissa_tau_d_argmax']:g}) | "
              f"{e['hinf_vd']:.4g} ({e['hinf_vd'] / gamma:.3f} gamma) |", flush=True)
        e.update(worst_ratio_20_23=w1, worst_ratio_15_20=w2)
    if figures:
        print("\nfigures: " + ", ".join(beat_figures(problem, res, ctrls, ev)), flush=True)
    if out:
        old = json.loads(Path(out).read_text()) if Path(out).is_file() else {}
        old.setdefault("beat", {})[tag if label else "evaluate"] = {
            "gamma": gamma, "controllers": {l: {**ev[l], "tau_c": {f"{V:g}": t for V, t in ev[l]["tau_c"].items()}}
                                            for l in labels}}
        Path(out).write_text(json.dumps(old, indent=1, default=str))
    return ev


# ---------------------------------------------------------------------------------------------
# item 4's H-inf requirement: is 1.2 gamma reachable at all with the exact delay, and at order <= 5?
# ---------------------------------------------------------------------------------------------
BOUND_JSON = ROOT / "benchmarks" / "paper_bound.json"
B150_NPZ = ROOT / "benchmarks" / "paper_beat_b150.npz"


def joint_balance(sys):
    """The same system in state coordinates that balance ``|A|`` together with ``|B|`` and ``|C|``.

    ``wing_generalized_plant`` balances ``|A|`` alone; without a Pade in front of the actuators the
    command column of ``B`` is then ~1.7e6 against ``||A||`` ~1e3, and the Riccati solver's PBH test
    takes the flutter mode for uncontrollable. A diagonal state scaling (scipy ``matrix_balance`` of
    ``[[|A|, max|B|], [max|C|, 0]]``) changes no input-output map.
    """
    import control
    import scipy.linalg as sla

    A, B, C, D = (np.asarray(m, float) for m in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    S = np.zeros((n + 1, n + 1))
    S[:n, :n], S[:n, n], S[n, :n] = np.abs(A), np.abs(B).max(axis=1), np.abs(C).max(axis=0)
    _, (sc, _) = sla.matrix_balance(S, permute=False, separate=True)
    t = sc[:n] / sc[n]
    return control.ss(A * t[None, :] / t[:, None], B / t[:, None], C * t[None, :], D,
                      inputs=list(sys.input_labels), outputs=list(sys.output_labels))


def pade_input_plant(P, ncon, tau, order):
    """``P`` with a Pade approximation of order ``order`` of the delay ``tau`` [s] on each of its
    last ``ncon`` inputs (the controls) -- on every path of ``u``, as the exact-delay loop of
    :func:`asedesign.tuning.fixed_order.closed_loop` delays it (plant and ``D_zu``; ``d_u`` undelayed)."""
    import control

    from asedesign.plant.pade import pade_model

    A, B, C, D = (np.asarray(m, float) for m in (P.A, P.B, P.C, P.D))
    pd = pade_model(tau, order=order, n_channels=ncon)
    Ad, Bd, Cd, Dd = (np.asarray(m, float) for m in (pd.A, pd.B, pd.C, pd.D))
    n, nd = A.shape[0], Ad.shape[0]
    B1, B2, D1, D2 = B[:, :-ncon], B[:, -ncon:], D[:, :-ncon], D[:, -ncon:]
    Aa = np.block([[A, B2 @ Cd], [np.zeros((nd, n)), Ad]])
    Ba = np.block([[B1, B2 @ Dd], [np.zeros((nd, B1.shape[1])), Bd]])
    return control.ss(Aa, Ba, np.hstack([C, D2 @ Cd]), np.hstack([D1, D2 @ Dd]),
                      inputs=list(P.input_labels), outputs=list(P.output_labels))


def exact_delay_peak(Pd, K, tau):
    """``{"abscissa", "hinf", "peak_rad_s", "method"}`` of controller ``K`` (StateSpace or ABCD) on the
    tuning plant ``Pd`` with the exact loop delay ``tau`` [s]: rightmost roots of the DDE
    (:func:`asedesign.delay.rightmost_roots`, Newton-polished), then
    :func:`asedesign.tuning.delayed.certified_peak` (``inf`` if the loop is not stable)."""
    from asedesign.delay import rightmost_roots
    from asedesign.tuning.delayed import certified_peak
    from asedesign.tuning.fixed_order import closed_loop

    A, B, C, D = (np.asarray(m, float) for m in ((K.A, K.B, K.C, K.D) if hasattr(K, "A") else K))
    cl = closed_loop(Pd, A, B, C, D, tau)
    rr = rightmost_roots(list(cl.A), list(cl.tau), count=6)
    a = float(rr.roots[0].real)
    if not (a < 0 and float(np.max(rr.residuals)) < 1e-8):
        return {"abscissa": a, "hinf": float("inf"), "peak_rad_s": float("nan"), "method": "unstable"}
    c = certified_peak(cl, roots=rr.roots)
    return {"abscissa": a, "hinf": float(c.value), "peak_rad_s": float(c.peak_omega), "method": c.method}


def bound_lower(Pf, Ppipe, Pd, tau, pade_orders, *, nmeas=2, ncon=2):
    """(a): full-order Riccati optima at V_d and the exact-delay norm of each optimal controller.

    Rows: the delay-free plant ``Pf`` (a lower bound for every controller with the exact delay:
    that loop is ``F_l(Pf, e^{-s tau} K)``, and ``e^{-s tau} K`` is one more stabilising controller of
    ``Pf``), the pipeline's synthesis plant ``Ppipe`` (Pade 2, ``d_u`` delayed too: gamma), and ``Pf``
    with a Pade of each order on ``u``. Returns ``(rows, {pade order: (controller, balanced plant)})``.
    """
    from asedesign.synthesis.riccati import hinf_riccati

    cases = [("delay-free plant (tau = 0): rigorous lower bound", Pf, 0),
             ("pipeline synthesis plant (Pade 2 on u + d_u): gamma", Ppipe, -2)]
    cases += [(f"Pade {n} of tau_d on u", pade_input_plant(Pf, ncon, tau, n), n) for n in pade_orders]
    rows, ctrls = [], {}
    for label, P, n in cases:
        t0 = time.perf_counter()
        Pb = joint_balance(P)
        r = hinf_riccati(Pb, nmeas, ncon)
        ex = exact_delay_peak(Pd, r.controller, tau)
        rows.append({"plant": label, "pade_order": abs(n), "plant_states": int(P.nstates), "gamma_riccati": float(r.gamma),
                     "controller_order": int(r.controller.nstates), "exact_delay": ex, "wall_s": time.perf_counter() - t0})
        if n > 0:
            ctrls[n] = (r.controller, Pb)
        print(f"  [(a) {label}: gamma {r.gamma:.7f}, exact-delay {ex['hinf']:.7g} (abscissa {ex['abscissa']:.4g})]",
              file=sys.stderr, flush=True)
    return rows, ctrls


def reduced_start(K, P, order, Pd, tau, *, nmeas=2, ncon=2):
    """Balanced reductions of ``K`` to ``order`` (plain / closed-loop weighted, truncation / singular
    perturbation) on the Pade plant ``P``; returns ``(rows, best controller)``, best = the lowest
    exact-delay norm (or the smallest abscissa when none is stable)."""
    from asedesign.reduction import reduce_controller

    rows, best, key = [], None, None
    for weighted in (False, True):
        for dc in (False, True):
            try:
                cr = reduce_controller(K, P, order, nmeas=nmeas, ncon=ncon, weighted=weighted, dc_match=dc)
            except Exception as exc:  # noqa: BLE001 - a variant that cannot be formed is reported, not fatal
                rows.append({"weighted": weighted, "dc_match": dc, "error": f"{type(exc).__name__}: {exc}"})
                continue
            ex = exact_delay_peak(Pd, cr.controller, tau)
            rows.append({"weighted": weighted, "dc_match": dc, "order": int(cr.order), "exact_delay": ex})
            k = (ex["hinf"], ex["abscissa"])
            if key is None or k < key:
                best, key = cr.controller, k
    return rows, best


def padded(K, order, seed=0):
    """``K`` (order r) as an order-``order`` controller with the same transfer function: extra stable
    states (poles -50, -100, ...) driven by small random ``B`` rows and unseen (zero ``C`` columns)."""
    A, B, C, D = (np.asarray(m, float) for m in (K.A, K.B, K.C, K.D))
    r, extra = A.shape[0], order - A.shape[0]
    rng = np.random.default_rng(seed)
    Ae = np.zeros((order, order))
    Ae[:r, :r], Ae[r:, r:] = A, -np.diag(50.0 * np.arange(1, extra + 1))
    Be = np.vstack([B, 1e-3 * rng.standard_normal((extra, B.shape[1]))])
    return Ae, Be, np.hstack([C, np.zeros((C.shape[0], extra))]), D


def delay_free_peak(Pd, K):
    """``{"abscissa", "hinf", "peak_rad_s", "method"}`` of controller ``K`` on the tuning plant ``Pd``
    without delay (eigenvalues, then :func:`asedesign.tuning.delayed.certified_peak`)."""
    from asedesign.tuning.delayed import certified_peak
    from asedesign.tuning.fixed_order import closed_loop

    A, B, C, D = (np.asarray(m, float) for m in ((K.A, K.B, K.C, K.D) if hasattr(K, "A") else K))
    cl = closed_loop(Pd, A, B, C, D, 0.0)
    a = float(np.max(np.linalg.eigvals(cl.A[0] + cl.A[1]).real))
    if not a < 0:
        return {"abscissa": a, "hinf": float("inf"), "peak_rad_s": float("nan"), "method": "unstable"}
    c = certified_peak(cl)
    return {"abscissa": a, "hinf": float(c.value), "peak_rad_s": float(c.peak_omega), "method": c.method}


def struct_run(P, Pd, tau, order, start, *, time_limit, n_starts, max_iter, polish, with_tau0=False, nmeas=2, ncon=2):
    """One :func:`asedesign.tuning.hinfstruct` run with the exact input delay ``tau`` on ``P`` -- (b) --
    or, ``with_tau0``, on two copies of ``P`` with delays ``(tau, 0)`` (worst of both norms, both loops
    stable) -- (d); the result is re-certified on the tuning plant ``Pd`` at ``tau`` and without delay."""
    from asedesign.tuning import hinfstruct
    from asedesign.tuning.hinfstruct import HinfstructOptions

    t0 = time.perf_counter()
    opts = HinfstructOptions(max_iter=max_iter, exact_polish=polish, restarts=3)
    r = hinfstruct(P, nmeas, ncon, order, plants=[P] if with_tau0 else None, delay=[tau, 0.0] if with_tau0 else tau,
                   start=start, n_starts=n_starts, time_limit=time_limit, options=opts)
    wall = time.perf_counter() - t0
    row = {"order": order, "with_tau0": with_tau0, "status": r.status.value, "method": r.method,
           "iterations": int(r.iterations), "hinfstruct_certified": [float(v) for v in r.closed_loop_hinf],
           "claimed": float(r.claimed), "abscissa": float(np.max(r.spectral_abscissa)),
           "exact_delay": exact_delay_peak(Pd, r.controller, tau), "delay_free": delay_free_peak(Pd, r.controller),
           "wall_s": wall}
    return row, r.controller


def _bound_order(rep, order, starts, P, Pd, tau, out, run_kw, interval, accels):
    """(b) and, with ``interval``, (d) at one controller order; rows appended to ``rep``, controllers
    saved next to the report ``out`` as ``<out stem>_K<order>_<start>[_tau0].npz``."""
    folder, stem = out.parent, out.stem
    done = {}
    jobs = [(name, starts[name], False) for name in ("b150", "bt")]
    for name, K0, with0 in jobs + ([("b150", starts["b150"], True), ("best_b", None, True)] if interval else []):
        if K0 is None:  # (d) from the better (b) result of this order
            K0 = min(done.values(), key=lambda rk: rk[0]["exact_delay"]["hinf"])[1]
        s0 = exact_delay_peak(Pd, K0, tau)
        row, K = struct_run(P, Pd, tau, order, K0, with_tau0=with0, **run_kw)
        row.update(start=name, start_exact_delay=s0, start_delay_free=delay_free_peak(Pd, K0))
        if not with0:
            done[name] = (row, K)
        rep["interval" if with0 else "hinfstruct"].append(row)
        path = folder / f"{stem}_K{order}_{name}{'_tau0' if with0 else ''}.npz"
        np.savez(path, A=K.A, B=K.B, C=K.C, D=K.D, inputs=np.asarray(accels, dtype=str),
                 outputs=np.asarray(["beta_ac_EI", "beta_ac_EO"]))
        print(f"  [({'d' if with0 else 'b'}) order {order} from {name} (start {s0['hinf']:.4g}): tau_d "
              f"{row['exact_delay']['hinf']:.6g}, tau 0 {row['delay_free']['hinf']:.6g} ({row['status']}, "
              f"{row['method']}, {row['wall_s']:.0f} s) -> {path.name}]", file=sys.stderr, flush=True)


def run_bound(out=None, *, pade_orders=(2, 3, 4), orders=(3, 4, 5), time_limit=240.0, n_starts=1, max_iter=3000,
              polish=150, start_pade=3, interval=False):
    """Item 4's ``H-inf(V_d, tau_d) <= 1.2 gamma``: (a) full-order optima with Pade delays and their
    exact-delay norms, (b) :func:`asedesign.tuning.hinfstruct` at each order in ``orders`` from the b150
    controller and from a balanced reduction of the full-order Pade-``start_pade`` optimum, (c) the
    b150 controller's certified exact-delay norm; no tau_c requirement anywhere. With ``interval``,
    (d): hinfstruct on the loops at ``tau_d`` and at ``tau = 0`` together (from b150 and from the
    better (b) result). Writes ``out`` (default benchmarks/paper_bound.json) and the controllers
    ``<out stem>_K<order>_<start>[_tau0].npz`` next to it."""
    import control

    from asedesign.reduction import balanced_truncation
    from asedesign.settings import design_settings, weight_settings
    from asedesign.wing.synthesis import wing_generalized_plant
    from asedesign.wing.tuning import wing_tuning_plant

    problem, res = pipeline_wing(FIG13_PROBLEM)
    d, w = design_settings(problem), weight_settings(problem)
    system, act, rho = res.objects["system"], res.objects["actuators"], problem.flight.rho
    gamma, V, tau = float(res.objects["hinf"].gamma_opt), float(d.speed), float(d.delay)
    Pf = wing_generalized_plant(system, act, w, V, rho, tau=0.0).sys
    Ppipe = wing_generalized_plant(system, act, w, V, rho, tau=tau).sys
    Pd = wing_tuning_plant(system, act, w, V, rho)
    with np.load(B150_NPZ) as z:
        b150 = control.ss(*(np.asarray(z[k], float) for k in "ABCD"))
    out = Path(out or BOUND_JSON)
    rep = {"problem": problem.name, "V_d": V, "tau_d": tau, "gamma": gamma, "bound_1_2_gamma": 1.2 * gamma,
           "settings": {"pade_orders": list(pade_orders), "orders": list(orders), "time_limit_s": time_limit,
                        "n_starts": n_starts, "max_iter": max_iter, "exact_polish": polish, "start_pade": start_pade,
                        "interval": interval}}
    rep["b150"] = {**exact_delay_peak(Pd, b150, tau), "delay_free": delay_free_peak(Pd, b150)}  # (c)
    print(f"  [(c) b150: {rep['b150']['hinf']:.6g}]", file=sys.stderr, flush=True)
    rep["lower"], ctrls = bound_lower(Pf, Ppipe, Pd, tau, sorted(set(pade_orders) | {start_pade}))
    Kfull, Pp = ctrls[start_pade]
    Pb = joint_balance(Pf)
    rep["reductions"], rep["hinfstruct"], rep["interval"] = [], [], []
    run_kw = {"time_limit": time_limit, "n_starts": n_starts, "max_iter": max_iter, "polish": polish}
    for order in orders:
        starts = {}
        rows, starts["bt"] = reduced_start(Kfull, Pp, order, Pd, tau)
        rep["reductions"].append({"of": f"full-order Pade-{start_pade} optimum", "order": order, "variants": rows})
        if order < b150.nstates:
            rows, starts["b150"] = reduced_start(b150, Pp, order, Pd, tau)
            rep["reductions"].append({"of": "b150", "order": order, "variants": rows})
            if starts["b150"] is None:  # no variant could be formed: plain truncation of b150 alone
                starts["b150"] = balanced_truncation(b150, order).sys
        else:
            starts["b150"] = padded(b150, order)
        _bound_order(rep, order, starts, Pb, Pd, tau, out, run_kw, interval, system.data.accel_names)
        out.write_text(json.dumps(rep, indent=1, default=str))  # after every order (partial report)
    out.write_text(json.dumps(rep, indent=1, default=str))
    print_bound(rep)
    return rep


def _hcell(e, g=None):
    if not np.isfinite(e["hinf"]):
        return f"unstable ({e['abscissa']:+.3g})"
    return f"{e['hinf']:.4f}" + ("" if g is None else f" ({e['hinf'] / g:.3f} gamma)")


def print_bound(rep):
    """The Markdown tables of :func:`run_bound`'s report."""
    g = rep["gamma"]
    print(f"\n{rep['problem']}, V_d = {rep['V_d']:g} m/s, tau_d = {rep['tau_d']:g} s: gamma = {g:.7f}, "
          f"1.2 gamma = {rep['bound_1_2_gamma']:.4f}\n")
    print("| (a) plant at V_d | states | full-order gamma (Riccati) | its controller: exact-delay H-inf | "
          "max Re lambda [1/s] |\n|---|---|---|---|---|")
    for r in rep["lower"]:
        e = r["exact_delay"]
        h = "unstable" if not np.isfinite(e["hinf"]) else f"{e['hinf']:.8f} ({e['hinf'] / g:.5f} gamma)"
        print(f"| {r['plant']} | {r['plant_states']} | {r['gamma_riccati']:.8f} | {h} | {e['abscissa']:+.4g} |")
    for key, title in (("hinfstruct", "(b) loop at tau_d only"), ("interval", "(d) loops at tau_d and tau = 0")):
        if not rep.get(key):
            continue
        print(f"\n| {title}: order | start (exact-delay H-inf / at tau = 0) | status / engine | H-inf at tau_d | "
              "<= 1.2 gamma | peak [rad/s] | at tau = 0: H-inf (max Re lambda) | wall [s] |\n|---|---|---|---|---|---|---|---|")
        for r in rep[key]:
            e, z = r["exact_delay"], r["delay_free"]
            za = f" ({z['abscissa']:+.3g})" if np.isfinite(z["hinf"]) else ""
            print(f"| {r['order']} | {r['start']} ({_hcell(r['start_exact_delay'])} / {_hcell(r['start_delay_free'])}) | "
                  f"{r['status']} / {r['method']} | {_hcell(e, g)} | {'yes' if e['hinf'] <= 1.2 * g else 'no'} | "
                  f"{e['peak_rad_s']:.1f} | {_hcell(z)}{za} | {r['wall_s']:.0f} |")
    b = rep["b150"]
    print(f"\n(c) b150: certified exact-delay H-inf {b['hinf']:.6f} ({b['hinf'] / g:.3f} gamma, {b['method']}, peak "
          f"{b['peak_rad_s']:.1f} rad/s, max Re lambda {b['abscissa']:.4g} 1/s); without delay "
          f"{_hcell(b['delay_free'])}", flush=True)


def _cell(t):
    return "unst" if t == 0 else ("inf" if not np.isfinite(t) else f"{t:.4f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=("reproduce", "causes", "structure", "geometry", "calibrate", "refine",
                                            "verify", "fig13", "beat", "bound"))
    ap.add_argument("--only", nargs="*", default=None)
    ap.add_argument("--out", default=None, help="JSON file to merge the rows into")
    ap.add_argument("--start", default=None, help="beat: start .npz (default: the paper's controller)")
    ap.add_argument("--factor", type=float, default=1.5, help="beat: required tau_c ratio at 20-23 m/s")
    ap.add_argument("--tag", default="beat", help="beat: name of the tuned controller in results/paper_beat/")
    ap.add_argument("--time-limit", type=float, default=480.0, help="beat: tuning time limit [s] (between rounds); bound: per hinfstruct run")
    ap.add_argument("--rounds", type=int, default=3, help="beat: cutting-plane rounds")
    ap.add_argument("--evaluate", nargs="*", default=None, help="beat: only compare these .npz with the paper's")
    ap.add_argument("--figures", action="store_true", help="beat: tau_c(V) and time-history figures in benchmarks/")
    ap.add_argument("--orders", type=int, nargs="*", default=[3, 4, 5], help="bound: hinfstruct controller orders")
    ap.add_argument("--pade-orders", type=int, nargs="*", default=[2, 3, 4], help="bound: Pade orders of (a)")
    ap.add_argument("--n-starts", type=int, default=1, help="bound: hinfstruct starts per run (1: the given start only)")
    ap.add_argument("--max-iter", type=int, default=3000, help="bound: hinfstruct BFGS iterations per start")
    ap.add_argument("--polish", type=int, default=150, help="bound: hinfstruct exact-delay polish iterations")
    ap.add_argument("--interval", action="store_true", help="bound: also (d), the loops at tau_d and tau = 0 together")
    a = ap.parse_args(argv)
    import logging

    logging.basicConfig(level=logging.WARNING, format="  %(name)s: %(message)s")
    logging.getLogger("asedesign.wing.tuning").setLevel(logging.INFO)  # one line per tuning round
    if a.what == "reproduce":
        run_causes(["baseline"], a.out)
    elif a.what == "causes":
        run_causes(a.only, a.out)
    elif a.what == "structure":
        run_structure(a.out)
    elif a.what == "geometry":
        run_geometry(a.out)
    elif a.what == "verify":
        run_verify(a.out)
    elif a.what == "fig13":
        run_fig13()
    elif a.what == "beat":
        run_beat(a.out, start=a.start, factor=a.factor, tag=a.tag, time_limit=a.time_limit, max_rounds=a.rounds,
                 evaluate_only=a.evaluate, figures=a.figures)
    elif a.what == "bound":
        run_bound(a.out, pade_orders=a.pade_orders, orders=a.orders, time_limit=a.time_limit, n_starts=a.n_starts,
                  max_iter=a.max_iter, polish=a.polish, interval=a.interval)
    elif a.what == "refine":
        run_refine(a.out)
    else:
        run_calibration(a.out)


if __name__ == "__main__":
    main()
