"""The design report (``report.md``): the summary's headline numbers next to the seed paper's.

:func:`_report` renders a finished run (its ``summary``, ``stages`` and ``files``); it is kept
here, apart from the runner, so that the report text can change without touching the chain.

Every claim is generated from a certificate the run computed and stored in ``summary.json``
(never from a settings list or a typed-in number): speeds are the speeds actually checked,
listed one by one; the stability of every delivered controller at the design delay comes from
``summary["certificates"]`` (rightmost roots of the exact-delay loop,
:func:`asedesign.pipeline.design.delay_certificates`); a loop root that is one of the
controller's own poles is labelled so; each solver's own status is shown (``optimal_inaccurate``
is not ``optimal``). Failures of a delivered controller are listed as warnings at the top.
"""
from __future__ import annotations

import math
from pathlib import Path

__all__ = ["PAPER_VALUES", "checked_claims", "render_report", "report_warnings"]

#: The seed paper's headline numbers (for the report's comparison column).
PAPER_VALUES = {
    "frequencies_hz": [1.76, 8.71, 11.2, 25.03, 31.57, 43.78],
    "flutter_speed_m_s": 19.2,
    "flutter_frequency_hz": 5.0,
    "open_loop_states": 36,
    "controller_order_full": 44,
    "controller_order_reduced": 5,
    "critical_delay_s": {"20": 0.0315},
}


def _fmt(v, spec=".4g"):
    if v is None:
        return "—"
    return format(v, spec)


_FIGURE_TITLES = {
    "modes.png": "Structural mode shapes",
    "cp_maps.png": "DLM Cp maps of the eq. (59) control-surface modes (k = 0.3; paper figs. 7-10)",
    "rfa_fit.png": "RFA: tabulated GAF entries (markers) and minimum-state fit (lines) against k",
    "root_locus.png": "Open-loop root locus over speed (state space; paper fig. 12)",
    "vg.png": "V-g / V-f diagram (p-k flutter solution)",
    "hsv.png": "Frequency-weighted (closed-loop, Enns) Hankel singular values ranked by the reduction, with the controller's own",
    "rightmost_roots.png": "Rightmost characteristic roots at the critical delays (paper fig. 13)",
    "time_histories.png": "Closed-loop time histories with delay (paper fig. 15)",
    "tuning_before_after.png": "Before / after tuning: spectral abscissa over delay and speed, critical delays",
}


def _speeds(vs) -> str:
    """``10, 19, 21, 23 m/s`` (every speed listed, never a range)."""
    vs = [float(v) for v in vs]
    return (", ".join(f"{v:g}" for v in vs) + " m/s") if vs else "no speed"


def _z(root) -> str:
    if root is None:
        return "—"
    re_, im = root
    return f"{re_:+.4g}" + (f" ± {abs(im):.4g}j" if abs(im) > 0 else "")


def _solver_rows(S: dict) -> list:
    """``(stage, solver, status, raw status)`` of every solver the run used."""
    rows = []
    if "rfa" in S:
        r = S["rfa"]
        rows.append(("rfa", "minimum-state fit", r.get("status"), r.get("raw_status")))
    if "synthesis" in S:
        y = S["synthesis"]
        rows.append(("synthesis", y.get("solver"), y.get("status"), y.get("raw_status", y.get("status"))))
    if "tuning" in S:
        t = S["tuning"]
        rows.append(("tuning", "epigraph SQP", t.get("status"), t.get("raw_status")))
    return rows


def _solver_stage(stage_name: str):
    """The :func:`_solver_rows` key of a stage record's name (``None``: the stage calls no solver)."""
    for prefix, key in (("rfa", "rfa"), ("synthesis", "synthesis"), ("tuning: fixed", "tuning")):
        if stage_name.startswith(prefix):
            return key
    return None


def _critical_delay(S: dict, name: str, V: float):
    d = (S.get("delay", {}).get("critical_delay_full_order_s") if name == "full"
         else S.get("delay", {}).get("critical_delay_s") if name == "reduced"
         else S.get("tuning", {}).get("critical_delay_s"))
    return (d or {}).get(f"{V:g}")


def report_warnings(S: dict) -> list:
    """One line per failed check of a delivered controller or a solver that was not ``optimal``."""
    out = []
    cert = S.get("certificates", {})
    tau = cert.get("tau_d_s")
    for name, c in cert.get("controllers", {}).items():
        for V in c.get("unstable_at_m_s", []):
            k = f"{V:g}"
            tc = _critical_delay(S, name, V)
            tct = f"; its critical delay there is {tc:.4g} s" if isinstance(tc, (int, float)) else ""
            out.append(f"The **{c['label']} controller ({c['order']} states) is unstable at {V:g} m/s at the design "
                       f"delay tau_d = {tau:g} s** (rightmost root {_z(c['rightmost_root'][k])} 1/s{tct}).")
        unver = [float(V) for V, ok in c.get("verified", {}).items() if not ok]
        if unver:
            out.append(f"The rightmost-root search for the {c['label']} controller is not complete at "
                       f"{_speeds(unver)} (a root to the right may be unresolved).")
    sy = S.get("synthesis", {})
    pade = sy.get("closed_loop_max_real_pole_pade", {})
    bad = [float(V) for V, a in pade.items() if not a < 0]
    if bad:
        out.append(f"The full-order controller's loop with the Pade plant is unstable at {_speeds(bad)}.")
    rd = S.get("reduction")
    if rd and not rd.get("closed_loop_stable", True):
        out.append("The reduced controller's loop with the Pade plant is unstable at V_d.")
    tn = S.get("tuning")
    if tn:
        for k, v in (tn.get("requirements") or {}).items():
            if isinstance(v, bool) and not v:
                out.append(f"Tuning requirement {k.replace('_', ' ')} is not met.")
        if not tn.get("verification_passed", True):
            out.append("The tuned controller did not pass the tuning's own verification.")
    for stage, solver, status, raw in _solver_rows(S):
        if status != "optimal":
            out.append(f"The {stage} solver ({solver}) returned status `{status}` (raw `{raw}`), not `optimal`; "
                       "its result is used only through the independent checks below.")
    return out


def _stability_table(S: dict) -> list:
    cert = S.get("certificates")
    if not cert or not cert.get("controllers"):
        return []
    C = cert["controllers"]
    names = list(C)
    lines = ["", f"## Stability of every delivered controller at the design delay tau_d = {cert['tau_d_s']:g} s", "",
             "Spectral abscissa max Re(lambda) [1/s] of the exact-delay loop u(t) = K y(t - tau_d) (eq. 47) at each "
             "checked speed: " + cert["method"] + ". `*`: root search not complete.", "",
             "| speed [m/s] | " + " | ".join(f"{C[n]['label']} ({C[n]['order']} states)" for n in names) + " |",
             "|---|" + "---|" * len(names)]
    for V in cert["speeds_m_s"]:
        k = f"{V:g}"
        cells = []
        for n in names:
            a = C[n]["abscissa_at_tau_d"].get(k)
            if a is None:
                cells.append("—")
                continue
            mark = "" if C[n]["verified"].get(k, True) else "*"
            cells.append(f"{a:+.4g} stable{mark}" if a < 0 else f"**{a:+.4g} UNSTABLE**{mark}")
        lines.append(f"| {k}{' (V_d)' if V == cert.get('design_speed_m_s') else ''} | " + " | ".join(cells) + " |")
    lines += ["", "Stable at tau_d (checked speeds only): " +
              "; ".join(f"{C[n]['label']}: {_speeds(C[n]['stable_at_m_s'])}" for n in names) + "."]
    # which poles belong to the loop and which to the controller
    lines += ["", "### Loop roots and the controller's own poles at V_d, tau_d", "",
              f"A loop root within {100 * cert['controller_pole_rtol']:g} % of a pole of the controller itself "
              "(eig A_K) is that controller pole (a mode the plant barely sees), not a margin of the aeroelastic loop.", "",
              "| controller | loop spectral abscissa [1/s] | rightmost loop root | is a controller pole | "
              "rightmost controller pole [1/s] | rightmost loop root not a controller pole |", "|---|---|---|---|---|---|"]
    for n in names:
        a = C[n].get("at_design")
        if not a:
            continue
        lines.append(f"| {C[n]['label']} | {a['loop_abscissa']:+.4g} | {_z(a['rightmost_root'])} | "
                     f"{'yes (nearest controller pole ' + _z(a['nearest_controller_pole']) + ')' if a['rightmost_is_controller_pole'] else 'no'} | "
                     f"{_fmt(C[n]['controller_poles_max_real'], '+.4g')} | {_z(a['aeroelastic_root'])} |")
    return lines


def checked_claims(S: dict) -> list:
    """``(claim, certificate)`` rows: each stated result and the computation that establishes it."""
    rows = []
    st, pl, pk = S.get("structure"), S.get("plant", {}), S.get("pk_flutter", {})
    if st:
        rows.append((f"natural frequencies {', '.join(f'{f:.3f}' for f in st['frequencies_hz'])} Hz",
                     "generalized eigenproblem K phi = omega^2 M phi of the beam model (structure stage)"))
    if pl.get("flutter_speed_m_s") is not None:
        rows.append((f"open-loop flutter {pl['flutter_speed_m_s']:.4g} m/s, {pl['flutter_frequency_hz']:.4g} Hz (state space)",
                     "first crossing of Re(eig A(V)) = 0 on the root-locus speed grid, refined between grid speeds"))
    if pk.get("flutter_speed_m_s") is not None:
        rows.append((f"open-loop flutter {pk['flutter_speed_m_s']:.4g} m/s, {pk['flutter_frequency_hz']:.4g} Hz (p-k)",
                     "p-k iteration on the tabulated GAFs, first g = 0 crossing"))
    if "rfa" in S:
        r = S["rfa"]
        rows.append((f"RFA with {r['n_lags']} lags, normalised RMS error {r['rms_error']:.2e}, solver status `{r['status']}`",
                     "error of the fitted Q~(ik) against every tabulated GAF entry"))
    sy = S.get("synthesis")
    if sy:
        pade = sy.get("closed_loop_max_real_pole_pade", {})
        rows.append((f"full-order H-inf controller ({sy['controller_order']} states, {sy['method']}): "
                     f"||T_zw||_inf = {sy['closed_loop_hinf']:.4g} <= gamma = {sy['gamma']:.4g} at V_d, solver status `{sy['status']}`",
                     "closed-loop poles and ||T_zw||_inf by the Hamiltonian method (lti.hinf_norm) on the Pade plant at V_d"))
        own = sy.get("lmi_reconstruction")
        if own and not own.get("delivered"):
            rows.append((f"delivered: the central controller at the LMI's level gamma_b = {sy['gamma']:.6g} "
                         f"(source `{sy.get('source')}`); the LMI's own reconstruction (`{own['source']}`, "
                         f"{own['order']} states, ||T_zw||_inf = {own['closed_loop_hinf']:.6g}) certified but not delivered",
                         "slycot sb10fd (Glover-Doyle formulas) at gamma_b; both controllers certified by closed-loop "
                         "poles and the Hamiltonian-method norm"))
        elif own:
            rows.append((f"delivered: the LMI's own reconstruction (`{own['source']}`); the central controller was "
                         f"refused: {own.get('central_refused', '')}", "check_regular / sb10fd / certificate"))
        g_ric, g_opt = sy.get("gamma_riccati"), sy.get("gamma_opt")
        if sy.get("method") == "lmi" and g_ric is not None and g_opt is not None and math.isfinite(float(g_opt)):
            rows.append((f"LMI optimum gamma_opt = {g_opt:.6g} against the Riccati optimum {g_ric:.6g} "
                         f"(relative difference {(g_opt - g_ric) / g_ric:+.1e})",
                         "control.hinfsyn (slycot, gamma iteration on the two Riccati equations) on the same plant"))
        elif sy.get("method") == "lmi":
            rows.append(("Riccati cross-check of the LMI optimum not available (control.hinfsyn failed on this plant)",
                         "not checked"))
        rows.append((f"full-order loop with the Pade(tau_d) plant stable at {_speeds(sy['stable_at_speeds_m_s'])} (checked)",
                     "eigenvalues of F_l(P(V), K) at each checked speed: max Re " +
                     ", ".join(f"{float(a):+.3g}" for a in pade.values()) + " 1/s"))
    rd = S.get("reduction")
    if rd:
        rows.append((f"reduced controller ({rd['order']} states): loop with the Pade plant "
                     f"{'stable' if rd['closed_loop_stable'] else 'UNSTABLE'} at V_d",
                     "eigenvalues of F_l(P(V_d), K_r); ||T_zw||_inf by the Hamiltonian method"))
    dl = S.get("delay")
    if dl:
        ver = dl.get("verified", [])
        rows.append(("critical delays of the reduced controller " +
                     ", ".join(f"{_fmt(t)} s at {V} m/s" for V, t in dl["critical_delay_s"].items()),
                     "imaginary-axis crossings of the exact-delay loop (delay.critical_delays), tally cross-checked "
                     f"by rightmost_roots (verified: {', '.join(map(str, ver)) if ver else '—'})"))
    cert = S.get("certificates")
    if cert:
        for n, c in cert.get("controllers", {}).items():
            if c["unstable_at_m_s"]:
                claim = (f"{c['label']} controller at tau_d = {cert['tau_d_s']:g} s: stable at {_speeds(c['stable_at_m_s'])}, "
                         f"**UNSTABLE at {_speeds(c['unstable_at_m_s'])}** (checked)")
            else:
                claim = f"{c['label']} controller stable at tau_d = {cert['tau_d_s']:g} s at {_speeds(c['stable_at_m_s'])} (checked)"
            rows.append((claim, "rightmost roots of the exact-delay loop at each speed (table above)"))
    tn = S.get("tuning")
    if tn:
        req = tn.get("requirements") or {}
        rows.append((f"tuning (status `{tn['status']}`): requirements " +
                     ", ".join(f"{k.split('_')[0]} {'met' if v else 'NOT met'}" for k, v in req.items() if isinstance(v, bool)),
                     "verify_wing_controller on the delay module's own loop (no generalized plant): rightmost roots at "
                     "tau_d on the tuning speeds, critical delays by crossings, exact-delay H-inf on a frequency grid"))
    return rows


def _report(run: DesignRun) -> str:
    S = run.summary
    P = PAPER_VALUES
    lines = [f"# Design report: {S['problem']}", "", f"Source: `{S.get('source')}`", ""]
    env = S.get("environment")
    if env:
        pk = ", ".join(f"{k} {v}" for k, v in env["packages"].items() if v)
        th = env.get("blas_threads")
        lines += [f"Computed with Python {env['python']} ({env['machine']}), {pk}; BLAS threads: "
                  f"{th if th is not None else 'as the process had them (not pinned)'} "
                  "(the design's outcome depends on it at the rounding level, `asedesign.reproducibility`).", ""]
    warn = report_warnings(S)
    if warn:
        lines += ["## Warnings", ""] + [f"- {w}" for w in warn] + [""]
    lines += ["## Headline numbers (ours next to the seed paper's)", "", "| quantity | ours | paper |", "|---|---|---|"]
    f = S["structure"]["frequencies_hz"]
    for i, fp in enumerate(P["frequencies_hz"]):
        if i < len(f):
            lines.append(f"| natural frequency {i + 1} [Hz] ({S['structure']['mode_types'][i]}) | {f[i]:.3f} | {fp} |")
    pl, pk = S.get("plant", {}), S.get("pk_flutter", {})
    lines.append(f"| flutter speed, state space [m/s] | {_fmt(pl.get('flutter_speed_m_s'))} | {P['flutter_speed_m_s']} |")
    lines.append(f"| flutter frequency, state space [Hz] | {_fmt(pl.get('flutter_frequency_hz'))} | {P['flutter_frequency_hz']} |")
    lines.append(f"| flutter speed, p-k [m/s] | {_fmt(pk.get('flutter_speed_m_s'))} | {P['flutter_speed_m_s']} |")
    lines.append(f"| flutter frequency, p-k [Hz] | {_fmt(pk.get('flutter_frequency_hz'))} | {P['flutter_frequency_hz']} |")
    lines.append(f"| open-loop states | {pl.get('n_states_aeroelastic', 0) + pl.get('n_states_actuators', 0)} | "
                 f"{P['open_loop_states']} (its parts add up to 30) |")
    if "rfa" in S:
        r = S["rfa"]
        lines.append(f"| RFA lags / normalised RMS error | {r['n_lags']} / {r['rms_error']:.2e} | 6 / — |")
    sy, rd, dl, tn = S.get("synthesis"), S.get("reduction"), S.get("delay"), S.get("tuning")
    cert = (S.get("certificates") or {}).get("controllers", {})
    if sy:
        lines.append(f"| H-inf synthesis ({sy['method']}): certified gamma / order | {sy['closed_loop_hinf']:.4g} / "
                     f"{sy['controller_order']} | — / {P['controller_order_full']} |")
        lines.append(f"| full-order loop, Pade(tau_d) plant, stable at (checked) | {_speeds(sy['stable_at_speeds_m_s'])} | 20–23 m/s |")
    if rd:
        lines.append(f"| reduced controller order / loop with the Pade plant stable at V_d | {rd['order']} / "
                     f"{'yes' if rd['closed_loop_stable'] else 'NO'} | {P['controller_order_reduced']} / yes |")
        lines.append(f"| lowest stabilising order (weighted BT / plain BT) | {rd['lowest_stabilising_order']} / "
                     f"{rd['lowest_stabilising_order_plain_bt']} | — |")
    for name, c in cert.items():
        tau = S["certificates"]["tau_d_s"]
        val = _speeds(c["stable_at_m_s"]) + (f"; **UNSTABLE at {_speeds(c['unstable_at_m_s'])}**" if c["unstable_at_m_s"] else "")
        lines.append(f"| {c['label']} controller stable at tau_d = {tau:g} s at (checked, exact delay) | {val} | — |")
    if dl:
        for V, t in dl["critical_delay_s"].items():
            ref = P["critical_delay_s"].get(V)
            lines.append(f"| critical delay at {V} m/s, reduced controller [s] | {_fmt(t)} | {ref if ref else '—'} |")
    if tn:
        lines.append(f"| tuning: solver status / feasible / verified | `{tn['status']}` / {tn['feasible']} / "
                     f"{tn['verification_passed']} | — |")
        for V, t in tn["critical_delay_s"].items():
            lines.append(f"| critical delay at {V} m/s, tuned controller [s] | {_fmt(t)} | — |")
        req = tn.get("requirements") if isinstance(tn.get("requirements"), dict) else {}
        for k, v in req.items():
            if isinstance(v, bool):
                lines.append(f"| tuning requirement {k.replace('_', ' ')} | {'met' if v else 'NOT met'} | — |")
    for name, c in cert.items():
        a = c.get("at_design")
        if a:
            own = " (a pole of the controller itself)" if a["rightmost_is_controller_pole"] else ""
            lines.append(f"| {c['label']}: loop spectral abscissa at V_d, tau_d [1/s] / rightmost root not a "
                         f"controller pole | {a['loop_abscissa']:+.4g}{own} / {_z(a['aeroelastic_root'])} | — |")
    lines += _stability_table(S)
    claims = checked_claims(S)
    if claims:
        lines += ["", "## Claims and the certificate behind each", "", "| claim | certificate |", "|---|---|"]
        lines += [f"| {c} | {w} |" for c, w in claims]
    solvers = {a: (b, c, d) for a, b, c, d in _solver_rows(S)}
    lines += ["", "## Stages", "", "`completed`: the stage ran to its end without an exception; the solver status is the "
              "solver's own word (`optimal_inaccurate` is not `optimal`) and its raw status.", "",
              "| stage | time [s] | cached | completed | solver | solver status (raw) |", "|---|---|---|---|---|---|"]
    for s in run.stages:
        sv = solvers.get(_solver_stage(s.name))
        cells = (f"{sv[0]} | `{sv[1]}` (`{sv[2]}`)" if sv else "— | —")
        done = "yes" if s.status == "ok" else s.status
        lines.append(f"| {s.name} | {s.seconds:.2f} | {'yes' if s.cached else 'no'} | {done} | {cells} |")
    figs = [Path(p).name for p in run.files if p.endswith(".png")]
    if figs:
        lines += ["", "## Figures", ""]
        for name in figs:
            lines += [f"### {_FIGURE_TITLES.get(name, name)}", "", f"![{name}]({name})", ""]
    lines += ["", "## Files", ""] + [f"- `{Path(p).name}`" for p in run.files if not p.endswith("report.md")]
    return "\n".join(lines) + "\n"


def render_report(run) -> str:
    """The Markdown report of ``run`` (anything with ``summary``, ``stages`` and ``files``)."""
    return _report(run)
