"""Figures of the delay stage (return matplotlib Figures; never show)."""
from __future__ import annotations

import numpy as np

__all__ = ["rightmost_roots_figure", "time_history_figure", "abscissa_comparison_figure"]


def rightmost_roots_figure(panels, *, max_freq_hz: float = 80.0):
    """Rightmost characteristic roots, one panel per case (like the paper's fig. 13).

    Parameters
    ----------
    panels : sequence of (title, roots)
        ``roots`` complex [rad/s].
    """
    from matplotlib.figure import Figure

    n = len(panels)
    cols = min(n, 2)
    rows = int(np.ceil(n / cols))
    fig = Figure(figsize=(5.0 * cols, 3.6 * rows))
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    for ax, (title, roots) in zip(axes, panels):
        r = np.asarray(roots)
        r = r[np.abs(r.imag) / (2 * np.pi) < max_freq_hz]
        ax.plot(r.real, r.imag / (2 * np.pi), "o", ms=4)
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("Re(lambda) [1/s]")
        ax.set_ylabel("Im(lambda) / 2 pi [Hz]")
        ax.grid(alpha=0.3)
    for ax in axes[n:]:
        ax.axis("off")
    fig.tight_layout()
    return fig


def time_history_figure(curves, *, ylabel: str = "q_1"):
    """Time histories (like fig. 15): ``curves`` is a sequence of (label, t [s], y)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 4.0))
    ax = fig.add_subplot(1, 1, 1)
    for label, t, y in curves:
        ax.plot(t, y, lw=0.9, label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def abscissa_comparison_figure(taus, speeds, abscissa, labels, *, tau_design: float | None = None,
                               critical=None):
    """Spectral abscissa of the delayed loop over delay and speed for several controllers.

    Made for "before / after tuning": panel (a) the rightmost-root real part against the delay at
    every speed (colour = speed, line style = controller), panel (b) against speed at the delay
    closest to ``tau_design``, panel (c) the critical delays against speed.

    Parameters
    ----------
    taus : array_like (n_tau,)
        Delays [s].
    speeds : array_like (n_V,)
        Speeds [m/s].
    abscissa : array_like (n_ctrl, n_V, n_tau)
        Spectral abscissa max Re(lambda) [1/s] (NaN where not computed).
    labels : sequence of str
        One per controller.
    tau_design : float, optional
        Delay for panel (b) [s] (default the largest delay).
    critical : sequence of mapping {speed: tau_c}, optional
        Critical delays [s] per controller for panel (c).
    """
    from matplotlib import cm
    from matplotlib.figure import Figure

    taus = np.asarray(taus, dtype=float)
    speeds = np.asarray(speeds, dtype=float)
    a = np.asarray(abscissa, dtype=float)
    if a.shape != (len(labels), speeds.size, taus.size):
        from ..errors import InputError

        raise InputError("abscissa", a.shape, f"must have shape (n_ctrl, n_V, n_tau) = {(len(labels), speeds.size, taus.size)}")
    ncol = 3 if critical else 2
    fig = Figure(figsize=(4.6 * ncol, 4.0))
    axes = fig.subplots(1, ncol)
    colors = cm.viridis(np.linspace(0, 0.9, speeds.size))
    styles = ["--", "-", ":", "-."]
    for c, lab in enumerate(labels):
        for i, V in enumerate(speeds):
            axes[0].plot(1e3 * taus, a[c, i], styles[c % 4], color=colors[i], lw=1.1,
                         label=f"{lab}, {V:g} m/s" if (i == 0 or i == speeds.size - 1) else None)
    axes[0].axhline(0.0, color="k", lw=0.7)
    axes[0].set_xlabel("delay tau [ms]")
    axes[0].set_ylabel("spectral abscissa max Re(lambda) [1/s]")
    axes[0].set_title("(a) over the delay (colour = speed)", fontsize=9)
    axes[0].legend(fontsize=6)
    j = int(np.argmin(np.abs(taus - (taus[-1] if tau_design is None else tau_design))))
    for c, lab in enumerate(labels):
        axes[1].plot(speeds, a[c, :, j], styles[c % 4] + "o", ms=3, label=lab)
    axes[1].axhline(0.0, color="k", lw=0.7)
    axes[1].set_xlabel("V [m/s]")
    axes[1].set_title(f"(b) over speed at tau = {1e3 * taus[j]:.4g} ms", fontsize=9)
    axes[1].legend(fontsize=7)
    if critical:
        for c, (lab, tc) in enumerate(zip(labels, critical)):
            v = sorted(float(k) for k in tc)
            t = [tc[k] for k in sorted(tc, key=float)]
            axes[2].plot(v, 1e3 * np.asarray(t, dtype=float), styles[c % 4] + "s", ms=4, label=lab)
        axes[2].set_xlabel("V [m/s]")
        axes[2].set_ylabel("critical delay [ms]")
        axes[2].set_title("(c) critical delay", fontsize=9)
        axes[2].legend(fontsize=7)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
