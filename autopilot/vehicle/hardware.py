"""The hardware interface of the loop: one depth sensor, two vertical thrusters, an attitude source.

The loop talks to nothing else. Per tick it calls :meth:`Hardware.read` once, then
:meth:`Hardware.write` once with the volts of that tick; :meth:`Hardware.stop` puts the thrusters at
zero and releases the device (called on disarm-at-exit, on signals and on errors). A real vehicle
implements this over its sensor and motor drivers; ``--sitl`` plugs the simulator in through
:class:`autopilot.vehicle.sitl_adapter.SitlAdapter`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

#: Sea-level standard atmosphere, Pa: a depth sensor reads this at the surface.
P_ATMOSPHERE = 101_325.0
#: Fresh water density, kg/m³ (the paper's pool), and standard gravity, m/s².
RHO_FRESH = 1000.0
G = 9.80665


@dataclass(frozen=True, slots=True)
class SensorReading:
    """What the sensors gave for one tick.

    ``depth`` is NaN when no new valid conversion arrived this tick (the observer coasts over it).
    ``pressure`` (Pa, absolute) and ``temperature`` (°C) are the raw values behind the depth, for
    SCALED_PRESSURE2; NaN when the device does not report them.
    """

    depth: float
    pressure: float = math.nan
    temperature: float = math.nan
    roll: float = 0.0
    pitch: float = 0.0


def pressure_from_depth(depth: float, rho: float = RHO_FRESH) -> float:
    """Absolute pressure (Pa) at ``depth`` m below the surface: p = p_atm + ρ g z."""
    return P_ATMOSPHERE + rho * G * depth


class Hardware(ABC):
    """What the fixed-rate loop needs from a vehicle."""

    #: The depth range (m) the sensor can measure; readings outside it are invalid.
    depth_range: tuple[float, float] = (-0.5, 300.0)

    @abstractmethod
    def read(self) -> SensorReading:
        """The sensor values of this tick (never blocks longer than a conversion read)."""

    @abstractmethod
    def write(self, volts1: float, volts2: float) -> None:
        """Command the two thrusters (volts, already clipped to THR_VMAX by the allocation)."""

    @abstractmethod
    def stop(self) -> None:
        """Thrusters to zero; safe to call more than once."""

    def truth(self) -> dict[str, Any] | None:
        """The true state behind the sensors (simulators only, for the /sitl/truth log); None otherwise."""
        return None
