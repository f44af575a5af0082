"""Lockstep mission runs: world (plant + sensor + disturbances) + the autopilot's DepthController.

Per tick k at t_k = k h (h = 1 / LOOP_RATE_HZ): the sensor is read, the trajectory sampled, the
controller stepped, and the plant advanced over [t_k, t_k + h) with the volts it produced. This is
the same ``autopilot.core.controller.DepthController`` the autopilot process runs.

:func:`run` is one vehicle on floats (fast time, or paced with ``realtime``); an optional
``logger`` (anything with ``.log(topic, payload, log_time_ns)``, e.g. ``autopilot.log.RunLogger``)
receives every tick (``/controller/tick``) and the plant's truth (``/sitl/truth``), with log times
= the run's start + simulated time. :mod:`sim.batch` runs the same loop on arrays of vehicles.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from autopilot.core.controller import ControlInputs, DepthController
from autopilot.core.trajectory import Trajectory
from autopilot.log.payloads import log_record, tick_record
from autopilot.vocabulary.modes import Mode
from autopilot.vocabulary.topics import TOPIC_LOG, TOPIC_TICK, TOPIC_TRUTH
from sim import metrics as metrics_mod
from sim.scenario import Scenario
from sim.world import World

_AUTO = int(Mode.AUTO)  # the mode a scenario run is flown in, as logged

#: Fields of :class:`Trace`, in order.
TRACE_FIELDS = ("t", "ref", "ref_rate", "depth", "depth_meas", "thrust1", "thrust2", "volts1", "volts2",
                "theta_hat", "sigma_hat", "u_a", "u_m", "u_pid")


@dataclass
class Trace:
    """Signals of a run, one sample per tick (numpy arrays). ``depth`` is the true depth."""

    t: np.ndarray
    ref: np.ndarray
    ref_rate: np.ndarray
    depth: np.ndarray
    depth_meas: np.ndarray
    thrust1: np.ndarray
    thrust2: np.ndarray
    volts1: np.ndarray
    volts2: np.ndarray
    theta_hat: np.ndarray
    sigma_hat: np.ndarray
    u_a: np.ndarray
    u_m: np.ndarray
    u_pid: np.ndarray

    @property
    def thrust(self) -> np.ndarray:
        """Total heave force of the thrusters, N."""
        return self.thrust1 + self.thrust2


@dataclass
class RunResult:
    scenario: Scenario
    controller: str
    params: dict[str, float]
    metrics: dict[str, Any]
    events: list[tuple[float, str]]
    trace: Trace | None


def make_world(scenario: Scenario, **batch: Any) -> World:
    """The scenario's world; ``batch`` passes ops/n/scales for a batch of vehicles."""
    return World(scenario.vehicle, scenario.sensor, scenario.schedule(), scenario.faults,
                 start_depth=scenario.start_depth_m, **batch)


#: Plant quantities a batch may vary, and the Plant argument each scales.
SCALABLE = {"mass": "mass_scale", "damping": "damping_scale", "buoyancy": "buoyancy_scale"}


def scale_kwargs(scales: Mapping[str, Any]) -> dict[str, Any]:
    """{"mass": 1.1, …} → World/Plant keyword arguments; unknown names raise ValueError."""
    out = {}
    for k, v in scales.items():
        if k not in SCALABLE:
            raise ValueError(f"cannot vary {k!r}; known: {', '.join(SCALABLE)}")
        out[SCALABLE[k]] = v
    return out


def run(scenario: Scenario, controller: str | None = None, *, params: Mapping[str, float] | None = None,
        logger: Any = None, record: bool = True, realtime: float | None = None,
        seed: int | None = None, plant_scale: Mapping[str, float] | None = None) -> RunResult:
    """Run ``scenario`` with ``controller`` (pid | l1 | extended; default: the scenario's).

    ``params`` overrides controller parameters on top of the scenario's. ``realtime`` paces the
    run at that multiple of real time (1.0 = wall clock). ``record=False`` keeps no trace (and
    computes no metrics): the fastest loop, for benchmarks. ``plant_scale`` multiplies the
    plant's M_z, damping and B − W (keys ``mass``, ``damping``, ``buoyancy``), as a batch run does.
    """
    name = controller or scenario.controller
    p = scenario.controller_params(name)
    if params:
        p.update(params)
    ctl = DepthController(p)
    h = ctl.dt
    n_ticks = round(scenario.duration_s / h)
    traj = Trajectory(scenario.waypoints, scenario.start_depth_m)
    world = make_world(scenario, **scale_kwargs(plant_scale or {}))
    world.reset(scenario.seed if seed is None else seed)
    plant, schedule = world.plant, world.schedule
    events = schedule.events

    rows: list[tuple[float, ...]] = []
    keep = rows.append
    inp = ControlInputs(0.0, 0.0)
    measure, sample, step, wstep = world.measure, traj.sample, ctl.step, world.step
    attitude = schedule.attitude.moving
    # Log time is the logger's start plus simulated time: t_sim = 0 is where the log starts (its
    # metadata's start_time_ns), however long the set-up took after the logger was opened.
    t0_ns = int(getattr(logger, "start_time_ns", 0) or time.time_ns())
    if logger is not None:
        _log_start(logger, scenario, name, p, traj, t0_ns)
    wall0 = time.perf_counter()
    ev_i = 0
    for k in range(n_ticks):
        t = k * h
        y = measure()
        r, rd = sample(t)
        inp.depth, inp.ref, inp.ref_rate = y, r, rd
        if attitude:
            inp.roll, inp.pitch = world.roll_pitch()
        out = step(inp)
        if record:  # one tuple per tick, in TRACE_FIELDS order after t
            keep((r, rd, plant.z, y, plant.f1, plant.f2, out.volts1, out.volts2, out.theta_hat, out.sigma_hat,
                  out.u_a, out.u_m, out.u_pid))
        if logger is not None:
            ev_i = _log_tick(logger, k, t, h, inp, out, world, t0_ns, events, ev_i)
        wstep((out.volts1, out.volts2), h)
        if realtime is not None:
            lag = (t + h) / realtime - (time.perf_counter() - wall0)
            if lag > 0.0:
                time.sleep(lag)
    wall = time.perf_counter() - wall0

    trace = None
    m: dict[str, Any] = {}
    if record:
        table = np.array(rows, dtype=float).reshape(n_ticks, len(TRACE_FIELDS) - 1)
        trace = Trace(np.arange(n_ticks) * h, *table.T.copy())
        m = metrics_mod.compute(trace.t, trace.ref, trace.ref_rate, trace.depth, trace.thrust, traj,
                                [te for te, _ in events])
    m["sim_s"] = n_ticks * h
    m["wall_s"] = wall
    return RunResult(scenario, name, p, m, events, trace)


# --- logging ----------------------------------------------------------------------------------

def _log_start(logger: Any, scenario: Scenario, controller: str, p: Mapping[str, float], traj: Trajectory,
               t0_ns: int) -> None:
    from autopilot.log.payloads import log_record, mission_record, params_record
    from autopilot.vocabulary.mission import encode
    from autopilot.vocabulary.topics import TOPIC_LOG, TOPIC_MISSION, TOPIC_PARAMS

    logger.log(TOPIC_PARAMS, params_record(p, 1, source=f"scenario:{scenario.name}"), t0_ns)
    logger.log(TOPIC_MISSION, mission_record(traj.waypoints, encode(traj.waypoints),
                                             source=f"scenario:{scenario.name}"), t0_ns)
    logger.log(TOPIC_LOG, log_record(f"sim: {scenario.name} with {controller}, {scenario.duration_s:g} s",
                                     name="sim", time_ns=t0_ns), t0_ns)


def _log_tick(logger: Any, k: int, t: float, h: float, inp: ControlInputs, out: Any, world: World,
              t0_ns: int, events: list[tuple[float, str]], ev_i: int) -> int:
    ns = t0_ns + round(t * 1e9)
    plant = world.plant
    logger.log(TOPIC_TICK, tick_record(k, t, h, inp, out, mode=_AUTO, armed=True, params_version=1), ns)
    logger.log(TOPIC_TRUTH, {
        "t_sim": t, "z": plant.z, "w": plant.depth_rate, "thrust1": plant.f1, "thrust2": plant.f2,
        "disturbance_force": plant.f_ext, "buoyancy": -(plant.buoy + plant.buoyancy_delta),
        "current": plant.current,
    }, ns)
    while ev_i < len(events) and events[ev_i][0] <= t:
        logger.log(TOPIC_LOG, log_record(f"sim: {events[ev_i][1]} at t = {events[ev_i][0]!r} s",
                                         name="sim", time_ns=ns), ns)
        ev_i += 1
    return ev_i
