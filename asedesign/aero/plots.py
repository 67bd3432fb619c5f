"""Figures of the aerodynamic stage (return matplotlib Figures; never show)."""
from __future__ import annotations

import numpy as np

from ..errors import InputError

__all__ = ["cp_map_figure"]


def cp_map_figure(mesh, cp, *, titles=None, suptitle: str = "", cmap: str = "RdBu_r"):
    """Planform maps of the real and imaginary parts of Cp, one row per case.

    Every box of the mesh is drawn as its own quadrilateral (corners in the x-y plane), so the
    leading- and trailing-edge surfaces with their own chordwise divisions show as they are.

    Parameters
    ----------
    mesh : AeroMesh
    cp : ndarray (n_box,) or (n_box, n_cases), complex
        Pressure coefficients [-] (positive up, :mod:`asedesign.conventions`).
    titles : sequence of str, optional
        One per case.
    suptitle : str
        Figure title.
    cmap : str
        Diverging colour map (each panel symmetric about Cp = 0).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.collections import PolyCollection
    from matplotlib.figure import Figure

    cp = np.asarray(cp)
    if cp.ndim == 1:
        cp = cp[:, None]
    n = mesh.n_boxes
    if cp.ndim != 2 or cp.shape[0] != n:
        raise InputError("cp", cp.shape, f"must have {n} rows (one per box of the mesh)")
    if not np.all(np.isfinite(cp)):
        raise InputError("cp", "non-finite values", "must be finite")
    m = cp.shape[1]
    if titles is not None and len(titles) != m:
        raise InputError("titles", len(titles), f"must have one title per case ({m})")
    verts = np.asarray(mesh.corners)[:, :, [1, 0]]  # (y, x): span horizontal, chord down the page
    y0, y1 = float(verts[..., 0].min()), float(verts[..., 0].max())
    x0, x1 = float(verts[..., 1].min()), float(verts[..., 1].max())
    aspect = (y1 - y0) / max(x1 - x0, 1e-12)
    w = 5.2
    h = max(1.3, min(3.0, w / aspect * 1.6))
    fig = Figure(figsize=(2 * w, h * m + 0.6))
    for i in range(m):
        for p, (part, label) in enumerate(((cp[:, i].real, "Re Cp"), (cp[:, i].imag, "Im Cp"))):
            ax = fig.add_subplot(m, 2, 2 * i + p + 1)
            lim = float(np.max(np.abs(part))) or 1.0
            pc = PolyCollection(verts, array=part, cmap=cmap, edgecolors="none")
            pc.set_clim(-lim, lim)
            ax.add_collection(pc)
            ax.set_xlim(y0, y1)
            ax.set_ylim(x1, x0)  # leading edge at the top
            ax.set_aspect("equal")
            fig.colorbar(pc, ax=ax, fraction=0.04, pad=0.02)
            head = f"{titles[i]}: {label}" if titles is not None else label
            ax.set_title(head, fontsize=8)
            ax.tick_params(labelsize=7)
            if i == m - 1:
                ax.set_xlabel("y [m]", fontsize=8)
            if p == 0:
                ax.set_ylabel("x [m] (aft)", fontsize=8)
    if suptitle:
        fig.suptitle(suptitle, fontsize=9)
    fig.tight_layout()
    return fig
