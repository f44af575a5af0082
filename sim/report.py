"""PNG reports in the style of the paper's Fig. 7 (depth vs reference) and Fig. 8 (depth, thrust, θ̂ σ̂).

Fig. 8 is the figure of one run (``rov-sim run``, ``rov-sim report``), Fig. 7 the comparison of
the three controllers (``rov-sim compare``). Both are drawn by :mod:`sim.chart` (Pillow) from each
line's :func:`envelope`: about 0.2 s whatever the run's length, where matplotlib's import and
first draw alone cost more than reading an hour of log (docs/logs.md, "The report's figure").
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sim import chart

if TYPE_CHECKING:
    from sim.runner import RunResult

_COLORS = {"pid": chart.GREEN, "l1": chart.BLUE, "extended": chart.RED}
_LABELS = {"pid": "PID", "l1": "ℒ₁", "extended": "extended ℒ₁ (+PID)"}

#: Resolution of the PNG files (pixels per inch) and size of the Fig. 8 figure (pixels): 10 × 9 in.
DPI = 110
FIG8_SIZE_PX = (1100, 990)
_FIG8_MARGINS = chart.Margins(left=0.075, right=0.985, top=0.965, bottom=0.06, hspace=0.16)
_FIG7_MARGINS = chart.Margins(left=0.075, right=0.985, top=0.955, bottom=0.075, hspace=0.12)
#: Pixel columns of a Fig. 8 plotting area (about 1000).
PLOT_COLUMNS = round(FIG8_SIZE_PX[0] * (_FIG8_MARGINS.right - _FIG8_MARGINS.left))
#: Buckets per line for :func:`envelope`: two per pixel column.
BUCKETS = 2 * PLOT_COLUMNS

#: The Fig. 8 lines: (panel, trace field, label, colour, width in points, style). The controller's
#: line takes its colour and label from the controller.
_FIG8_LINES: tuple[tuple[int, str, str, chart.RGB, float, chart.Style], ...] = (
    (0, "ref", "desired trajectory", chart.BLACK, 1.2, "dashed"),
    (0, "depth", "{controller} (true depth)", chart.BLACK, 1.2, "solid"),
    (1, "thrust1", "thruster 1", chart.BLUE, 0.8, "solid"),
    (1, "thrust2", "thruster 2", chart.ORANGE, 0.8, "dashed"),
    (2, "theta_hat", "θ̂ (N per unit ‖η‖∞)", chart.BLUE, 0.8, "solid"),
    (2, "sigma_hat", "σ̂ (N)", chart.ORANGE, 0.8, "solid"),
)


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
    y = np.ascontiguousarray(y, dtype=np.float64)  # (a column of the log's records is strided: 10× slower)
    n = len(y)
    if n <= 2 * buckets:
        return t, y
    per = -(-n // buckets)  # ceil: at most `buckets` buckets
    finite = np.isfinite(y)
    if finite.all():  # (the usual case: no copies)
        lows = highs = y
    else:
        lows, highs = np.where(finite, y, np.inf), np.where(finite, y, -np.inf)
    # The buckets: `per` samples each, the last one padded (its padding is never picked).
    pad = (-n) % per
    if pad:
        lows, highs = np.concatenate([lows, np.full(pad, np.inf)]), np.concatenate([highs, np.full(pad, -np.inf)])
    starts = np.arange(0, n + pad, per)
    low_at = starts + np.argmin(lows.reshape(-1, per), axis=1)
    high_at = starts + np.argmax(highs.reshape(-1, per), axis=1)
    # Each bucket's two samples in time order (once if the same): in order across buckets too,
    # as the buckets follow each other; no sort needed.
    pairs = np.stack([np.minimum(low_at, high_at), np.maximum(low_at, high_at)], axis=1).ravel()
    keep = np.ones(len(pairs), dtype=bool)
    keep[1::2] = pairs[1::2] != pairs[0::2]
    idx = pairs[keep]
    idx = np.concatenate([[0] if idx[0] != 0 else [], idx, [n - 1] if idx[-1] != n - 1 else []]).astype(np.intp)
    return t[idx], y[idx]


@dataclass
class Curves:
    """The lines of a Fig. 8 figure, each thinned by :func:`envelope` (a few thousand points).

    ``lines`` maps a trace field (``ref``, ``depth``, ``thrust1``, ``thrust2``, ``theta_hat``,
    ``sigma_hat``) to its times and values.
    """

    lines: dict[str, tuple[np.ndarray, np.ndarray]]

    @classmethod
    def of(cls, trace: Any) -> Curves:
        """The curves of a :class:`sim.runner.Trace` (or anything with the same fields)."""
        t = np.asarray(trace.t, dtype=np.float64)
        return cls({name: envelope(t, getattr(trace, name)) for _, name, *_ in _FIG8_LINES})


def fig8_title(name: str, controller: str, metrics: Mapping[str, Any]) -> str:
    """Panel (a)'s title: the run, its controller and its metrics."""
    m, nan = metrics, float("nan")
    return (f"{name}: {_LABELS[controller]} — settling {m.get('settling_time_s', nan):.1f} s, "
            f"rms error on ramps {m.get('rms_error_ramps_m', nan) * 100:.2f} cm, lag {m.get('lag_s', nan):.2f} s")


def thrust_title(metrics: Mapping[str, Any]) -> str:
    """Panel (b)'s title."""
    return f"holding thrust {metrics.get('holding_thrust_n', float('nan')):.2f} N total"


def fig8(curves: Curves, controller: str, events: Sequence[tuple[float, str]], name: str,
         metrics: Mapping[str, Any]) -> chart.Chart:
    """Fig. 8 layout: (a) depth and reference, (b) force of each thruster, (c) θ̂ and σ̂; titles with the metrics."""
    lines: list[list[chart.Line]] = [[], [], []]
    for panel, field_name, label, color, width, style in _FIG8_LINES:
        t, y = curves.lines[field_name]
        if field_name == "depth":
            color = _COLORS.get(controller, chart.BLACK)
        lines[panel].append(chart.Line(t, y, color, width, style,
                                       label.format(controller=_LABELS.get(controller, controller))))
    times = [t for t, _ in events]
    return chart.Chart(
        panels=[
            chart.Panel(lines[0], "depth z (m)", inverted=True, corner_text="(a) depth", legend_at="lower right",
                        title=fig8_title(name, controller, metrics), title_pt=10.0, events=times),
            chart.Panel(lines[1], "force (N)", corner_text="(b) thrust, positive down",
                        title=thrust_title(metrics), title_pt=9.0, events=times),
            chart.Panel(lines[2], "estimate", corner_text="(c) adaptive parameters", events=times),
        ],
        xlabel="time (s)", size_px=FIG8_SIZE_PX, dpi=DPI, margins=_FIG8_MARGINS)


def fig8_png(trace: Any, controller: str, events: Sequence[tuple[float, str]], name: str,
             metrics: Mapping[str, Any], path: Path) -> Path:
    """The Fig. 8 figure of a run's trace (a :class:`sim.runner.Trace`, or the same fields) as a PNG file.

    The lines are drawn from their :func:`envelope` (an hour at 100 Hz is 360 000 points for a
    thousand pixel columns); the metrics in the titles are computed on every tick. The PNG's text
    chunks hold the titles (Title, Description), for tools.
    """
    figure = fig8(Curves.of(trace), controller, events, name, metrics)
    return figure.save(path, {"Title": figure.panels[0].title, "Description": figure.panels[1].title})


def run_report(result: RunResult, path: Path) -> Path:
    """The Fig. 8 figure of a simulated run as a PNG file (:func:`fig8_png`)."""
    if result.trace is None:
        raise ValueError("the run kept no trace (record=False)")
    return fig8_png(result.trace, result.controller, result.events, result.scenario.name, result.metrics, path)


def compare_report(results: Sequence[RunResult], path: Path) -> Path:
    """Fig. 7 layout: every controller's depth over the desired trajectory (a), and its error (b)."""
    first = results[0]
    if first.trace is None:
        raise ValueError("the run kept no trace (record=False)")
    t = np.asarray(first.trace.t, dtype=np.float64)
    depths = [chart.Line(*envelope(t, first.trace.ref), chart.BLACK, 1.2, "dashed", "desired trajectory")]
    errors = []
    for res in results:
        tr = res.trace
        if tr is None:
            raise ValueError("the run kept no trace (record=False)")
        m = res.metrics
        label = (f"{_LABELS[res.controller]}: settling {m['settling_time_s']:.1f} s, "
                 f"ramps rms {m['rms_error_ramps_m'] * 100:.2f} cm, lag {m['lag_s']:.2f} s")
        tt = np.asarray(tr.t, dtype=np.float64)
        depths.append(chart.Line(*envelope(tt, tr.depth), _COLORS[res.controller], 1.1, "solid", label))
        errors.append(chart.Line(*envelope(tt, (np.asarray(tr.depth) - np.asarray(tr.ref)) * 100.0),
                                 _COLORS[res.controller], 0.9))
    times = [te for te, _ in first.events]
    figure = chart.Chart(
        panels=[chart.Panel(depths, "depth z (m)", inverted=True, legend_at="lower right", height=2.0,
                            title=f"{first.scenario.name}: true depth of each controller and the desired trajectory",
                            events=times),
                chart.Panel(errors, "error z − r (cm)", events=times)],
        xlabel="time (s)", size_px=(1100, 825), dpi=DPI, margins=_FIG7_MARGINS)
    return figure.save(path, {"Title": figure.panels[0].title})
