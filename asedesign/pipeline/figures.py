"""Figures of the design run that need a little computing first (Cp maps, RFA fit, tuning).

Each function returns a matplotlib Figure (never shows it) built with the stage's own plot
function (:mod:`asedesign.aero.plots`, :mod:`asedesign.rfa.report`,
:mod:`asedesign.coupling.plots`, :mod:`asedesign.delay.plots`); :func:`run_design` saves them.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from .._arrays import readonly, set_array

__all__ = [
    "DelayAbscissaGrid",
    "cp_maps_figure",
    "delay_abscissa_grid",
    "montecarlo_figure",
    "rfa_fit_figure",
    "rfa_result_from_arrays",
    "tuning_comparison_figure",
]

log = logging.getLogger(__name__)


def cp_maps_figure(problem, *, k: float = 0.3):
    """DLM Cp maps of the four control-surface modes of eq. (59) at reduced frequency ``k``.

    One influence matrix at ``k`` on the problem's mesh (the paper's figs. 7-10 are at k = 0.3).
    """
    from ..aero import (
        CONTROL_MODES_DEG,
        influence_matrix,
        mesh_from_problem,
        mode_normalwash,
        pressures,
    )
    from ..aero.plots import cp_map_figure

    mesh = mesh_from_problem(problem)
    mach = problem.flight.mach
    aic = influence_matrix(mesh, k, mach, wall=problem.aero.wall, kernel=problem.aero.kernel)
    cp = pressures(aic, mode_normalwash(mesh, k))
    titles = [f"Mode-{j + 1} (" + ", ".join(f"{b:+.0f}" for b in CONTROL_MODES_DEG[j]) + " deg)"
              for j in range(cp.shape[1])]
    return cp_map_figure(mesh, cp, titles=titles,
                         suptitle=f"{problem.name}: Cp of the eq. (59) modes (LEI, TEI, LEO, TEO), "
                                  f"k = {k:g}, M = {mach:g}, {mesh.n_boxes} boxes")


def rfa_result_from_arrays(arr, gafs):
    """An :class:`~asedesign.rfa.model.RfaResult` from the cached RFA arrays and the GAFs it fits."""
    from ..rfa.model import GafData, RfaResult, fit_errors
    from ..solvers import SolveInfo, SolverStatus

    data = GafData(gafs.k, gafs.Q, gafs.b_ref, gafs.n_modes)
    info = SolveInfo("cache", SolverStatus(str(arr["status"])), str(arr["raw_status"]), None,
                     float(arr["solve_s"]))
    shell = RfaResult(A0=arr["A0"], A1=arr["A1"], A2=arr["A2"], D=arr["D"], E=arr["E"], R=arr["R"],
                      b_ref=float(arr["b_ref"]), n_modes=gafs.n_modes, method="minimum_state",
                      n_lags=int(np.unique(arr["R"]).size), errors=None, objective=float("nan"), info=info,
                      solve_s=float(arr["solve_s"]), a2=bool(np.any(arr["A2"] != 0)))
    errors = fit_errors(data, shell.evaluate(data.k))
    import dataclasses

    return dataclasses.replace(shell, errors=errors), data


def rfa_fit_figure(arr, gafs, *, max_elements: int = 16):
    """GAF entries against k: tabulated (markers) and minimum-state fit (lines).

    Draws the diagonal modal entries, the first two rows of the control columns and then the
    worst-fitted remaining entries, up to ``max_elements`` panels.
    """
    from ..rfa.report import plot_fit

    rfa, data = rfa_result_from_arrays(arr, gafs)
    nm, nc = rfa.n_modes, rfa.n_cols
    chosen = [(i, i) for i in range(nm)] + [(i, j) for i in range(min(2, nm)) for j in range(nm, nc)]
    rest = sorted(((i, j) for i in range(rfa.n_rows) for j in range(nc) if (i, j) not in chosen),
                  key=lambda ij: -rfa.errors.element_rms[ij])
    chosen = (chosen + rest)[:max_elements]
    return plot_fit(rfa, data, elements=chosen)


@dataclass(frozen=True, eq=False)
class DelayAbscissaGrid:
    """Spectral abscissa of the delayed wing loop on a speed x delay grid, per controller.

    Attributes
    ----------
    labels : tuple of str
        Controllers.
    speeds : ndarray (n_V,)
        [m/s]
    taus : ndarray (n_tau,)
        [s]
    abscissa : ndarray (n_ctrl, n_V, n_tau)
        max Re(lambda) [1/s] of the characteristic roots (eq. 48).
    """

    labels: tuple
    speeds: np.ndarray
    taus: np.ndarray
    abscissa: np.ndarray

    def __post_init__(self):
        set_array(self, "speeds", readonly(self.speeds, name="speeds", shape=(None,)))
        set_array(self, "taus", readonly(self.taus, name="taus", shape=(None,)))
        set_array(self, "abscissa", readonly(self.abscissa, name="abscissa",
                                             shape=(len(self.labels), self.speeds.size, self.taus.size)))


def delay_abscissa_grid(system, actuators, controllers, speeds, taus, rho: float, *, labels) -> DelayAbscissaGrid:
    """max Re(lambda) of ``u(t) = K y(t - tau)`` for every controller, speed and delay.

    ``tau = 0`` uses the eigenvalues of ``A0 + A1``; other delays
    :func:`asedesign.delay.rightmost_roots` (Newton-polished).
    """
    from ..delay import rightmost_roots
    from ..delay.wing import wing_delayed_loop

    speeds = np.asarray(speeds, dtype=float)
    taus = np.asarray(taus, dtype=float)
    out = np.full((len(controllers), speeds.size, taus.size), np.nan)
    for c, K in enumerate(controllers):
        for i, V in enumerate(speeds):
            loop = wing_delayed_loop(system, actuators, K, float(V), rho)
            A0, A1 = loop.matrices()
            for j, tau in enumerate(taus):
                if tau == 0.0:
                    out[c, i, j] = float(np.max(np.linalg.eigvals(np.asarray(A0) + np.asarray(A1)).real))
                else:
                    out[c, i, j] = float(rightmost_roots([A0, A1], [0.0, float(tau)], count=4).spectral_abscissa)
    return DelayAbscissaGrid(tuple(labels), speeds, taus, out)


def tuning_comparison_figure(grid: DelayAbscissaGrid, *, tau_design: float, critical=None):
    """Before / after tuning: :func:`asedesign.delay.plots.abscissa_comparison_figure` of ``grid``."""
    from ..delay.plots import abscissa_comparison_figure

    return abscissa_comparison_figure(grid.taus, grid.speeds, grid.abscissa, list(grid.labels),
                                      tau_design=tau_design, critical=critical)


def montecarlo_figure(result):
    """Monte-Carlo robustness: open-loop flutter speeds and closed-loop abscissae of the samples.

    Parameters
    ----------
    result : RobustnessResult
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 4.0))
    ax1, ax2, ax3 = fig.subplots(1, 3)
    v = result.flutter_speed_m_s[np.isfinite(result.flutter_speed_m_s)]
    if v.size:
        ax1.hist(v, bins=max(5, min(20, v.size // 2)), color="C0", alpha=0.8)
    if result.nominal.flutter_speed_m_s == result.nominal.flutter_speed_m_s:  # not NaN
        ax1.axvline(result.nominal.flutter_speed_m_s, color="k", lw=1.0, label="nominal")
        ax1.legend(fontsize=7)
    ax1.set_xlabel("open-loop flutter speed [m/s]")
    ax1.set_ylabel("samples")
    ax1.set_title(f"(a) p-k flutter, {len(result.cases)} samples", fontsize=9)
    a = result.abscissa.reshape(len(result.cases), -1).max(axis=1)
    ax2.plot(result.flutter_speed_m_s, a, "o", ms=4)
    ax2.axhline(0.0, color="k", lw=0.7)
    ax2.set_xlabel("open-loop flutter speed [m/s]")
    ax2.set_ylabel("closed-loop max Re(lambda) [1/s]")
    ax2.set_title(f"(b) closed loop, {100 * result.fraction_stable:.0f} % stable", fontsize=9)
    names = list(result.parameters)
    for j, n in enumerate(names):
        ax3.plot(result.factors[:, j], a, "o", ms=3, label=n)
    ax3.axhline(0.0, color="k", lw=0.7)
    ax3.set_xlabel("factor [-]")
    ax3.set_title("(c) abscissa against each factor", fontsize=9)
    ax3.legend(fontsize=7)
    for ax in (ax1, ax2, ax3):
        ax.grid(alpha=0.3)
    grid = ", ".join(f"{V:g}" for V in result.speeds)
    fig.suptitle(f"robustness: speeds {grid} m/s, delays {', '.join(f'{t:g}' for t in result.delays)} s", fontsize=9)
    fig.tight_layout()
    return fig
