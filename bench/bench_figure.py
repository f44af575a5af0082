"""What the report's figure costs: Fig. 8 drawn by ``sim.chart`` (Pillow) against the same figure by matplotlib.

    python bench/bench_figure.py [--log LOG.mcap] [--repeat N]

The curves of a run (default: the one-hour log that ``bench/bench_logs.py`` generates, else
``rov-sim run step``) are thinned as the report thins them and saved; then, in fresh processes
(a command pays the imports, as ``rov-sim report`` does), interleaved rounds of:

- ``chart``: ``sim.report.fig8`` and its PNG, the report's own figure (as ``fig8_png`` draws it);
- ``matplotlib``: the same three panels, lines, legends, labels and titles with matplotlib
  (``Figure`` on an Agg canvas, no pyplot, ``savefig`` at the same size and zlib level 1);
- ``python``: a process that imports numpy and reads the curves, the part both share.

Prints the best of each and the ratio, and where each one's time goes (import, draw, PNG; the
PNG written from the canvas as drawn, as ``savefig`` writes it after its own draw).
The machine is shared: compare the figures of one run.
"""

from __future__ import annotations

import argparse
import os
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
ENV.pop("PYTHONDONTWRITEBYTECODE", None)  # (timed as a user's Python runs: with its bytecode cache)

_COMMON = """
import pickle, sys, time
t0 = time.perf_counter()
import numpy as np
lines, controller, events, name, metrics = pickle.load(open(sys.argv[1], "rb"))  # (plain data: no import)
"""

CHILDREN = {
    "python": _COMMON + "print(0.0, 0.0, 0.0)\n",
    "chart": _COMMON + """
t1 = time.perf_counter()
from pathlib import Path
from sim import report
t2 = time.perf_counter()
figure = report.fig8(report.Curves(lines), controller, events, name, metrics)
image = figure.render()
t3 = time.perf_counter()
image.save(sys.argv[2], format="PNG", compress_level=1)  # (as Chart.save writes it)
t4 = time.perf_counter()
print(t2 - t1, t3 - t2, t4 - t3)
""",
    "matplotlib": _COMMON + """
t1 = time.perf_counter()
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
t2 = time.perf_counter()
fig = Figure(figsize=(10, 9), dpi=110)
FigureCanvasAgg(fig)
axes = fig.subplots(3, 1, sharex=True)
fig.subplots_adjust(left=0.075, right=0.985, top=0.965, bottom=0.06, hspace=0.16)
style = {"ref": ("k", "--", 1.2), "depth": ("tab:red", "-", 1.2), "thrust1": ("tab:blue", "-", 0.8),
         "thrust2": ("tab:orange", "--", 0.8), "theta_hat": ("tab:blue", "-", 0.8),
         "sigma_hat": ("tab:orange", "-", 0.8)}
panel = {"ref": 0, "depth": 0, "thrust1": 1, "thrust2": 1, "theta_hat": 2, "sigma_hat": 2}
for key, (t, y) in lines.items():
    color, ls, lw = style[key]
    axes[panel[key]].plot(t, y, color=color, ls=ls, lw=lw, label=key)
axes[0].invert_yaxis()
for ax, label in zip(axes, ("depth z (m)", "force (N)", "estimate")):
    ax.set_ylabel(label)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    for te, _ in events:
        ax.axvline(te, color="0.6", lw=0.6, ls=":")
axes[0].set_title(f"{name}: settling {metrics.get('settling_time_s', 0):.1f} s", fontsize=10)
axes[1].set_title("holding thrust", fontsize=9)
axes[2].set_xlabel("time (s)")
fig.canvas.draw()
t3 = time.perf_counter()
from matplotlib.image import imsave  # (the canvas as drawn, as savefig writes it after its own draw)
imsave(sys.argv[2], fig.canvas.buffer_rgba(), format="png", dpi=110, pil_kwargs={"compress_level": 1})
t4 = time.perf_counter()
print(t2 - t1, t3 - t2, t4 - t3)
""",
}


def curves_of(log: Path, out: Path) -> Path:
    from autopilot.opening import load
    from sim import logtools, report

    run = load(log, logtools.REPORT_TOPICS)
    rb = logtools._rebuild(run)
    metrics = logtools._metrics(run, rb)
    with out.open("wb") as fh:
        pickle.dump((report.Curves.of(rb.trace).lines, rb.controller, rb.events, logtools._name(run), metrics), fh)
    return out


def default_log(tmp: Path) -> Path:
    hour = Path(tempfile.gettempdir()) / "rov-l1-bench-logs" / "long-3600s-cdr" / "run.mcap"
    if hour.is_file():
        return hour
    subprocess.run([PY, "-m", "sim.cli", "run", "step", "--out", str(tmp / "step")], env=ENV, check=True,
                   stdout=subprocess.DEVNULL)
    return tmp / "step" / "run.mcap"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--log", type=Path, help="a run's MCAP log (default: the bench's hour, else `rov-sim run step`)")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        log = args.log or default_log(tmp)
        data = curves_of(log, tmp / "curves.pkl")
        times: dict[str, list[float]] = {k: [] for k in CHILDREN}
        parts: dict[str, list[list[float]]] = {k: [] for k in CHILDREN}
        for _ in range(args.repeat):
            for key, code in CHILDREN.items():
                t0 = time.perf_counter()
                done = subprocess.run([PY, "-c", code, str(data), str(tmp / f"{key}.png")], env=ENV, cwd=ROOT,
                                      check=True, capture_output=True, text=True)
                times[key].append(time.perf_counter() - t0)
                parts[key].append([float(v) for v in done.stdout.split()])
    best = {k: min(v) for k, v in times.items()}
    print(f"Fig. 8 of {log} (best of {args.repeat}, fresh processes):")
    base = best["python"]
    for key in ("chart", "matplotlib"):
        imp, draw, png = (min(p[i] for p in parts[key]) for i in range(3))
        print(f"   {key:10s} {best[key]:.2f} s in all, {best[key] - base:.2f} s beyond starting Python and numpy "
              f"(import {imp:.2f} s, draw {draw:.2f} s, PNG {png:.2f} s)")
    ratio = (best["matplotlib"] - base) / (best["chart"] - base)
    print(f"   matplotlib / chart, beyond the common start: {ratio:.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
