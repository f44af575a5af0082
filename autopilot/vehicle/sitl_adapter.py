"""The simulator behind the autopilot's hardware interface (``--sitl``), without importing ``sim``.

:class:`SitlAdapter` wraps any object with the simulator's small surface (``sim.sitl.SitlHardware``):
``read_depth()``, ``write_volts(v1, v2)``, ``advance(dt)`` and optionally ``attitude()`` (roll,
pitch) and ``truth()``. The adapter turns that into :class:`~autopilot.vehicle.hardware.Hardware`: each
:meth:`SitlAdapter.write` holds the volts for one tick and advances the simulated plant by ``dt``,
so the next :meth:`SitlAdapter.read` sees the plant one tick later — the zero-order hold the real
thrusters give. Only ``autopilot/vehicle/cli.py`` (the composition root) builds the simulator.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

from autopilot.vehicle.hardware import Hardware, SensorReading, pressure_from_depth

#: Water temperature reported by the simulated sensor, °C (the paper's pool).
SITL_WATER_C = 20.0


class SimulatedVehicle(Protocol):
    def read_depth(self) -> float: ...

    def write_volts(self, v1: float, v2: float) -> None: ...

    def advance(self, dt: float) -> None: ...


class SitlAdapter(Hardware):
    """Hardware backed by an in-process simulated plant and depth sensor, one tick per write."""

    def __init__(self, sim: SimulatedVehicle, dt: float,
                 depth_range: tuple[float, float] = (-0.5, 300.0)) -> None:
        self.sim = sim
        self.dt = dt
        self.depth_range = depth_range
        self._attitude = getattr(sim, "attitude", None)
        self._truth = getattr(sim, "truth", None)
        self.stopped = False
        self.last_volts = (0.0, 0.0)

    def read(self) -> SensorReading:
        depth = float(self.sim.read_depth())
        roll, pitch = self._attitude() if self._attitude is not None else (0.0, 0.0)
        pressure = pressure_from_depth(depth) if math.isfinite(depth) else math.nan
        return SensorReading(depth, pressure, SITL_WATER_C, float(roll), float(pitch))

    def write(self, volts1: float, volts2: float) -> None:
        self.last_volts = (volts1, volts2)
        self.sim.write_volts(volts1, volts2)
        self.sim.advance(self.dt)

    def stop(self) -> None:
        self.last_volts = (0.0, 0.0)
        self.sim.write_volts(0.0, 0.0)
        self.stopped = True

    def truth(self) -> dict[str, Any] | None:
        return self._truth() if self._truth is not None else None
