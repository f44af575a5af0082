"""Disturbances acting on the plant: impacts, a steady current, buoyancy steps, roll/pitch motion.

The schedule is the same for every run of a batch (it is part of the scenario). Before each plant
step over [t, t + dt) :meth:`DisturbanceSchedule.apply` sets the plant's inputs to their *average*
over that interval, so a force pulse shorter than a step still delivers its exact impulse, and a
step in buoyancy or current lands at its exact time to first order:

* impact, force kind: w_dz = force_n during [t_s, t_s + duration_s) (a push or a knock);
* impact, displacement kind: z jumps by displacement_m at t_s (the vehicle is pushed away; the
  paper's Fig. 8 reports its impacts as displacements, the largest 16 cm);
* buoyancy step: B − W changes by delta_n from t_s on (payload dropped: delta_n > 0);
* current: the water moves vertically at velocity_m_s (positive down) from t_s on;
* attitude: small roll and pitch oscillations (the roll is unactuated but naturally stable,
  section IV.A), entering eq. 7 through J = cos φ cos ϑ.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from sim.plant import Plant


@dataclass(frozen=True)
class Impact:
    """A punctual disturbance: a force pulse (force_n, duration_s) or a displacement (displacement_m)."""

    t_s: float
    force_n: float = 0.0
    duration_s: float = 0.0
    displacement_m: float = 0.0

    @property
    def kind(self) -> str:
        return "displacement" if self.displacement_m != 0.0 else "force"


@dataclass(frozen=True)
class BuoyancyStep:
    t_s: float
    delta_n: float  # change of B − W, N (positive: lighter)


@dataclass(frozen=True)
class Current:
    velocity_m_s: float  # positive down
    t_s: float = 0.0


@dataclass(frozen=True)
class Attitude:
    roll_deg: float = 0.0
    roll_period_s: float = 5.0
    pitch_deg: float = 0.0
    pitch_period_s: float = 7.0

    @property
    def moving(self) -> bool:
        return self.roll_deg != 0.0 or self.pitch_deg != 0.0

    def at(self, t: float) -> tuple[float, float]:
        """(roll, pitch) in radians at time t."""
        roll = math.radians(self.roll_deg) * math.sin(2.0 * math.pi * t / self.roll_period_s)
        pitch = math.radians(self.pitch_deg) * math.sin(2.0 * math.pi * t / self.pitch_period_s)
        return roll, pitch


@dataclass(frozen=True)
class _Window:
    """value acting during [t0, t1) on one of the plant's inputs."""

    target: str  # "f_ext", "buoyancy_delta", "current"
    value: float
    t0: float
    t1: float


class DisturbanceSchedule:
    """Applies a scenario's disturbances to a :class:`Plant`, step by step."""

    def __init__(self, impacts: Sequence[Impact] = (), buoyancy_steps: Sequence[BuoyancyStep] = (),
                 currents: Sequence[Current] = (), attitude: Attitude | None = None) -> None:
        self.impacts = tuple(sorted(impacts, key=lambda i: i.t_s))
        self.buoyancy_steps = tuple(sorted(buoyancy_steps, key=lambda b: b.t_s))
        self.currents = tuple(sorted(currents, key=lambda c: c.t_s))
        self.attitude = attitude or Attitude()
        windows = [_Window("f_ext", i.force_n, i.t_s, i.t_s + i.duration_s)
                   for i in self.impacts if i.kind == "force" and i.duration_s > 0.0]
        windows += [_Window("buoyancy_delta", b.delta_n, b.t_s, math.inf) for b in self.buoyancy_steps]
        # A later current replaces an earlier one: each lasts until the next.
        ends = [c.t_s for c in self.currents[1:]] + [math.inf] * bool(self.currents)
        for c, end in zip(self.currents, ends, strict=True):
            windows.append(_Window("current", c.velocity_m_s, c.t_s, end))
        self._windows = tuple(windows)
        self._jumps = tuple((i.t_s, i.displacement_m) for i in self.impacts if i.kind == "displacement")
        marks = {w.t0 for w in windows} | {w.t1 for w in windows} | {t for t, _ in self._jumps}
        self._marks = tuple(sorted(m for m in marks if math.isfinite(m)))
        self.reset()

    def reset(self) -> None:
        #: Inputs set by the last :meth:`apply` stay valid for steps ending at or before this time.
        self.horizon = -math.inf
        #: True when :meth:`apply` must run every step (attitude motion).
        self.busy = self.attitude.moving
        self._jump_i = 0

    @property
    def events(self) -> list[tuple[float, str]]:
        """(time, label) of every punctual disturbance, for recovery metrics and plots."""
        out = [(i.t_s, f"impact {i.displacement_m * 100:+.0f} cm" if i.kind == "displacement"
                else f"impact {i.force_n:+.1f} N × {i.duration_s:g} s") for i in self.impacts]
        out += [(b.t_s, f"buoyancy {b.delta_n:+.2f} N") for b in self.buoyancy_steps]
        return sorted(out)

    def apply(self, plant: Plant, t: float, dt: float) -> None:
        """Set the plant's disturbance inputs for the step [t, t + dt)."""
        if self.attitude.moving:
            roll, pitch = self.attitude.at(t + 0.5 * dt)
            plant.j = math.cos(roll) * math.cos(pitch)
        end = t + dt
        if end <= self.horizon:
            return
        sums = {"f_ext": 0.0, "buoyancy_delta": 0.0, "current": 0.0}
        for w in self._windows:
            overlap = min(end, w.t1) - max(t, w.t0)
            if overlap > 0.0:
                sums[w.target] += w.value * overlap / dt
        plant.f_ext, plant.buoyancy_delta, plant.current = sums["f_ext"], sums["buoyancy_delta"], sums["current"]
        jumps = self._jumps
        while self._jump_i < len(jumps) and jumps[self._jump_i][0] < end:
            if jumps[self._jump_i][0] >= t - 1e-12:
                plant.displace(jumps[self._jump_i][1])
            self._jump_i += 1
        # Nothing changes until the first mark at or after the end of this step. A mark inside this
        # step made it a partial average, so the next step must be recomputed.
        if any(t < m < end for m in self._marks):
            self.horizon = end
        else:
            self.horizon = next((m for m in self._marks if m >= end), math.inf)

    def roll_pitch(self, t: float) -> tuple[float, float]:
        return self.attitude.at(t) if self.attitude.moving else (0.0, 0.0)
