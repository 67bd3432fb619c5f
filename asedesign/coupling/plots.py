"""Figures of the coupling stage (return matplotlib Figures; never show)."""
from __future__ import annotations

import numpy as np

__all__ = ["vg_figure"]


def vg_figure(res, *, labels=None, title: str | None = None):
    """V-g and V-f curves of every tracked mode of a p-k solution, crossings marked.

    Parameters
    ----------
    res : FlutterResult
        From :func:`asedesign.coupling.flutter.pk_flutter` / :func:`~asedesign.coupling.analysis.problem_flutter`.
    labels : sequence of str, optional
        Mode labels (e.g. ``modes.mode_labels``).
    title : str, optional
        Default: the method and density.

    Returns
    -------
    matplotlib.figure.Figure
        Damping ``g`` [-] (top) and frequency [Hz] (bottom) against speed [m/s].
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 7.0))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    V = np.asarray(res.speeds)
    for j in range(res.damping.shape[1]):
        lab = labels[j] if labels is not None and j < len(labels) else f"mode {j + 1}"
        ax1.plot(V, res.damping[:, j], label=lab)
        ax2.plot(V, res.frequencies_hz[:, j], label=lab)
    ax1.axhline(0.0, color="k", lw=0.7)
    for c in res.crossings:
        mk = "o" if c.kind == "flutter" else "s"
        ax1.plot([c.speed_m_s], [0.0], "k" + mk, mfc="none")
        ax2.plot([c.speed_m_s], [c.frequency_hz], "k" + mk, mfc="none")
        ax2.annotate(f"{c.kind} {c.speed_m_s:.2f} m/s", (c.speed_m_s, c.frequency_hz), fontsize=8,
                     textcoords="offset points", xytext=(4, 4))
    ax1.set_ylabel("damping g [-]")
    ax1.set_ylim(max(-1.0, float(np.min(res.damping)) * 1.1), max(0.2, float(np.max(res.damping)) * 1.1))
    ax2.set_ylabel("frequency [Hz]")
    ax2.set_xlabel("V [m/s]")
    ax1.legend(fontsize=8, ncol=3)
    ax1.set_title(title or f"p-k flutter analysis, rho = {res.rho:g} kg/m^3")
    ax1.grid(alpha=0.3)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    return fig
