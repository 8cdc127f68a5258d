"""Programmatic model diagrams: Fig. 1A (the chain), Fig. 4 (two-oscillator models), Fig. 7 (where the
suppression domain lies, drawn from computed Fig. 2 data)."""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from matplotlib.patches import Circle, FancyArrowPatch, Rectangle

from ..model import Cochlea


def _chain(ax, labels, colors, y=0.0, marks=None, title=None, shade=None):
    n = len(labels)
    xs = np.arange(n, dtype=float)
    if shade is not None:
        for x0, x1, c in shade:
            ax.add_patch(Rectangle((x0 - 0.45, y - 0.55), x1 - x0 + 0.9, 1.1, color=c, alpha=0.25, lw=0))
    for x, lab, col in zip(xs, labels, colors, strict=True):
        ax.add_patch(Circle((x, y), 0.32, facecolor=col, edgecolor="k", lw=1))
        ax.text(x, y, lab, ha="center", va="center", fontsize=7)
    for x in xs[:-1]:
        ax.add_patch(FancyArrowPatch((x + 0.34, y), (x + 0.66, y), arrowstyle="-|>", mutation_scale=8, lw=1))
    ax.add_patch(FancyArrowPatch((-1.0, y), (-0.34, y), arrowstyle="-|>", mutation_scale=10, lw=1.2, color="C3"))
    ax.text(-1.05, y + 0.42, r"$F_{ext}$", fontsize=8, color="C3")
    for x, text in (marks or {}).items():
        ax.text(x, y - 0.62, text, ha="center", va="top", fontsize=7)
    if title:
        ax.text(-1.2, y + 0.85, title, fontsize=8, ha="left")
    ax.set_xlim(-1.4, n - 0.4)
    ax.set_aspect("equal")
    ax.axis("off")


def fig1a(cochlea: Cochlea) -> Figure:
    """Fig. 1A: N oscillators, feed-forward from the base (j = 1) to the apex (j = N)."""
    n = cochlea.n
    fig = Figure(figsize=(max(5.0, 0.75 * n + 1.5), 1.9), layout="constrained")
    ax = fig.add_subplot()
    labels = [str(j) for j in cochlea.oscillator]
    marks = {i: f"{w:.3g}" for i, w in enumerate(cochlea.cf_rad_s)}
    _chain(ax, labels, ["w"] * n, marks=marks,
           title=r"Fig. 1A: $\dot z_j = \omega_j[(\mu_j + i) z_j - |z_j|^2 z_j + F_j]$, $F_j = \kappa z_{j-1}$;"
                 r" CF (rad/s) below, base $\rightarrow$ apex")
    ax.set_ylim(-1.3, 1.2)
    return fig


def fig4() -> Figure:
    """Fig. 4: the two-oscillator reductions, (A) LSS: CF_probe then CF_sup; (B) HSS: CF_sup then CF_probe."""
    fig = Figure(figsize=(6.0, 2.6), layout="constrained")
    ax = fig.add_subplot()
    _chain(ax, ["CF$_p$", "CF$_s$"], ["k", "C3"], y=1.5, title="(A) LSS: the suppressor passes CF$_{probe}$ "
           "unamplified, peaks behind it")
    _chain(ax, ["CF$_s$", "CF$_p$"], ["C3", "k"], y=0.0, title="(B) HSS: the suppressor is amplified and "
           "compressed before CF$_{probe}$")
    for t in ax.texts:
        if t.get_text() in ("CF$_p$", "CF$_s$"):
            t.set_color("w")  # readable on the filled circles
    ax.set_xlim(-1.4, 6.0)
    ax.set_ylim(-0.8, 2.6)
    return fig


def fig7(fig2_ds: xr.Dataset) -> Figure:
    """Fig. 7: configuration of CF_probe / CF_sup and the suppression domain: the oscillators whose probe
    response, at the highest suppressor level, is suppressed more than at the probe place itself."""
    ratios = list(fig2_ds.sup_ratio.values)
    n = fig2_ds.oscillator.size
    fig = Figure(figsize=(max(5.0, 0.75 * n + 1.5), 1.5 * len(ratios) + 0.4), layout="constrained")
    ax = fig.add_subplot()
    jp = int(fig2_ds.probe_place)
    top = float(fig2_ds.sup_db.max())
    for k, r in enumerate(ratios):
        y = 2.0 * (len(ratios) - 1 - k)
        js = int(fig2_ds.sup_place.sel(sup_ratio=r))
        s = fig2_ds.probe_rel_db.sel(sup_ratio=r, sup_db=top).values
        dom = np.nonzero(s < s[jp - 1])[0]
        colors = ["w"] * n
        colors[jp - 1] = "0.6"
        colors[js - 1] = "C3"
        shade = [(int(dom.min()), int(dom.max()), "C0")] if dom.size else None
        side = "LSS" if r < 1 else "HSS"
        _chain(ax, [str(j) for j in range(1, n + 1)], colors, y=y, shade=shade,
               marks={jp - 1: "CF$_{probe}$", js - 1: "CF$_{sup}$"},
               title=f"({'AB'[k] if k < 2 else k}) {side} r = {r:g}: shaded, suppressed more than the probe "
                     f"place at {top:g} dB SPL")
    ax.set_ylim(-1.3, 2.0 * len(ratios) - 0.7)
    return fig
