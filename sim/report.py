"""PNG reports in the style of the paper's Fig. 7 (depth vs reference) and Fig. 8 (depth, thrust, θ̂ σ̂).

matplotlib with the Agg back end only (no display needed); imported lazily by the CLI.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # (after choosing the back end)
import numpy as np

from sim.runner import RunResult

_COLORS = {"pid": "tab:green", "l1": "tab:blue", "extended": "tab:red"}
_LABELS = {"pid": "PID", "l1": r"$\mathcal{L}_1$", "extended": r"extended $\mathcal{L}_1$ (+PID)"}


def _depth_axis(ax: plt.Axes) -> None:
    ax.invert_yaxis()  # depth is positive down: deeper is lower on the page
    ax.set_ylabel("depth z (m)")
    ax.grid(True, alpha=0.3)


def _mark_events(ax: plt.Axes, result: RunResult) -> None:
    for t, _label in result.events:
        ax.axvline(t, color="0.6", lw=0.6, ls=":")


#: Points per line beyond which a plot is thinned (the figure is about 1100 pixels wide).
MAX_POINTS = 20_000


def envelope(t: np.ndarray, *ys: np.ndarray, max_points: int = MAX_POINTS) -> tuple[np.ndarray, ...]:
    """``t`` and ``ys`` thinned to about ``max_points`` for drawing, keeping each bucket's extremes.

    Per bucket of consecutive samples, the first sample and the minimum and maximum of every
    series are kept (in time order), so a spike of one tick in an hour of log is still drawn.
    Short series are returned as they are.
    """
    n = len(t)
    if n <= max_points:
        return (t, *ys)
    per = max(1, (3 * len(ys) * n) // max_points)
    starts = np.arange(0, n, per)
    keep = [starts]
    for y in ys:
        yy = np.where(np.isfinite(y), y, np.nan)
        pad = (-n) % per
        block = np.concatenate([yy, np.full(pad, np.nan)]).reshape(-1, per)
        valid = ~np.isnan(block).all(axis=1)
        lo = np.zeros(block.shape[0], dtype=np.int64)
        hi = np.zeros(block.shape[0], dtype=np.int64)
        lo[valid] = np.nanargmin(block[valid], axis=1)
        hi[valid] = np.nanargmax(block[valid], axis=1)
        keep += [starts + lo, starts + hi]
    idx = np.unique(np.clip(np.concatenate(keep), 0, n - 1))
    return (t[idx], *(y[idx] for y in ys))


def run_report(result: RunResult, path: Path) -> Path:
    """Fig. 8 layout: (a) depth and reference, (b) force of each thruster, (c) θ̂ and σ̂.

    Runs longer than :data:`MAX_POINTS` ticks are drawn from their :func:`envelope` (an hour at
    100 Hz is 360 000 points for a thousand pixels); the metrics are computed on every tick.
    """
    tr = result.trace
    if tr is None:
        raise ValueError("the run kept no trace (record=False)")
    tr = _thinned(tr)
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    a, b, c = axes
    color = _COLORS.get(result.controller, "k")
    a.plot(tr.t, tr.ref, "k--", lw=1.2, label="desired trajectory")
    a.plot(tr.t, tr.depth, color=color, lw=1.2, label=f"{_LABELS[result.controller]} (true depth)")
    _depth_axis(a)
    _mark_events(a, result)
    m = result.metrics
    settle = m.get("settling_time_s", float("nan"))
    a.set_title(f"{result.scenario.name}: {_LABELS[result.controller]} — settling {settle:.1f} s, "
                f"rms error on ramps {m.get('rms_error_ramps_m', float('nan')) * 100:.2f} cm, "
                f"lag {m.get('lag_s', float('nan')):.2f} s", fontsize=10)
    a.legend(loc="lower right", fontsize=8)
    a.text(0.005, 0.02, "(a) depth", transform=a.transAxes, fontsize=9)

    b.plot(tr.t, tr.thrust1, lw=0.8, label="thruster 1")
    b.plot(tr.t, tr.thrust2, lw=0.8, ls="--", label="thruster 2")
    b.set_ylabel("force (N)")
    b.grid(True, alpha=0.3)
    _mark_events(b, result)
    b.legend(loc="upper right", fontsize=8)
    b.set_title(f"holding thrust {m.get('holding_thrust_n', float('nan')):.2f} N total", fontsize=9)
    b.text(0.005, 0.02, "(b) thrust, positive down", transform=b.transAxes, fontsize=9)

    c.plot(tr.t, tr.theta_hat, lw=0.8, label=r"$\hat\theta$ (N per unit $\|\eta\|_\infty$)")
    c.plot(tr.t, tr.sigma_hat, lw=0.8, label=r"$\hat\sigma$ (N)")
    c.set_ylabel("estimate")
    c.set_xlabel("time (s)")
    c.grid(True, alpha=0.3)
    _mark_events(c, result)
    c.legend(loc="upper right", fontsize=8)
    c.text(0.005, 0.02, "(c) adaptive parameters", transform=c.transAxes, fontsize=9)
    # Fixed margins: tight_layout draws the whole figure once more to measure it (+0.85 s for an hour).
    fig.subplots_adjust(left=0.075, right=0.985, top=0.965, bottom=0.06, hspace=0.16)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _thinned(tr: Any) -> Any:
    if len(tr.t) <= MAX_POINTS:
        return tr
    t, ref, depth, th1, th2, theta, sigma = envelope(tr.t, tr.ref, tr.depth, tr.thrust1, tr.thrust2, tr.theta_hat,
                                                     tr.sigma_hat)
    return SimpleNamespace(t=t, ref=ref, depth=depth, thrust1=th1, thrust2=th2, theta_hat=theta, sigma_hat=sigma)


def compare_report(results: Sequence[RunResult], path: Path) -> Path:
    """Fig. 7 layout: every controller's depth over the desired trajectory, and the errors."""
    fig, (a, b) = plt.subplots(2, 1, figsize=(10, 7.5), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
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
    _mark_events(a, first)
    a.legend(loc="lower right", fontsize=8)
    a.set_title(f"{first.scenario.name}: true depth of each controller and the desired trajectory", fontsize=10)
    b.set_ylabel("error z − r (cm)")
    b.set_xlabel("time (s)")
    b.grid(True, alpha=0.3)
    _mark_events(b, first)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
