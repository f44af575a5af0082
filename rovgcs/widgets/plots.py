"""Time plots drawn in braille characters with numpy, cheap enough to redraw at 10 Hz and more.

Why not textual-plotext: plotext builds its canvas point by point in Python; three plots of a
60 s window cost 40–100 ms per redraw (measured: bench/bench_gcs.py), which alone would use most
of a core at 10 redraws/s. Here the lines are rasterised with numpy into a grid of braille dots
(2 × 4 per character) and the text is assembled per row: about a millisecond per plot.

A plot shows: a title line with the legend, y labels in a left gutter, the curves, and x labels
(seconds) at the bottom. Each character cell takes the colour of the last series drawn into it.
The widget uses Textual's line API: it hands over ready-made strips of segments, which spares the
compositor parsing and wrapping a rich text of several thousand cells at every redraw.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import groupby

import numpy as np
from rich.segment import Segment
from rich.style import Style
from textual.strip import Strip
from textual.widget import Widget

from rovgcs.history import decimate

#: Bit of each dot of a braille cell, indexed [row 0..3][column 0..1] (Unicode braille patterns).
_DOT_BITS = np.array([[0x01, 0x08], [0x02, 0x10], [0x04, 0x20], [0x40, 0x80]], dtype=np.uint8)
_BRAILLE_BASE = 0x2800
GUTTER = 8  # characters for the y labels


@dataclass(frozen=True)
class Series:
    label: str
    t: np.ndarray
    y: np.ndarray
    color: str = "cyan"


def nice_limits(lo: float, hi: float, min_span: float = 0.0) -> tuple[float, float]:
    """A y range that contains [lo, hi] with a little headroom, at least ``min_span`` wide, whose ends
    and middle are round numbers (the three labels the gutter shows).

    The minimum span keeps sensor noise from filling the plot when nothing happens (a vehicle at
    rest shows a flat line, not millimetre wiggles blown up to full height).
    """
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return 0.0, max(min_span, 1.0)
    span = hi - lo
    if span < min_span:
        mid = 0.5 * (lo + hi)
        lo, hi = mid - 0.5 * min_span, mid + 0.5 * min_span
    elif span <= 1e-12:
        pad = max(abs(hi) * 0.1, 0.05)
        lo, hi = lo - pad, hi + pad
    # A quarter of the range in a 1-2-2.5-5 step, ends rounded out to multiples of it (that is the
    # headroom), an even number of steps: top, middle and bottom all read as round numbers.
    raw = 0.25 * (hi - lo)
    magnitude = 10.0 ** math.floor(math.log10(raw))
    step = next(m * magnitude for m in (1.0, 2.0, 2.5, 5.0, 10.0) if m * magnitude >= raw)
    bottom = math.floor(lo / step + 1e-9) * step
    top = math.ceil(hi / step - 1e-9) * step
    if round((top - bottom) / step) % 2:
        top += step
    return bottom, top


def rasterise(x: np.ndarray, y: np.ndarray, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (integer arrays) of the polyline through (x, y), given in pixel units.

    Consecutive finite points are joined by straight runs of pixels; a NaN breaks the line.
    """
    ok = np.isfinite(x) & np.isfinite(y)
    if not ok.any():
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    x = np.clip(x, -1.0, width)
    y = np.clip(y, -1.0, height)
    # Segments between neighbours that are both finite, plus isolated points.
    seg = ok[:-1] & ok[1:]
    x0, y0, x1, y1 = x[:-1][seg], y[:-1][seg], x[1:][seg], y[1:][seg]
    steps = np.ceil(np.maximum(np.abs(x1 - x0), np.abs(y1 - y0))).astype(int) + 1
    if steps.size:
        starts = np.repeat(np.cumsum(steps) - steps, steps)
        k = np.arange(int(steps.sum())) - starts
        idx = np.repeat(np.arange(steps.size), steps)
        frac = k / np.maximum(steps[idx] - 1, 1)
        px = x0[idx] + frac * (x1 - x0)[idx]
        py = y0[idx] + frac * (y1 - y0)[idx]
    else:
        px = py = np.zeros(0)
    px = np.concatenate((px, x[ok]))
    py = np.concatenate((py, y[ok]))
    ix, iy = np.rint(px).astype(int), np.rint(py).astype(int)
    keep = (ix >= 0) & (ix < width) & (iy >= 0) & (iy < height)
    return ix[keep], iy[keep]


def _label(v: float) -> str:
    text = f"{v:.3g}"
    return text if len(text) < GUTTER else f"{v:.1e}"


class TimePlot(Widget):
    """Lines against time; :meth:`show` replaces the data and schedules one redraw."""

    DEFAULT_CSS = """
    TimePlot { width: 1fr; height: 1fr; }
    """

    def __init__(self, title: str, ylabel: str, *, id: str | None = None, invert_y: bool = False,
                 min_span: float = 0.0, ylim: tuple[float, float] | None = None) -> None:
        super().__init__(id=id)
        self.title_text = title
        self.ylabel_text = ylabel
        self.invert_y = invert_y
        self.min_span = min_span
        self.fixed_ylim = ylim
        self.renders = 0
        self.points = 0
        self._series: Sequence[Series] = ()
        self._xlim: tuple[float, float] | None = None
        self._strips: list[Strip] | None = None

    def show(self, series: Sequence[Series], xlim: tuple[float, float] | None = None) -> None:
        buckets = max(10, self.size.width * 2)  # one min/max pair per dot column is all that can show
        thinned = []
        for s in series:
            t, y = decimate(s.t, s.y, buckets)
            thinned.append(Series(s.label, t, y, s.color))
        self._series = thinned
        self.points = sum(len(s.t) for s in thinned)
        self._xlim = xlim
        self._strips = None
        self.refresh()

    def _limits(self) -> tuple[tuple[float, float], tuple[float, float]]:
        ts = [s.t for s in self._series if len(s.t)]
        ys = [s.y for s in self._series if len(s.y)]
        if self._xlim is not None and self._xlim[1] > self._xlim[0]:
            xlim = self._xlim
        elif ts:
            lo, hi = min(float(t[0]) for t in ts), max(float(t[-1]) for t in ts)
            xlim = (lo, hi if hi > lo else lo + 1.0)
        else:
            xlim = (0.0, 1.0)
        if self.fixed_ylim is not None:
            return xlim, self.fixed_ylim
        if not ys:
            return xlim, nice_limits(math.nan, math.nan, self.min_span)
        lo, hi = min(float(np.min(y)) for y in ys), max(float(np.max(y)) for y in ys)
        return xlim, nice_limits(lo, hi, self.min_span)

    def on_resize(self) -> None:
        self._strips = None

    def render_line(self, y: int) -> Strip:
        if self._strips is None or len(self._strips) != self.size.height:
            self._strips = self._build()
        return self._strips[y] if 0 <= y < len(self._strips) else Strip.blank(self.size.width)

    def _build(self) -> list[Strip]:
        """Every line of the plot, as strips (counted as one redraw)."""
        self.renders += 1
        width, height = self.size.width, self.size.height
        dim, bold = Style(dim=True), Style(bold=True)
        legend = [Segment(f" {self.title_text} ({self.ylabel_text})", bold)]
        for s in self._series:
            legend += [Segment("  ━ ", _style(s.color)), Segment(s.label)]
        lines = [Strip(legend).crop(0, width)]
        cols, rows = width - GUTTER - 1, height - 2
        if cols < 4 or rows < 2:
            return lines + [Strip.blank(width)] * max(0, height - 1)
        (x0, x1), (y0, y1) = self._limits()
        pw, ph = 2 * cols, 4 * rows
        bits = np.zeros((rows, cols), dtype=np.uint8)
        colour = np.full((rows, cols), -1, dtype=int)
        for k, s in enumerate(self._series):
            if not len(s.t):
                continue
            px = (s.t - x0) / (x1 - x0) * (pw - 1)
            frac = (s.y - y0) / (y1 - y0)
            py = (frac if self.invert_y else 1.0 - frac) * (ph - 1)
            ix, iy = rasterise(px, py, pw, ph)
            cy, cx = iy // 4, ix // 2
            np.bitwise_or.at(bits, (cy, cx), _DOT_BITS[iy % 4, ix % 2])
            colour[cy, cx] = k
        styles = [_style(s.color) for s in self._series]
        glyphs = np.where(bits > 0, bits.astype(np.int32) + _BRAILLE_BASE, 0x20)
        top, bottom = (y0, y1) if self.invert_y else (y1, y0)
        labels = {0: _label(top), rows - 1: _label(bottom), rows // 2: _label(0.5 * (y0 + y1))}
        for r in range(rows):
            text = "".join(map(chr, glyphs[r].tolist()))
            segments = [Segment(f"{labels.get(r, ''):>{GUTTER}}┤", dim)]
            c = 0
            for key, group in groupby(colour[r].tolist()):
                n = sum(1 for _ in group)
                segments.append(Segment(text[c:c + n], styles[key] if key >= 0 else None))
                c += n
            lines.append(Strip(segments, width))
        axis = [" "] * cols
        for pos, value in ((0, x0), (cols // 2, 0.5 * (x0 + x1)), (cols - 1, x1)):
            text = f"{value:.0f}" if abs(x1 - x0) >= 10 else f"{value:.1f}"
            start = max(0, min(cols - len(text), pos - len(text) // 2))
            axis[start:start + len(text)] = text
        lines.append(Strip([Segment(" " * GUTTER + "└" + "".join(axis), dim)], width))
        return lines

    @property
    def text(self) -> str:
        """The plot as plain text (what a user reads; for tests)."""
        return "\n".join(self.render_line(y).text for y in range(self.size.height))


@functools.cache
def _style(color: str) -> Style:
    return Style(color=color)
