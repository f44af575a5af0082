"""Stacked line charts of time series, drawn straight onto pixels with Pillow: the report's Fig. 7 and Fig. 8.

Why not matplotlib here: ``rov-sim report`` must cost little more than reading the log
(issue 11: within 2× of ``load_run``), and matplotlib's import, first draw and PNG cost
1.0–1.5 s whatever the log's length (docs/logs.md, "The report's figure"), more than reading an
hour of log. Pillow (already matplotlib's own image writer) imports in 0.05 s, and the figure
needs only what is here: panels sharing a time axis, lines (solid or dashed, gaps kept),
vertical event markers, ticks at round numbers, a legend, titles. A line's pixels come from its
:func:`sim.report.envelope`, a few thousand points, so drawing them is cheap.

The style follows matplotlib's defaults (DejaVu Sans, the tab10 colours, 5 % margins around the
data, ticks on 1-2-2.5-5 steps, light grid, legend box), so the report reads like the
figures matplotlib draws elsewhere in the project (stability, identification, tuning).
Lines are drawn at twice the resolution and reduced (antialiasing); text, frames and ticks at
the final resolution. Pure: arrays in, an image out; no clock, no process.
"""

from __future__ import annotations

import functools
import importlib.util
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from PIL import Image, ImageDraw, ImageFont
from PIL.PngImagePlugin import PngInfo

RGB = tuple[int, int, int]
Style = Literal["solid", "dashed", "dotted"]
#: matplotlib's default colour cycle (tab10), the first four.
BLUE: RGB = (31, 119, 180)
ORANGE: RGB = (255, 127, 14)
GREEN: RGB = (44, 160, 44)
RED: RGB = (214, 39, 40)
BLACK: RGB = (0, 0, 0)
_GRID: RGB = (235, 235, 235)  # matplotlib's grid (#b0b0b0) at alpha 0.3 over white, a touch lighter
_EVENT: RGB = (153, 153, 153)  # "0.6"
#: Lines are drawn this many times larger, then reduced: each output pixel averages SCALE² samples.
SCALE = 2
#: matplotlib's dash patterns, in line widths: "--" and ":".
_DASHES = {"dashed": (3.7, 1.6), "dotted": (1.0, 1.65)}
#: Pixels: points farther out are drawn as if this far (see _polyline).
_FAR = 1e6
#: The pen of thin lines (see _polyline): offsets of one-pixel lines, in pixels before the reduction.
_PEN = ((0, 0), (-1, 0), (1, 0), (0, -1), (0, 1))
#: Tick spacing, as matplotlib's automatic one: at most 9 intervals across, labels about two
#: label heights apart up the side.
_X_INTERVALS_MAX = 9


@dataclass(frozen=True)
class Line:
    """A series to draw: ``t``, ``y`` (non-finite values are gaps), colour, width in points, style."""

    t: np.ndarray
    y: np.ndarray
    color: RGB
    width_pt: float = 1.0
    style: Style = "solid"
    label: str | None = None


@dataclass
class Panel:
    """One plotting area: its lines, y label, corner text, legend corner, title above it."""

    lines: Sequence[Line]
    ylabel: str = ""
    #: Larger values lower on the page (depth, positive down).
    inverted: bool = False
    corner_text: str = ""
    legend_at: Literal["upper right", "lower right"] = "upper right"
    title: str = ""
    title_pt: float = 10.0
    #: Times marked by a dotted vertical line (the disturbances).
    events: Sequence[float] = ()
    #: Height relative to the other panels.
    height: float = 1.0


@dataclass(frozen=True)
class Margins:
    """Where the panels go, as fractions of the figure (matplotlib's ``subplots_adjust``)."""

    left: float = 0.075
    right: float = 0.985
    top: float = 0.965
    bottom: float = 0.06
    hspace: float = 0.16


@dataclass
class Chart:
    """Panels stacked over one shared time axis, labelled below the last one."""

    panels: Sequence[Panel]
    xlabel: str = ""
    size_px: tuple[int, int] = (1100, 990)
    dpi: int = 110
    margins: Margins = field(default_factory=Margins)

    def boxes(self) -> list[tuple[int, int, int, int]]:
        """Each panel's plotting area in pixels: (left, top, right, bottom), top of the figure at 0."""
        w, h = self.size_px
        m = self.margins
        heights = np.array([p.height for p in self.panels], dtype=float)
        usable = (m.top - m.bottom) * h
        gap = m.hspace * usable / (len(heights) + m.hspace * (len(heights) - 1)) if len(heights) else 0.0
        unit = (usable - gap * (len(heights) - 1)) / heights.sum() if len(heights) else 0.0
        boxes, y = [], (1.0 - m.top) * h
        for ph in heights:
            boxes.append((round(m.left * w), round(y), round(m.right * w), round(y + ph * unit)))
            y += ph * unit + gap
        return boxes

    def xlim(self) -> tuple[float, float]:
        """The time axis: every panel's times with 5 % margins."""
        return data_limits([line.t for p in self.panels for line in p.lines])

    def ylim(self, panel: Panel) -> tuple[float, float]:
        """A panel's value axis: its lines' values with 5 % margins."""
        return data_limits([line.y for line in panel.lines])

    def to_pixels(self, index: int, t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Where times ``t`` and values ``y`` of panel ``index`` are drawn (pixel columns, rows; floats)."""
        left, top, right, bottom = self.boxes()[index]
        (x0, x1), (y0, y1) = self.xlim(), self.ylim(self.panels[index])
        with np.errstate(over="ignore", invalid="ignore"):  # (hostile values: far out, drawn as far as _FAR)
            px = left + _fraction(np.asarray(t, dtype=float), x0, x1) * (right - left)
            fy = _fraction(np.asarray(y, dtype=float), y0, y1)
            py = top + fy * (bottom - top) if self.panels[index].inverted else bottom - fy * (bottom - top)
        return px, py

    def render(self) -> Image.Image:
        """The figure as an RGB image."""
        w, h = self.size_px
        boxes = self.boxes()
        xlim = self.xlim()
        xticks = nice_ticks(*xlim, _X_INTERVALS_MAX)
        yticks = [nice_ticks(*self.ylim(p), _y_intervals(b[3] - b[1], self._pt(10))) for p, b in zip(
            self.panels, boxes, strict=True)]
        image = Image.new("RGB", (w, h), "white")
        for i, box in enumerate(boxes):
            image.paste(self._plot_area(i, xticks, yticks[i]).reduce(SCALE), box[:2])
        draw = ImageDraw.Draw(image, "RGBA")
        for i, (panel, box) in enumerate(zip(self.panels, boxes, strict=True)):
            self._frame(draw, image, i, box, xticks, yticks[i], last=i == len(self.panels) - 1)
            self._legend(draw, panel, box)
            if panel.title:
                draw.text(((box[0] + box[2]) / 2, box[1] - self._pt(6)), _printable(panel.title), fill=BLACK,
                          font=font(self._pt(panel.title_pt)), anchor="md")
        if self.xlabel and boxes:
            f = font(self._pt(10))
            bottom = boxes[-1][3] + self._pt(3.5 + 3.5) + _text_height(f)
            draw.text(((boxes[-1][0] + boxes[-1][2]) / 2, bottom + self._pt(3.5)), _printable(self.xlabel), fill=BLACK,
                      font=f, anchor="ma")
        return image

    def save(self, path: Path, metadata: dict[str, str] | None = None, compress_level: int = 1) -> Path:
        """The figure as a PNG file, ``metadata`` in its text chunks (Title, Description: for tools)."""
        info = PngInfo()
        for key, value in (metadata or {}).items():
            info.add_text(key, value, zip=False)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.render().save(path, format="PNG", pnginfo=info, dpi=(self.dpi, self.dpi),
                           compress_level=compress_level)
        return path

    # -- drawing -----------------------------------------------------------------------------

    def _pt(self, points: float) -> float:
        return points * self.dpi / 72.0

    def _plot_area(self, index: int, xticks: np.ndarray, yticks: np.ndarray) -> Image.Image:
        """Panel ``index``'s plotting area, SCALE times larger: grid, lines, events (what falls outside is cut)."""
        panel = self.panels[index]
        left, top, right, bottom = self.boxes()[index]
        area = Image.new("RGB", ((right - left) * SCALE, (bottom - top) * SCALE), "white")
        draw = ImageDraw.Draw(area)

        def local(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            px, py = self.to_pixels(index, t, y)
            return (px - left) * SCALE, (py - top) * SCALE

        grid = max(1, round(self._pt(0.8) * SCALE))
        gx, _ = local(xticks, np.zeros_like(xticks))
        _, gy = local(np.zeros_like(yticks), yticks)
        for x in gx:
            draw.line([(x, 0), (x, area.height)], fill=_GRID, width=grid)
        for y in gy:
            draw.line([(0, y), (area.width, y)], fill=_GRID, width=grid)
        for line in panel.lines:
            px, py = local(line.t, line.y)
            _polyline(draw, px, py, line.color, self._pt(line.width_pt) * SCALE, line.style)
        ex, _ = local(np.asarray(panel.events, dtype=float), np.zeros(len(panel.events)))
        # One marker a column (a log may hold any number of events: the drawing stays bounded).
        for x in np.unique(np.round(ex[np.isfinite(ex) & (ex >= -1) & (ex <= area.width + 1)])):
            _polyline(draw, np.array([x, x]), np.array([0.0, area.height]), _EVENT, self._pt(0.6) * SCALE, "dotted")
        return area

    def _frame(self, draw: ImageDraw.ImageDraw, image: Image.Image, index: int,
               box: tuple[int, int, int, int], xticks: np.ndarray, yticks: np.ndarray,
               *, last: bool) -> None:
        panel = self.panels[index]
        left, top, right, bottom = box
        tick, pad = self._pt(3.5), self._pt(3.5)
        f = font(self._pt(10))
        gx, _ = self.to_pixels(index, xticks, np.zeros_like(xticks))
        for x, label in zip(gx, tick_labels(xticks), strict=True):
            draw.line([(round(x), bottom), (round(x), bottom + tick)], fill=BLACK, width=1)
            if last:
                draw.text((round(x), bottom + tick + pad), label, fill=BLACK, font=f, anchor="ma")
        _, gy = self.to_pixels(index, np.zeros_like(yticks), yticks)
        widest = 0.0
        for y, label in zip(gy, tick_labels(yticks), strict=True):
            draw.line([(left - tick, round(y)), (left, round(y))], fill=BLACK, width=1)
            draw.text((left - tick - pad, round(y)), label, fill=BLACK, font=f, anchor="rm")
            widest = max(widest, f.getlength(label))
        draw.rectangle([left, top, right, bottom], outline=BLACK, width=1)
        if panel.ylabel:
            _vertical_text(image, _printable(panel.ylabel), f, right_x=left - tick - pad - widest - self._pt(4),
                           center_y=(top + bottom) / 2)
        if panel.corner_text:
            draw.text((left + 0.005 * (right - left), bottom - 0.02 * (bottom - top)), _printable(panel.corner_text),
                      fill=BLACK, font=font(self._pt(9)), anchor="ls")

    def _legend(self, draw: ImageDraw.ImageDraw, panel: Panel, box: tuple[int, int, int, int]) -> None:
        entries = [line for line in panel.lines if line.label]
        if not entries:
            return
        size = self._pt(8)
        f = font(size)
        row = _text_height(f)
        handle, handle_pad, border, spacing, outside = 2.0 * size, 0.8 * size, 0.4 * size, 0.5 * size, 0.5 * size
        room = box[2] - box[0] - 2 * outside - 2 * border - handle - handle_pad  # (the legend stays in its panel)
        labels = [_fitted(_printable(line.label or ""), f, room) for line in entries]
        width = 2 * border + handle + handle_pad + max(f.getlength(label) for label in labels)
        height = 2 * border + len(entries) * row + (len(entries) - 1) * spacing
        x1 = box[2] - outside
        x0 = x1 - width
        y0 = box[1] + outside if panel.legend_at == "upper right" else box[3] - outside - height
        draw.rounded_rectangle([x0, y0, x1, y0 + height], radius=0.2 * size, fill=(255, 255, 255, 204),
                               outline=(204, 204, 204), width=1)
        for k, (line, label) in enumerate(zip(entries, labels, strict=True)):
            cy = y0 + border + k * (row + spacing) + row / 2
            hx = np.array([x0 + border, x0 + border + handle])
            _polyline(draw, hx, np.array([cy, cy]), line.color, max(1.0, self._pt(line.width_pt)), line.style)
            draw.text((x0 + border + handle + handle_pad, cy), label, fill=BLACK, font=f, anchor="lm")


def data_limits(arrays: Sequence[np.ndarray], margin: float = 0.05) -> tuple[float, float]:
    """The axis range of these values: their finite extremes, widened by ``margin`` of the span each side.

    No finite value: (0, 1). One value: widened by 5 % of it (or ±0.05 about zero), as matplotlib
    does. Spans too large for a float are kept finite.
    """
    lo, hi = math.inf, -math.inf
    for a in arrays:
        a = np.asarray(a, dtype=float)
        finite = a[np.isfinite(a)]
        if finite.size:
            lo, hi = min(lo, float(finite.min())), max(hi, float(finite.max()))
    if lo > hi:
        return 0.0, 1.0
    if hi - lo <= 1e-12 * max(abs(lo), abs(hi), 1e-300):
        half = 0.05 * abs(lo) if abs(lo) > 1e-300 else 0.05  # (5 % of a denormal is no width)
        lo, hi = lo - half, hi + half
    pad = margin * (hi / 2 - lo / 2) * 2 if math.isfinite(hi - lo) else math.inf
    lo, hi = lo - pad, hi + pad
    big = np.finfo(float).max / 2  # (ticks and pixels are computed from these: keep their span finite)
    return max(lo, -big), min(hi, big)


def nice_ticks(lo: float, hi: float, intervals: int = 9) -> np.ndarray:
    """Ticks at round values inside [lo, hi]: a step of 1, 2, 2.5 or 5 × 10ᵏ, at most ``intervals`` + 1 ticks.

    The smallest such step that fits, as matplotlib's ``MaxNLocator`` picks them (so an axis from
    −180 to 3780 s is marked every 500 s).
    """
    if not (math.isfinite(lo) and math.isfinite(hi) and math.isfinite(hi - lo)) or hi <= lo:
        return np.array([], dtype=float)
    intervals = max(1, intervals)
    raw = (hi - lo) / intervals
    scale = 10.0 ** math.floor(math.log10(raw))
    for mantissa in (1.0, 2.0, 2.5, 5.0, 10.0, 20.0):
        step = mantissa * scale
        first, last = math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9)
        if last - first <= intervals:
            break
    ticks = np.arange(first, last + 1, dtype=float) * step
    ticks[np.abs(ticks) < step * 1e-9] = 0.0  # (no "−0")
    return ticks


def tick_labels(ticks: np.ndarray) -> list[str]:
    """Labels of evenly spaced ticks, all with the same number of decimals, the fewest that write them as they are.

    Minus signs are the typographic minus (as matplotlib draws them). Magnitudes from 10⁵ up and
    steps below 10⁻⁴ are written in powers of ten (``2.5e+07``).
    """
    if len(ticks) == 0:
        return []
    step = float(np.min(np.diff(ticks))) if len(ticks) > 1 else max(abs(float(ticks[0])), 1.0)
    biggest = float(np.max(np.abs(ticks)))
    if biggest >= 1e5 or step < 1e-4:
        for digits in range(1, 18):  # the fewest significant digits that write each tick as it is
            labels = [f"{v:.{digits}g}" for v in ticks]
            if all(abs(float(label) - v) <= step * 1e-3 for label, v in zip(labels, ticks, strict=True)):
                break
    else:
        decimals = 0
        while decimals < 6 and not np.allclose(np.round(ticks, decimals), ticks, rtol=0, atol=step * 1e-6):
            decimals += 1
        labels = [f"{v:.{decimals}f}" for v in ticks]
    return [label.replace("-", "\u2212") for label in labels]


@functools.lru_cache(maxsize=16)
def font(size_px: float) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    """DejaVu Sans (matplotlib's default font, from its own files) of ``size_px`` pixels to the em.

    Pillow's own font where matplotlib's files cannot be found.
    """
    path = _dejavu()
    if path is not None:
        return ImageFont.truetype(str(path), max(1, round(size_px)))
    return ImageFont.load_default(max(1, round(size_px)))


@functools.lru_cache(maxsize=1)
def _dejavu() -> Path | None:
    # (found without importing matplotlib: its import is what this module avoids)
    spec = importlib.util.find_spec("matplotlib")
    for root in (spec.submodule_search_locations or []) if spec is not None else []:
        path = Path(root) / "mpl-data" / "fonts" / "ttf" / "DejaVuSans.ttf"
        if path.is_file():
            return path
    return None


def _printable(text: str, limit: int = 200) -> str:
    """``text`` as drawn: characters that are not printable (controls, which the text layout
    refuses) shown as U+FFFD, and at most ``limit`` characters (a scenario name comes from the log)."""
    text = "".join(ch if ch.isprintable() else "\ufffd" for ch in text)
    return text if len(text) <= limit else text[:limit - 1] + "…"


def _fitted(text: str, f: ImageFont.FreeTypeFont | ImageFont.ImageFont, width: float) -> str:
    """``text``, shortened with "…" to at most ``width`` pixels (one character at the least)."""
    while len(text) > 1 and f.getlength(text) > width:
        text = text[:-2] + "…"
    return text


def _text_height(f: ImageFont.FreeTypeFont | ImageFont.ImageFont) -> float:
    _, top, _, bottom = f.getbbox("0.9 Ag")
    return float(bottom - top)


def _vertical_text(image: Image.Image, text: str, f: ImageFont.FreeTypeFont | ImageFont.ImageFont, *,
                   right_x: float, center_y: float) -> None:
    """``text`` read bottom to top, its right edge (its baseline side) at ``right_x``, centred on ``center_y``."""
    left, top, right, bottom = f.getbbox(text)
    mask = Image.new("L", (int(right - left) + 2, int(bottom - top) + 2), 0)
    ImageDraw.Draw(mask).text((1 - left, 1 - top), text, fill=255, font=f)
    mask = mask.rotate(90, expand=True)
    x, y = round(right_x - mask.width), round(center_y - mask.height / 2)
    image.paste(BLACK, (x, y, x + mask.width, y + mask.height), mask)


def _y_intervals(height_px: float, label_px: float) -> int:
    return max(1, min(_X_INTERVALS_MAX - 1, int(height_px / (2.0 * label_px))))


def _fraction(v: np.ndarray, lo: float, hi: float) -> np.ndarray:
    # (halved first: the span of two huge values overflows, their halves' does not)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return (v / 2 - lo / 2) / (hi / 2 - lo / 2)


def _polyline(draw: ImageDraw.ImageDraw, x: np.ndarray, y: np.ndarray, color: RGB, width: float,
              style: str) -> None:
    """A line through the points, broken where a point is not finite, dashed or dotted as ``style`` says."""
    ok = np.isfinite(x) & np.isfinite(y)
    # (far outside the picture, a point is as good as one a million pixels out: Pillow takes ints)
    x, y = np.clip(x, -_FAR, _FAR), np.clip(y, -_FAR, _FAR)
    # Runs of finite points: each is drawn as one polyline (a lone point as a dot).
    edges = np.flatnonzero(np.diff(np.concatenate([[False], ok, [False]]).astype(np.int8)))
    w = max(1, round(width))
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        xs, ys = x[start:stop], y[start:stop]
        if len(xs) == 1:
            draw.point((float(xs[0]), float(ys[0])), fill=color)
        elif style in _DASHES:
            on, off = (max(k * width, 1.0) for k in _DASHES[style])
            for dash in _dashes(xs, ys, on, off):
                draw.line(dash, fill=color, width=w)
        elif w <= 3:
            # Thin lines: five one-pixel lines, the centre one and its four neighbours (a round pen
            # three pixels across; so 1.5 pixels after the reduction, and a one-sample spike fully
            # coloured in some column). Pillow's wide lines are polygons, one per segment: 5-10×
            # slower for the thousands of steep segments of a noisy signal's envelope.
            for dx, dy in _PEN:
                draw.line(_flat(xs + dx, ys + dy), fill=color, width=1)
        else:
            draw.line(_flat(xs, ys), fill=color, width=w)


def _flat(x: np.ndarray, y: np.ndarray) -> list[float]:
    xy = np.empty(2 * len(x))
    xy[0::2], xy[1::2] = x, y
    return xy.tolist()


def _dashes(x: np.ndarray, y: np.ndarray, on: float, off: float) -> list[list[float]]:
    """The drawn pieces of a dashed polyline (flat x, y lists): ``on`` pixels drawn, then ``off`` not."""
    along = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    period = on + off
    starts = np.arange(0.0, along[-1], period) if along[-1] > 0 else np.zeros(1)
    ends = np.minimum(starts + on, along[-1])
    # Each dash: its interpolated ends and the vertices between them.
    sx, sy = np.interp(starts, along, x), np.interp(starts, along, y)
    ex, ey = np.interp(ends, along, x), np.interp(ends, along, y)
    first = np.searchsorted(along, starts, side="right")
    last = np.searchsorted(along, ends, side="left")
    vertices = _flat(x, y)
    pieces = []
    for k in range(len(starts)):
        pieces.append([float(sx[k]), float(sy[k]), *vertices[2 * first[k]:2 * last[k]], float(ex[k]), float(ey[k])])
    return pieces
