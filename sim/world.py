"""The simulated world of one vehicle (or a batch): plant + depth sensor + disturbances + clock.

``reset(seed)`` then, per tick, ``measure()`` (the sensor's reading now) and ``step(u, dt)``
(advance the plant with the thruster volts u = (u1, u2) held). Deterministic for a given seed.
This is what the lockstep runner and :class:`sim.sitl.SitlHardware` drive; it has no clock of
its own beyond the simulated time ``t``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from autopilot.core.ops import SCALAR, Ops
from sim.disturbances import DisturbanceSchedule
from sim.plant import Plant
from sim.sensor import DepthSensorModel, SensorFault
from sim.vehicle import AC_ROV, AC_ROV_SENSOR, DepthSensor, Vehicle


class World:
    """Plant, sensor and disturbance schedule sharing one simulated clock."""

    __slots__ = ("_t", "plant", "schedule", "sensor", "start_depth")

    def __init__(self, vehicle: Vehicle = AC_ROV, sensor: DepthSensor = AC_ROV_SENSOR,
                 schedule: DisturbanceSchedule | None = None, faults: Sequence[SensorFault] = (),
                 ops: Ops = SCALAR, n: int | None = None, mass_scale: Any = 1.0, damping_scale: Any = 1.0,
                 buoyancy_scale: Any = 1.0, start_depth: float = 0.0) -> None:
        self.plant = Plant(vehicle, ops, n, mass_scale, damping_scale, buoyancy_scale)
        self.sensor = DepthSensorModel(sensor, ops, n, faults)
        self.schedule = schedule or DisturbanceSchedule()
        self.start_depth = start_depth
        self.reset(0)

    def reset(self, seed: int | Sequence[int] = 0) -> None:
        """Back to t = 0: vehicle still at its start depth, thrusters off, sensor reseeded."""
        self.plant.reset(self.start_depth)
        self.sensor.reset(seed)
        self.schedule.reset()
        self._t = 0.0

    @property
    def t(self) -> float:
        """Simulated time, s."""
        return self._t

    def measure(self) -> Any:
        """The depth sensor's reading at the current time (NaN: no new or no valid reading)."""
        return self.sensor.sample(self._t, self.plant.z)

    def roll_pitch(self) -> tuple[float, float]:
        """Attitude now (what an IMU would give the controller), rad."""
        return self.schedule.roll_pitch(self._t)

    def step(self, u: tuple[Any, Any], dt: float) -> None:
        """Advance ``dt`` seconds with thruster volts ``u`` held."""
        schedule = self.schedule
        if schedule.busy or self._t + dt > schedule.horizon:  # skip the call while nothing changes
            schedule.apply(self.plant, self._t, dt)
        self.plant.step(u[0], u[1], dt)
        self._t += dt
