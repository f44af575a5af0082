"""The simulator's outputs from any log: what ``rov-sim report`` computes (the command: :mod:`sim.log_cli`).

The report rebuilds the run's trace (the fields of a :class:`sim.runner.Trace`) from the log and
hands it to the simulator's own :func:`sim.metrics.compute` and Fig. 8 figure (:func:`sim.report.fig8_png`),
so a report of a ``rov-sim run`` log is that run's report (the metrics equal its ``metrics.json``,
``wall_s`` aside, and the PNG its ``report.png``, pixel for pixel). The simulator, the controller
(scipy) and matplotlib are not imported at all.
From the log: time, reference and its rate, measured depth, volts, θ̂, σ̂, u_a, u_m, u_PID
(``/controller/tick``); true depth and thruster forces (``/sitl/truth``); the trajectory
(``/mission``, starting at the first tick's reference); the disturbance times (the simulator's
``/log`` events ``sim: LABEL at t = T s``).

A log without ``/sitl/truth`` (a real vehicle) is reported on what it has: the measured depth
stands for the depth (linearly interpolated over dropouts) and each thruster's force is its
commanded one, K·Tᵢ·vᵢ (eq. 8); the report says so. When the reference does not follow the logged
mission from t = 0 (a vehicle flying AUTO from some later moment, or MANUAL), settling time and
overshoot are not computed.

Exit status: 0 done, 2 bad input (no such file, not an MCAP log, no controller ticks), 1 when the
outputs cannot be written; errors are one line on stderr.
"""

from __future__ import annotations

import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

import numpy as np

from autopilot.core.allocation import Allocation
from autopilot.core.trajectory import Trajectory
from autopilot.opening import UsageError, load
from autopilot.vocabulary.params import CONTROLLER_CHOICES, defaults
from autopilot.vocabulary.topics import TOPIC_LOG, TOPIC_MISSION, TOPIC_PARAMS, TOPIC_TICK, TOPIC_TRUTH
from sim import metrics as metrics_mod
from sim.report import fig8_png

if TYPE_CHECKING:
    from autopilot.log import Run
    from sim.runner import RunResult


#: The simulator's disturbance events on /log (sim.runner): "sim: LABEL at t = T s".
_EVENT = re.compile(r"^sim: (?P<label>.+) at t = (?P<t>[-+0-9.eE]+) s$")
_CONTROLLER_NAMES = {code: name.lower() for code, name in CONTROLLER_CHOICES}  # (sim.scenario's names)
#: What a report reads of a log (the MAVLink traffic of a vehicle log is not needed).
REPORT_TOPICS = (TOPIC_TICK, TOPIC_TRUTH, TOPIC_PARAMS, TOPIC_MISSION, TOPIC_LOG)


@dataclass
class LogReport:
    """A run rebuilt from its log: what ``rov-sim report`` computes and draws."""

    result: RunResult
    notes: list[str]


def _column(run: Run, topic: str, name: str, *, contiguous: bool = False) -> np.ndarray:
    """A float64 column; ``contiguous``: in C order, for the columns read many times (a CDR column
    is a strided view of its records: one copy, 8 ms for an hour of ticks, makes each later pass faster)."""
    column = run.topic(topic)[name]
    return np.ascontiguousarray(column, dtype=np.float64) if contiguous else np.asarray(column, dtype=np.float64)


def reference_of(traj: Trajectory, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``Trajectory.sample`` at every time of ``t`` at once, with the same doubles (same operations)."""
    t = np.asarray(t, dtype=np.float64)
    r = np.full(t.shape, traj.final_depth if traj.segments else traj.start_depth)
    rd = np.zeros(t.shape)
    if traj.segments:
        inside = (t > 0.0) & (t < traj.duration)
        k = np.searchsorted(np.asarray(traj._starts), t[inside], side="right") - 1
        r0 = np.array([s.r0 for s in traj.segments])[k]
        rate = np.array([s.rate for s in traj.segments])[k]
        t0 = np.array([s.t0 for s in traj.segments])[k]
        r[inside] = r0 + rate * (t[inside] - t0)
        rd[inside] = rate
        r[t <= 0.0] = traj.start_depth
    return r, rd


@dataclass
class _Rebuilt:
    """What the log gives before the metrics: the trace's signals (a :class:`sim.runner.Trace`'s fields)."""

    trace: SimpleNamespace
    controller: str
    params: dict[str, float]
    traj: Trajectory
    waypoints: tuple[Any, ...]
    events: list[tuple[float, str]]
    notes: list[str]
    sim_s: float


def _rebuild(run: Run) -> _Rebuilt:
    ticks = run.topic(TOPIC_TICK)
    n = len(ticks)
    if n == 0:
        raise UsageError(f"{run.path}: no {TOPIC_TICK} messages: nothing to report")
    notes: list[str] = []
    params = run.params.initial or defaults()
    controller = _CONTROLLER_NAMES.get(int(params.get("CTL_TYPE", 2)), "extended")
    t, ref, ref_rate = (_column(run, TOPIC_TICK, f, contiguous=True) for f in ("t_sim", "ref", "ref_rate"))
    cols = {name: _column(run, TOPIC_TICK, name) for name in
            ("depth_meas", "volts1", "volts2", "theta_hat", "sigma_hat", "u_a", "u_m", "u_pid")}

    truth = run.topic(TOPIC_TRUTH)
    if len(truth) == n:  # one truth per tick, logged with it
        depth, thrust1, thrust2 = (_column(run, TOPIC_TRUTH, f, contiguous=True) for f in ("z", "thrust1", "thrust2"))
    elif len(truth) > 1:  # not one per tick: the plant's state at each tick's time
        tt = _column(run, TOPIC_TRUTH, "t_sim")
        depth, thrust1, thrust2 = (np.interp(t, tt, _column(run, TOPIC_TRUTH, f))
                                   for f in ("z", "thrust1", "thrust2"))
        notes.append(f"{len(truth)} /sitl/truth samples for {n} ticks: true depth and thrust interpolated")
    else:
        alloc = Allocation.from_params({**defaults(), **params})
        depth = cols["depth_meas"].copy()
        valid = np.isfinite(depth)
        if valid.any() and not valid.all():  # dropouts: the metrics need a depth at every tick
            depth[~valid] = np.interp(t[~valid], t[valid], depth[valid])
        thrust1, thrust2 = alloc.k * alloc.t1 * cols["volts1"], alloc.k * alloc.t2 * cols["volts2"]
        notes.append("no /sitl/truth (not simulated): depth is the measured depth (interpolated over "
                     f"{int((~valid).sum())} ticks without a reading), thrust the commanded force of each "
                     "thruster K·Tᵢ·vᵢ")

    mission = run.missions[0] if run.missions else None
    traj = Trajectory(mission.waypoints if mission else [], float(ref[0]))
    if mission is not None:
        r_m, rd_m = reference_of(traj, t)
        follows = bool(np.array_equal(r_m, ref) and np.array_equal(rd_m, ref_rate))
    else:
        follows = False
    if not follows:
        if mission is not None:
            notes.append("the reference does not follow the logged mission from t = 0: settling time and "
                         "overshoot not computed")
        traj = Trajectory([], float(ref[0]))

    events: list[tuple[float, str]] = []
    for ev in run.events:
        match = _EVENT.match(ev.message)
        if ev.name == "sim" and match:
            events.append((float(match["t"]), match["label"]))
    if run.truncated:
        notes.append(run.note)
    trace = SimpleNamespace(t=t, ref=ref, ref_rate=ref_rate, depth=depth, depth_meas=cols["depth_meas"],
                            thrust1=thrust1, thrust2=thrust2, volts1=cols["volts1"], volts2=cols["volts2"],
                            theta_hat=cols["theta_hat"], sigma_hat=cols["sigma_hat"], u_a=cols["u_a"],
                            u_m=cols["u_m"], u_pid=cols["u_pid"])
    return _Rebuilt(trace, controller, params, traj, tuple(mission.waypoints if mission else ()), events, notes,
                    n * float(ticks["dt"][0]))  # as the runner counts it: ticks × h


def _metrics(run: Run, rb: _Rebuilt) -> dict[str, Any]:
    tr = rb.trace
    m = metrics_mod.compute(tr.t, tr.ref, tr.ref_rate, tr.depth, tr.thrust1 + tr.thrust2, rb.traj,
                            [te for te, _ in rb.events])
    m["sim_s"] = rb.sim_s
    m["wall_s"] = float(run.end_metadata["duration_s"]) if run.end_metadata and "duration_s" in run.end_metadata \
        else math.nan
    return m


def _name(run: Run) -> str:
    return str(run.metadata.get("scenario") or run.path.stem)


def result_from_log(run: Run) -> LogReport:
    """The :class:`~sim.runner.RunResult` of a logged run (trace, metrics, events) and notes on it.

    Raises :class:`UsageError` when the log has no controller ticks.
    """
    from sim.runner import TRACE_FIELDS, RunResult, Trace

    rb = _rebuild(run)
    m = _metrics(run, rb)
    md = run.metadata
    from sim.scenario import Scenario

    scenario = Scenario(name=_name(run), source=str(md.get("scenario_file") or run.path), description="",
                        duration_s=m["sim_s"], seed=int(md.get("seed") or 0), controller=rb.controller,
                        start_depth_m=float(rb.trace.ref[0]), waypoints=rb.waypoints, params=rb.params)
    trace = Trace(*(getattr(rb.trace, f) for f in TRACE_FIELDS))
    return LogReport(RunResult(scenario, rb.controller, rb.params, m, rb.events, trace), rb.notes)


# --- rov-sim report -----------------------------------------------------------------------------

def report(log: Path, out: Path | None) -> int:
    """Read ``log``, write ``out``/metrics.json and report.png: the exit status."""
    from autopilot.log.progress import TerminalProgress

    try:
        with TerminalProgress(f"reading {log.name}") as bar:
            run = load(log, REPORT_TOPICS, progress=bar)
        rb = _rebuild(run)
    except UsageError as exc:
        print(f"rov-sim report: error: {exc}", file=sys.stderr)
        return 2
    metrics = _metrics(run, rb)
    out = out if out is not None else log.with_name(f"{log.stem}-report")
    from sim.cli import _metrics_json, _metrics_lines, _write_json  # the same files and lines as `rov-sim run`

    try:
        if out.exists() and not out.is_dir():
            raise NotADirectoryError(f"--out {out}: exists and is not a directory")
        out.mkdir(parents=True, exist_ok=True)
        _write_json(out / "metrics.json", _metrics_json(metrics))
        png = fig8_png(rb.trace, rb.controller, rb.events, _name(run), metrics, out / "report.png")
    except OSError as exc:
        print(f"rov-sim report: error: {exc}", file=sys.stderr)
        return 1
    for note in rb.notes:
        print(f"{log}: note: {note}")
    print(_metrics_lines(rb.controller, metrics))
    print(f"wrote {out / 'metrics.json'}, {png}")
    return 0

