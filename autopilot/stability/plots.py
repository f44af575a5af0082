"""Nyquist plots like Fig. 3, 4(a–c) and 5, written as PNG files (matplotlib, Agg canvas, no pyplot)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import control as ct
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure as MplFigure

from autopilot.stability.example import example_loop
from autopilot.stability.nyquist import nyquist_data
from autopilot.stability.tables import FIGURES

#: The paper's line styles: solid blue, dashed green, dotted red.
_STYLES = (("tab:blue", "-"), ("tab:green", "--"), ("tab:red", ":"))


def nyquist_figure(loops: Sequence[ct.StateSpace], labels: Sequence[str], title: str) -> MplFigure:
    """Nyquist plots of several loops (ω > 0 and its mirror), zoomed on the critical point."""
    fig = MplFigure(figsize=(6.0, 5.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    styles = list(_STYLES) if len(loops) == 3 else [_STYLES[0], _STYLES[2], _STYLES[1]]
    # Window: the critical point and every part of the plots within |L| < 2 (the integrators'
    # branches to infinity are clipped).
    xs, ys = [-1.0, 0.0], [0.0]
    for loop, label, (color, ls) in zip(loops, labels, styles, strict=False):
        data = nyquist_data(loop)
        resp = data.response
        near = resp[np.abs(resp) < 2.0]
        xs += list(near.real)
        ys += list(np.abs(near.imag))
        ax.plot(resp.real, resp.imag, color=color, linestyle=ls, label=f"{label} (N = {data.encirclements})")
        ax.plot(resp.real, -resp.imag, color=color, linestyle=ls, alpha=0.5)
    ax.plot([-1.0], [0.0], "k+", markersize=12, markeredgewidth=2)
    ax.annotate("−1", (-1.0, 0.0), textcoords="offset points", xytext=(-14, 6))
    centre = 0.5 * (min(xs) + max(xs))
    half = 1.15 * max(0.5 * (max(xs) - min(xs)), min(max(ys), 1.5))
    ax.set_xlim(centre - half, centre + half)
    ax.set_ylim(-half, half)
    ax.set_aspect("equal")
    ax.axhline(0.0, color="0.8", linewidth=0.8)
    ax.axvline(0.0, color="0.8", linewidth=0.8)
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    ax.set_title(title)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return fig


def write_paper_figures(directory: Path) -> list[Path]:
    """Fig. 3, 4(a), 4(b), 4(c) and 5 as ``fig3.png`` … ``fig5.png`` in ``directory``."""
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for spec in FIGURES:
        fig = nyquist_figure([example_loop(c.gains) for c in spec.cases], spec.labels, spec.title)
        path = directory / f"{spec.name}.png"
        fig.savefig(path, dpi=110)
        written.append(path)
    return written


def write_rov_figure(continuous: ct.StateSpace, discrete: ct.StateSpace, rate_hz: float, path: Path) -> Path:
    """Nyquist plot of the ROV loop, continuous and sampled at ``rate_hz``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = nyquist_figure([continuous, discrete], ["continuous", f"sampled {rate_hz:g} Hz"],
                         "ROV depth loop at hover, broken at τ")
    fig.savefig(path, dpi=110)
    return path
