"""A time plot on textual-plotext that counts its redraws (the benchmark reads the count)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from rich.console import RenderableType
from textual_plotext import PlotextPlot

from rovgcs.history import decimate


@dataclass(frozen=True)
class Series:
    label: str
    t: np.ndarray
    y: np.ndarray
    color: str = "cyan"


class TimePlot(PlotextPlot):
    """Lines against time; ``show`` replaces the data and schedules one redraw."""

    def __init__(self, title: str, ylabel: str, *, id: str | None = None, invert_y: bool = False) -> None:
        super().__init__(id=id)
        self.title_text = title
        self.ylabel_text = ylabel
        self.invert_y = invert_y
        self.renders = 0
        self.points = 0

    def show(self, series: Sequence[Series], xlim: tuple[float, float] | None = None) -> None:
        plt = self.plt
        plt.clear_data()
        plt.clear_figure()
        plt.title(self.title_text)
        plt.ylabel(self.ylabel_text)
        plt.xlabel("t (s)")
        buckets = max(10, self.size.width)
        self.points = 0
        for s in series:
            t, y = decimate(s.t, s.y, buckets)
            if len(t):
                plt.plot(t.tolist(), y.tolist(), label=s.label, color=s.color, marker="braille")
                self.points += len(t)
        if xlim is not None and xlim[1] > xlim[0]:
            plt.xlim(*xlim)
        if self.invert_y:
            # Depth is positive down: deeper is lower on the screen.
            plt.yreverse()
        self.refresh()

    def render(self) -> RenderableType:
        self.renders += 1
        return super().render()
