"""Scenario files: a mission run described in TOML, validated strictly.

A scenario gives the trajectory, the disturbances, plant/sensor overrides, controller type and
parameter overrides, the duration and the seed. Shipped scenarios live in ``sim/scenarios/``; a
user copies one and edits it. Every problem is reported as ``FILE: KEY: PROBLEM`` (unknown keys,
wrong types, negative durations or times, depths above the surface, parameters out of bounds).

Layout (all keys optional unless marked)::

    name = "paper-tracking"           # defaults to the file's stem
    description = "…"
    duration_s = 410.0                # defaults to the trajectory's length
    seed = 1
    controller = "extended"           # pid | l1 | extended (the CLI's --controller overrides)

    [trajectory]                      # required
    start_depth_m = 0.0
    [[trajectory.waypoint]]           # one or more: depth_m and rate_m_s or ramp_s, hold_s
    depth_m = 0.8
    ramp_s = 40.0
    hold_s = 100.0

    [params]                          # controller parameters by name (autopilot.vocabulary.params)
    [plant]                           # sim.vehicle.Vehicle fields
    [sensor]                          # sim.vehicle.DepthSensor fields
    [[impact]]                        # t_s and displacement_m, or force_n and duration_s
    [[buoyancy_step]]                 # t_s, delta_n (change of B − W, N)
    [[current]]                       # t_s, velocity_m_s (positive down)
    [attitude]                        # roll_deg, roll_period_s, pitch_deg, pitch_period_s
    [[sensor_fault]]                  # kind = nan | stuck | spike, t_s, duration_s, amplitude_m
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any

from autopilot.vocabulary import params as vocab
from autopilot.vocabulary.mission import Waypoint
from sim.disturbances import Attitude, BuoyancyStep, Current, DisturbanceSchedule, Impact
from sim.sensor import FAULT_KINDS, SensorFault
from sim.vehicle import AC_ROV, AC_ROV_SENSOR, DepthSensor, Vehicle

#: Controller names of a scenario, and their CTL_TYPE values (the vocabulary's choices).
CONTROLLERS = {name.lower(): code for code, name in vocab.CONTROLLER_CHOICES}


class ScenarioError(ValueError):
    """A scenario file was refused: ``FILE: KEY: PROBLEM``."""


@dataclass(frozen=True)
class Scenario:
    """A validated scenario, ready to run."""

    name: str
    source: str
    description: str
    duration_s: float
    seed: int
    controller: str
    start_depth_m: float
    waypoints: tuple[Waypoint, ...]
    params: Mapping[str, float] = field(default_factory=dict)
    vehicle: Vehicle = AC_ROV
    sensor: DepthSensor = AC_ROV_SENSOR
    impacts: tuple[Impact, ...] = ()
    buoyancy_steps: tuple[BuoyancyStep, ...] = ()
    currents: tuple[Current, ...] = ()
    attitude: Attitude = field(default_factory=Attitude)
    faults: tuple[SensorFault, ...] = ()

    def schedule(self) -> DisturbanceSchedule:
        return DisturbanceSchedule(self.impacts, self.buoyancy_steps, self.currents, self.attitude)

    def controller_params(self, controller: str | None = None) -> dict[str, float]:
        """Full parameter set for a run: defaults, the scenario's overrides, CTL_TYPE of ``controller``."""
        p = vocab.defaults()
        p.update(self.params)
        p["CTL_TYPE"] = float(CONTROLLERS[controller or self.controller])
        return p


# --- the shipped scenarios -------------------------------------------------------------------

def shipped_dir() -> Path:
    return Path(str(resources.files("sim").joinpath("scenarios")))


def shipped() -> dict[str, Path]:
    """Name → file of every scenario shipped with the package."""
    return {p.stem: p for p in sorted(shipped_dir().glob("*.toml"))}


def resolve(name_or_path: str) -> Path:
    """A shipped scenario's name, or a path to a TOML file."""
    ships = shipped()
    if name_or_path in ships:
        return ships[name_or_path]
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise ScenarioError(f"{name_or_path}: no such scenario file")
        return path
    raise ScenarioError(f"{name_or_path}: unknown scenario (shipped: {', '.join(ships)}; or give a .toml path)")


def load(name_or_path: str) -> Scenario:
    path = resolve(name_or_path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read: {exc}") from None
    return parse(text, str(path))


def parse(text: str, source: str = "<scenario>") -> Scenario:
    """Parse and validate scenario TOML; raises :class:`ScenarioError`."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    return _Validator(source).scenario(doc)


# --- validation --------------------------------------------------------------------------------

class _Validator:
    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, problem: str) -> ScenarioError:
        return ScenarioError(f"{self.source}: {key}: {problem}")

    def table(self, value: Any, key: str, allowed: set[str],
              required: frozenset[str] | set[str] = frozenset()) -> dict:
        if not isinstance(value, dict):
            raise self.fail(key, f"must be a table, got {_tname(value)}")
        for k in value:
            if k not in allowed:
                hint = f"; allowed: {', '.join(sorted(allowed))}" if allowed else ""
                raise self.fail(f"{key}.{k}" if key else k, f"unknown key{hint}")
        for k in sorted(required - set(value)):
            raise self.fail(f"{key}.{k}" if key else k, "missing")
        return value

    def array(self, value: Any, key: str) -> list:
        if not isinstance(value, list):
            raise self.fail(key, f"must be an array of tables ([[{key}]]), got {_tname(value)}")
        return value

    def number(self, value: Any, key: str, *, minimum: float | None = None, positive: bool = False,
               what: str = "") -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"must be a number, got {_tname(value)} {value!r}")
        v = float(value)
        if not math.isfinite(v):
            raise self.fail(key, f"must be finite, got {v!r}")
        if positive and not v > 0.0:
            raise self.fail(key, f"must be > 0, got {v:g}{what}")
        if minimum is not None and v < minimum:
            raise self.fail(key, f"must be ≥ {minimum:g}, got {v:g}{what}")
        return v

    def integer(self, value: Any, key: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"must be an integer, got {_tname(value)} {value!r}")
        return value

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str):
            raise self.fail(key, f"must be a string, got {_tname(value)} {value!r}")
        return value

    def depth(self, value: Any, key: str) -> float:
        v = self.number(value, key)
        if v < 0.0:
            raise self.fail(key, f"{v:g} m is above the surface (depth is positive down, ≥ 0)")
        return v

    def duration(self, value: Any, key: str) -> float:
        v = self.number(value, key)
        if v < 0.0:
            raise self.fail(key, f"negative duration {v:g} s")
        return v

    def time(self, value: Any, key: str, end: float) -> float:
        v = self.number(value, key)
        if v < 0.0:
            raise self.fail(key, f"negative time {v:g} s")
        if v > end:
            raise self.fail(key, f"{v:g} s is after the end of the run ({end:g} s)")
        return v

    # ---------------------------------------------------------------------------------------
    def scenario(self, doc: dict) -> Scenario:
        top = {"name", "description", "duration_s", "seed", "controller", "trajectory", "params", "plant",
               "sensor", "impact", "buoyancy_step", "current", "attitude", "sensor_fault"}
        self.table(doc, "", top, {"trajectory"})
        name = self.string(doc.get("name", Path(self.source).stem), "name")
        description = self.string(doc.get("description", ""), "description")
        seed = self.integer(doc.get("seed", 1), "seed")
        if seed < 0:
            raise self.fail("seed", f"must be ≥ 0, got {seed}")
        controller = self.string(doc.get("controller", "extended"), "controller")
        if controller not in CONTROLLERS:
            raise self.fail("controller", f"{controller!r} is not one of {', '.join(CONTROLLERS)}")

        params = self.params(doc.get("params", {}))
        limits = vocab.defaults()
        limits.update(params)
        start, waypoints, traj_len = self.trajectory(doc["trajectory"], limits)
        if "duration_s" in doc:
            duration = self.number(doc["duration_s"], "duration_s")
            if duration < 0.0:
                raise self.fail("duration_s", f"negative duration {duration:g} s")
            if duration == 0.0:
                raise self.fail("duration_s", "must be > 0")
        else:
            duration = traj_len
            if duration <= 0.0:
                raise self.fail("duration_s", "missing, and the trajectory has zero length")

        vehicle = self.dataclass_overrides(doc.get("plant", {}), "plant", AC_ROV)
        sensor = self.dataclass_overrides(doc.get("sensor", {}), "sensor", AC_ROV_SENSOR)
        impacts = tuple(self.impact(t, f"impact[{i}]", duration)
                        for i, t in enumerate(self.array(doc.get("impact", []), "impact")))
        steps = tuple(self.buoyancy(t, f"buoyancy_step[{i}]", duration)
                      for i, t in enumerate(self.array(doc.get("buoyancy_step", []), "buoyancy_step")))
        currents = tuple(self.current(t, f"current[{i}]", duration)
                         for i, t in enumerate(self.array(doc.get("current", []), "current")))
        attitude = self.attitude(doc.get("attitude", {}))
        faults = tuple(self.fault(t, f"sensor_fault[{i}]", duration)
                       for i, t in enumerate(self.array(doc.get("sensor_fault", []), "sensor_fault")))
        return Scenario(name, self.source, description, duration, seed, controller, start, waypoints,
                        params, vehicle, sensor, impacts, steps, currents, attitude, faults)

    def params(self, value: Any) -> dict[str, float]:
        if not isinstance(value, dict):
            raise self.fail("params", f"must be a table, got {_tname(value)}")
        out: dict[str, float] = {}
        for k, v in value.items():
            if k not in vocab.PARAMS:
                raise self.fail(f"params.{k}", "unknown parameter (see autopilot/vocabulary/params.py)")
            if k == "CTL_TYPE":
                raise self.fail("params.CTL_TYPE", "set the controller with the top-level key 'controller'")
            try:
                out[k] = vocab.validate(k, v)
            except vocab.ParamError as exc:
                raise self.fail(f"params.{k}", exc.reason) from None
        merged = vocab.defaults()
        merged.update(out)
        for err in vocab.validate_set(merged):
            raise self.fail(f"params.{err.name}", err.reason)
        return out

    def trajectory(self, value: Any, p: Mapping[str, float]) -> tuple[float, tuple[Waypoint, ...], float]:
        t = self.table(value, "trajectory", {"start_depth_m", "waypoint"}, {"waypoint"})
        start = self.depth(t.get("start_depth_m", 0.0), "trajectory.start_depth_m")
        wps = self.array(t["waypoint"], "trajectory.waypoint")
        if not wps:
            raise self.fail("trajectory.waypoint", "needs at least one waypoint")
        out: list[Waypoint] = []
        depth, length = start, 0.0
        for i, w in enumerate(wps):
            key = f"trajectory.waypoint[{i}]"
            w = self.table(w, key, {"depth_m", "rate_m_s", "ramp_s", "hold_s"}, {"depth_m"})
            d = self.depth(w["depth_m"], f"{key}.depth_m")
            if d > p["DEPTH_MAX"]:
                raise self.fail(f"{key}.depth_m", f"{d:g} m is deeper than DEPTH_MAX = {p['DEPTH_MAX']:g} m")
            hold = self.duration(w.get("hold_s", 0.0), f"{key}.hold_s")
            if ("rate_m_s" in w) == ("ramp_s" in w) and d != depth:
                raise self.fail(key, "give exactly one of rate_m_s and ramp_s")
            if "ramp_s" in w:
                ramp = self.duration(w["ramp_s"], f"{key}.ramp_s")
                if d != depth and ramp == 0.0:
                    raise self.fail(f"{key}.ramp_s", "must be > 0 to change depth")
                rate = abs(d - depth) / ramp if d != depth else p["WP_RATE_MAX"]
            elif "rate_m_s" in w:
                rate = self.number(w["rate_m_s"], f"{key}.rate_m_s", positive=True)
            else:
                rate = p["WP_RATE_MAX"]
            if rate > p["WP_RATE_MAX"] * (1.0 + 1e-9):
                raise self.fail(key, f"vertical rate {rate:g} m/s exceeds WP_RATE_MAX = {p['WP_RATE_MAX']:g} m/s")
            out.append(Waypoint(depth=d, rate=rate, hold=hold))
            length += abs(d - depth) / rate + hold
            depth = d
        return start, tuple(out), length

    def dataclass_overrides(self, value: Any, key: str, base: Any) -> Any:
        names = {f.name for f in fields(base)}
        t = self.table(value, key, names)
        vals = {k: self.number(v, f"{key}.{k}") for k, v in t.items()}
        try:
            return base.with_overrides(**vals)
        except ValueError as exc:
            name = str(exc).split(" ", 1)[0]
            raise self.fail(f"{key}.{name}" if name in names else key, str(exc)) from None

    def impact(self, value: Any, key: str, end: float) -> Impact:
        t = self.table(value, key, {"t_s", "displacement_m", "force_n", "duration_s"}, {"t_s"})
        ts = self.time(t["t_s"], f"{key}.t_s", end)
        if ("displacement_m" in t) == ("force_n" in t):
            raise self.fail(key, "give exactly one of displacement_m and force_n")
        if "displacement_m" in t:
            if "duration_s" in t:
                raise self.fail(f"{key}.duration_s", "only for force impacts (a displacement is instantaneous)")
            dz = self.number(t["displacement_m"], f"{key}.displacement_m")
            if dz == 0.0:
                raise self.fail(f"{key}.displacement_m", "must not be zero")
            return Impact(ts, displacement_m=dz)
        force = self.number(t["force_n"], f"{key}.force_n")
        if "duration_s" not in t:
            raise self.fail(f"{key}.duration_s", "missing (a force impact lasts duration_s)")
        dur = self.duration(t["duration_s"], f"{key}.duration_s")
        if dur == 0.0:
            raise self.fail(f"{key}.duration_s", "must be > 0")
        return Impact(ts, force_n=force, duration_s=dur)

    def buoyancy(self, value: Any, key: str, end: float) -> BuoyancyStep:
        t = self.table(value, key, {"t_s", "delta_n"}, {"t_s", "delta_n"})
        return BuoyancyStep(self.time(t["t_s"], f"{key}.t_s", end), self.number(t["delta_n"], f"{key}.delta_n"))

    def current(self, value: Any, key: str, end: float) -> Current:
        t = self.table(value, key, {"t_s", "velocity_m_s"}, {"velocity_m_s"})
        return Current(self.number(t["velocity_m_s"], f"{key}.velocity_m_s"),
                       self.time(t.get("t_s", 0.0), f"{key}.t_s", end))

    def attitude(self, value: Any) -> Attitude:
        names = {"roll_deg", "roll_period_s", "pitch_deg", "pitch_period_s"}
        t = self.table(value, "attitude", names)
        vals: dict[str, float] = {}
        for k, v in t.items():
            if k.endswith("_period_s"):
                vals[k] = self.number(v, f"attitude.{k}", positive=True)
            else:
                vals[k] = self.number(v, f"attitude.{k}")
                if abs(vals[k]) > 30.0:
                    raise self.fail(f"attitude.{k}", f"{vals[k]:g}° is not a small angle (limit 30°)")
        return Attitude(**vals)

    def fault(self, value: Any, key: str, end: float) -> SensorFault:
        t = self.table(value, key, {"kind", "t_s", "duration_s", "amplitude_m"}, {"kind", "t_s"})
        kind = self.string(t["kind"], f"{key}.kind")
        if kind not in FAULT_KINDS:
            raise self.fail(f"{key}.kind", f"{kind!r} is not one of {', '.join(FAULT_KINDS)}")
        ts = self.time(t["t_s"], f"{key}.t_s", end)
        if kind == "spike":
            if "duration_s" in t:
                raise self.fail(f"{key}.duration_s", "a spike is one reading; use amplitude_m")
            if "amplitude_m" not in t:
                raise self.fail(f"{key}.amplitude_m", "missing")
            return SensorFault(kind, ts, amplitude_m=self.number(t["amplitude_m"], f"{key}.amplitude_m"))
        if "amplitude_m" in t:
            raise self.fail(f"{key}.amplitude_m", f"only for spikes, not {kind}")
        if "duration_s" not in t:
            raise self.fail(f"{key}.duration_s", "missing")
        dur = self.duration(t["duration_s"], f"{key}.duration_s")
        if dur == 0.0:
            raise self.fail(f"{key}.duration_s", "must be > 0")
        return SensorFault(kind, ts, duration_s=dur)


def _tname(value: Any) -> str:
    return {bool: "boolean", int: "integer", float: "float", str: "string", list: "array",
            dict: "table"}.get(type(value), type(value).__name__)
