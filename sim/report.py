"""PNG reports in the style of the paper's Fig. 7 (depth vs reference) and Fig. 8 (depth, thrust, θ̂ σ̂).

matplotlib (a :class:`~matplotlib.figure.Figure` on an Agg canvas, no pyplot: no display, no
global figure list) is imported on first use, not with this module, so :func:`envelope` and
:class:`Curves` cost a tool nothing until it draws. ``rov-sim report`` draws in a background
process that imports matplotlib while the log is read (:mod:`sim.report_worker`); the Fig. 8
figure is therefore built in steps (:class:`Fig8`): the axes and their labels need no data, the
curves need the trace, the titles need the metrics.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from sim.runner import RunResult

_COLORS = {"pid": "tab:green", "l1": "tab:blue", "extended": "tab:red"}
_LABELS = {"pid": "PID", "l1": r"$\mathcal{L}_1$", "extended": r"extended $\mathcal{L}_1$ (+PID)"}

#: Resolution of the PNG files (pixels per inch) and size of the Fig. 8 figure (inches): 1100 × 990 px.
DPI = 110
FIG8_SIZE = (10.0, 9.0)
#: Fixed margins of the Fig. 8 figure (fractions of the figure). tight_layout would draw the
#: whole figure once more to measure it (+0.85 s for an hour's report).
_FIG8_MARGINS = {"left": 0.075, "right": 0.985, "top": 0.965, "bottom": 0.06, "hspace": 0.16}
#: Pixel columns of a Fig. 8 plotting area (about 1000).
PLOT_COLUMNS = round(FIG8_SIZE[0] * DPI * (_FIG8_MARGINS["right"] - _FIG8_MARGINS["left"]))
#: Buckets per line for :func:`envelope`: two per pixel column.
BUCKETS = 2 * PLOT_COLUMNS
#: PNG compression (zlib level, 0-9). Level 1 writes the 1100 × 990 figure in half the time of
#: PIL's default 6 for a file about 10 % larger; the pixels are the same.
PNG_COMPRESS_LEVEL = 1

#: The Fig. 8 lines: (panel, trace field, label, style). Labels of the controller's line are
#: completed by :meth:`Fig8.curves`.
_FIG8_LINES = (
    (0, "ref", "desired trajectory", {"color": "k", "ls": "--", "lw": 1.2}),
    (0, "depth", "{controller} (true depth)", {"lw": 1.2}),
    (1, "thrust1", "thruster 1", {"lw": 0.8}),
    (1, "thrust2", "thruster 2", {"lw": 0.8, "ls": "--"}),
    (2, "theta_hat", r"$\hat\theta$ (N per unit $\|\eta\|_\infty$)", {"lw": 0.8}),
    (2, "sigma_hat", r"$\hat\sigma$ (N)", {"lw": 0.8}),
)
_LEGEND_AT = ("lower right", "upper right", "upper right")
#: Major ticks an axis of the figure draws at most (matplotlib's default locator: about 10).
_TICKS = 10


def envelope(t: np.ndarray, y: np.ndarray, buckets: int = BUCKETS) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` thinned for drawing to the minimum and maximum of ``buckets`` runs of samples.

    Each bucket of consecutive samples keeps its lowest and highest sample, in time order, and
    the first and last samples of the series are kept: with two buckets per pixel column, a
    line drawn from the result covers in every column the same vertical span as the full series,
    so a spike of one tick in an hour of log is drawn at its full height. A bucket without a
    finite sample keeps one NaN, so a gap stays a gap. Series of at most ``2 * buckets`` samples
    are returned as they are.
    """
    t = np.asarray(t)
    y = np.asarray(y, dtype=np.float64)
    n = len(y)
    if n <= 2 * buckets:
        return t, y
    per = -(-n // buckets)  # ceil: at most `buckets` buckets
    full = (n // per) * per
    finite = np.isfinite(y)
    if finite.all():  # (the usual case: no copies)
        lows = highs = y
    else:
        lows, highs = np.where(finite, y, np.inf), np.where(finite, y, -np.inf)
    starts = np.arange(0, full, per)
    parts = [np.array([0, n - 1])]
    for source, pick in ((lows, np.argmin), (highs, np.argmax)):
        parts.append(starts + pick(source[:full].reshape(-1, per), axis=1))
        if full < n:
            parts.append(np.array([full + int(pick(source[full:]))]))
    idx = np.unique(np.concatenate(parts))
    return t[idx], y[idx]


@dataclass
class Curves:
    """The lines of a Fig. 8 figure, each thinned by :func:`envelope` (a few thousand points).

    ``lines`` maps a trace field (``ref``, ``depth``, ``thrust1``, ``thrust2``, ``theta_hat``,
    ``sigma_hat``) to its times and values. Small and picklable: it is what the drawing process
    receives instead of the whole trace.
    """

    lines: dict[str, tuple[np.ndarray, np.ndarray]]

    @classmethod
    def of(cls, trace: Any) -> Curves:
        """The curves of a :class:`sim.runner.Trace` (or anything with the same fields)."""
        t = np.asarray(trace.t, dtype=np.float64)
        return cls({name: envelope(t, getattr(trace, name)) for _, name, _, _ in _FIG8_LINES})


def _mpl() -> tuple[type[Figure], Any]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    return Figure, FigureCanvasAgg


def _new_figure(figsize: tuple[float, float]) -> Figure:
    figure_cls, canvas_cls = _mpl()
    fig = figure_cls(figsize=figsize, dpi=DPI)
    canvas_cls(fig)
    return fig


def _depth_axis(ax: Axes) -> None:
    ax.invert_yaxis()  # depth is positive down: deeper is lower on the page
    ax.set_ylabel("depth z (m)")
    ax.grid(True, alpha=0.3)


def _mark_events(ax: Axes, events: Sequence[tuple[float, str]]) -> None:
    for t, _label in events:
        ax.axvline(t, color="0.6", lw=0.6, ls=":")


def fig8_title(name: str, controller: str, metrics: Mapping[str, Any]) -> str:
    """Panel (a)'s title: the run, its controller and its metrics."""
    m, nan = metrics, float("nan")
    return (f"{name}: {_LABELS[controller]} — settling {m.get('settling_time_s', nan):.1f} s, "
            f"rms error on ramps {m.get('rms_error_ramps_m', nan) * 100:.2f} cm, lag {m.get('lag_s', nan):.2f} s")


def thrust_title(metrics: Mapping[str, Any]) -> str:
    """Panel (b)'s title."""
    return f"holding thrust {metrics.get('holding_thrust_n', float('nan')):.2f} N total"


class Fig8:
    """Fig. 8 layout: (a) depth and reference, (b) force of each thruster, (c) θ̂ and σ̂.

    Built in three steps so that the first can run before the data exists: ``Fig8()`` (axes,
    labels, grid), :meth:`curves` (the lines, the disturbance times, the legends), :meth:`titles`
    (the metrics); then :meth:`save`.
    """

    def __init__(self) -> None:
        self._metadata: dict[str, str] = {}
        self.figure = fig = _new_figure(FIG8_SIZE)
        self._canvas = cast("FigureCanvasAgg", fig.canvas)
        a, b, c = self.axes = fig.subplots(3, 1, sharex=True)
        _depth_axis(a)
        for ax in (a, b):  # depths and forces read as they are ("10.001", not "0.001" and "+1e1" above)
            ax.ticklabel_format(axis="y", useOffset=False)
        a.text(0.005, 0.02, "(a) depth", transform=a.transAxes, fontsize=9)
        b.set_ylabel("force (N)")
        b.grid(True, alpha=0.3)
        b.text(0.005, 0.02, "(b) thrust, positive down", transform=b.transAxes, fontsize=9)
        c.set_ylabel("estimate")
        c.set_xlabel("time (s)")
        c.grid(True, alpha=0.3)
        c.text(0.005, 0.02, "(c) adaptive parameters", transform=c.transAxes, fontsize=9)
        fig.subplots_adjust(**_FIG8_MARGINS)
        for ax in self.axes:  # created now rather than by the first draw, which waits for the data
            ax.xaxis.get_major_ticks(_TICKS)
            ax.yaxis.get_major_ticks(_TICKS)
        #: The panels the canvas holds as the figure is now (titles drawn onto it included).
        self._drawn: frozenset[int] = frozenset()

    def curves(self, curves: Curves, controller: str, events: Sequence[tuple[float, str]]) -> None:
        for panel, name, label, style in _FIG8_LINES:
            t, y = curves.lines[name]
            if name == "depth":
                style = {**style, "color": _COLORS.get(controller, "k")}
            self.axes[panel].plot(t, y, label=label.format(controller=_LABELS[controller]), **style)
        for ax, loc in zip(self.axes, _LEGEND_AT, strict=True):
            _mark_events(ax, events)
            ax.legend(loc=loc, fontsize=8)
        self._drawn = frozenset()

    def titles(self, name: str, controller: str, metrics: Mapping[str, Any]) -> None:
        """The titles of panels (a) and (b). On a figure drawn already they are drawn onto it.

        Their place is fixed (``y=1.0``: where matplotlib would put them, as nothing is drawn
        above a panel), which spares a draw the measure of every panel's decorations, and lets
        them be drawn last: they hold the metrics, computed while the rest is drawn. Drawn last
        is the same pixels as drawn in turn, since nothing else is drawn where they go; that is
        checked, and the figure drawn again if not so.
        """
        self._metadata = {"Title": fig8_title(name, controller, metrics), "Description": thrust_title(metrics)}
        texts = (self.axes[0].set_title(self._metadata["Title"], fontsize=10, y=1.0),
                 self.axes[1].set_title(self._metadata["Description"], fontsize=9, y=1.0))
        if not {0, 1} <= self._drawn:
            return
        renderer = self._canvas.get_renderer()
        pixels = self.pixels()
        if all(_blank(pixels, text.get_window_extent(renderer)) for text in texts):
            for text in texts:
                self.figure.draw_artist(text)
        else:  # (something drawn where a title goes: only a whole draw gives its order)
            self._drawn = frozenset()

    def draw(self, panels: Collection[int] | None = None) -> None:
        """Render the figure on its canvas; ``panels``: only those (indices of :attr:`axes`), the others left blank.

        Two processes may each draw some panels of the same figure, then :meth:`join` the halves.
        """
        hidden = [ax for i, ax in enumerate(self.axes) if panels is not None and i not in panels]
        for ax in hidden:
            ax.set_visible(False)
        try:
            self._canvas.draw()
            if self._offset_above():  # (known once the ticks are formatted, by a draw)
                self._canvas.draw()
        finally:
            for ax in hidden:
                ax.set_visible(True)
        self._drawn = frozenset(i for i, ax in enumerate(self.axes) if ax not in hidden)

    def _offset_above(self) -> bool:
        """After a draw: whether (a) or (b) shows a y offset text (``1e−7``) where its title's fixed place is.

        Then that title is placed by matplotlib again (over the offset text), which a fixed place
        cannot do: True when that was needed, and the figure must be drawn again.
        """
        moved = False
        for ax in self.axes[:2]:
            offset = ax.yaxis.get_offset_text()
            if ax.get_visible() and offset.get_visible() and offset.get_text() and ax.get_title() \
                    and getattr(ax, "_autotitlepos", True) is False:
                ax._autotitlepos = True  # (matplotlib's own placement)
                moved = True
        return moved

    def pixels(self) -> np.ndarray:
        """The canvas as drawn: rows × columns × RGBA, top row first (a view: :meth:`join` writes it)."""
        return np.asarray(self._canvas.buffer_rgba())

    def join_row(self) -> int:
        """The row of pixels halfway between panels (b) and (c), where nothing is drawn: (a)-(b) above, (c) below."""
        above, below = self.axes[1].get_position().y0, self.axes[2].get_position().y1
        return round(self.figure.bbox.height * (1.0 - (above + below) / 2.0))

    def lower_part(self) -> np.ndarray | None:
        """After ``draw(panels=[2])``: the rows from :meth:`join_row` down, or None if (c) drew above them."""
        pixels, row = self.pixels(), self.join_row()
        return pixels[row:].copy() if _is_background(pixels[:row]) else None

    def join(self, lower: np.ndarray | None) -> bool:
        """After ``draw(panels=[0, 1])``: the whole figure, with :meth:`lower_part` drawn by another process.

        The same pixels as one draw of the whole figure, when (a) and (b) drew nothing below the
        row and (c) nothing above it (checked, here and in :meth:`lower_part`): the panels'
        drawings do not overlap, so their order does not matter. False (nothing changed) otherwise.
        """
        pixels, row = self.pixels(), self.join_row()
        if (self._drawn != {0, 1} or lower is None or lower.shape != pixels[row:].shape
                or not _is_background(pixels[row:])):
            return False
        pixels[row:] = lower
        self._drawn |= {2}
        return True

    def save(self, path: Path) -> Path:
        """The PNG file; its text chunks hold the titles drawn (Title, Description), for tools.

        What :meth:`draw` left on the canvas is written as it is (``savefig`` would draw it again).
        """
        if self._drawn != {0, 1, 2}:
            self.draw()
        return _write_png(self._canvas, path, self._metadata)


def _is_background(pixels: np.ndarray) -> bool:
    """Whether these pixels are all the figure's background (opaque white: nothing drawn there)."""
    return bool((pixels == 255).all())


def _blank(pixels: np.ndarray, box: Any, margin: int = 2) -> bool:
    """Whether nothing is drawn in ``box`` (display coordinates, origin bottom left), ``margin`` pixels around."""
    height, width = pixels.shape[:2]
    top, bottom = max(0, int(height - box.y1) - margin), min(height, int(np.ceil(height - box.y0)) + margin)
    left, right = max(0, int(box.x0) - margin), min(width, int(np.ceil(box.x1)) + margin)
    return _is_background(pixels[top:bottom, left:right])


def _save(fig: Figure, path: Path) -> Path:
    canvas = cast("FigureCanvasAgg", fig.canvas)
    canvas.draw()
    return _write_png(canvas, path, {})


def _write_png(canvas: FigureCanvasAgg, path: Path, metadata: Mapping[str, str]) -> Path:
    """The canvas as drawn, as a PNG file: what ``savefig`` writes after its own draw (``print_png``)."""
    from matplotlib.image import imsave

    path.parent.mkdir(parents=True, exist_ok=True)
    imsave(path, canvas.buffer_rgba(), format="png", origin="upper", dpi=DPI, metadata=dict(metadata),
           pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
    return path


def run_report(result: RunResult, path: Path) -> Path:
    """The Fig. 8 figure of a run as a PNG file.

    The lines are drawn from their :func:`envelope` (an hour at 100 Hz is 360 000 points for a
    thousand pixel columns); the metrics in the titles are computed on every tick.
    """
    if result.trace is None:
        raise ValueError("the run kept no trace (record=False)")
    fig = Fig8()
    fig.curves(Curves.of(result.trace), result.controller, result.events)
    fig.titles(result.scenario.name, result.controller, result.metrics)
    return fig.save(path)


def warm_up() -> None:
    """Import matplotlib and pay its first-use costs (fonts, the mathtext parser) on a scratch figure.

    What :mod:`sim.report_worker` does while the log is still being read. The texts drawn are the
    legends' labels, so that every font they use is loaded. (matplotlib caches text layouts per
    renderer, so a figure of its own keeps none of them; drawing the empty Fig. 8 instead costs a
    whole draw, 0.45 s, to save 0.08 s of the final one: measured, not kept.)
    """
    fig = _new_figure((2.0, 1.0))
    labels = {label.format(controller=_LABELS[c]) for c in _LABELS for _, _, label, _ in _FIG8_LINES}
    for i, text in enumerate(sorted(labels)):
        fig.text(0.01, i / len(labels), text, fontsize=8)
    fig.canvas.draw()


def compare_report(results: Sequence[RunResult], path: Path) -> Path:
    """Fig. 7 layout: every controller's depth over the desired trajectory, and the errors."""
    fig = _new_figure((10, 7.5))
    a, b = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    first = results[0]
    assert first.trace is not None
    a.plot(first.trace.t, first.trace.ref, "k--", lw=1.2, label="desired trajectory")
    for res in results:
        tr = res.trace
        assert tr is not None
        m = res.metrics
        label = (f"{_LABELS[res.controller]}: settling {m['settling_time_s']:.1f} s, "
                 f"ramps rms {m['rms_error_ramps_m'] * 100:.2f} cm, lag {m['lag_s']:.2f} s")
        a.plot(tr.t, tr.depth, color=_COLORS[res.controller], lw=1.1, label=label)
        b.plot(tr.t, (tr.depth - tr.ref) * 100.0, color=_COLORS[res.controller], lw=0.9)
    _depth_axis(a)
    _mark_events(a, first.events)
    a.legend(loc="lower right", fontsize=8)
    a.set_title(f"{first.scenario.name}: true depth of each controller and the desired trajectory", fontsize=10)
    b.set_ylabel("error z − r (cm)")
    b.set_xlabel("time (s)")
    b.grid(True, alpha=0.3)
    _mark_events(b, first.events)
    fig.tight_layout()
    return _save(fig, path)
