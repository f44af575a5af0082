"""The SITL "hardware" the autopilot process drives with ``--sitl``: plant + depth sensor, in-process.

The autopilot's fixed-rate loop owns the clock and calls, every tick::

    y = hw.read_depth()            # the depth sensor
    hw.write_volts(v1, v2)         # the two vertical thrusters
    hw.advance(dt)                 # let simulated time catch up with the loop (dt = its period)

so the same loop runs paced by the wall clock (the autopilot) or as fast as possible (tests).
The class has no clock, thread or socket of its own; it is deterministic for a given seed and a
given sequence of calls.
"""

from __future__ import annotations

import math
from typing import Any

from sim.scenario import Scenario
from sim.scenario import load as load_scenario
from sim.world import World


class SitlHardware:
    """Simulated AC-ROV behind the autopilot's hardware interface.

    Interface (what the autopilot uses):

    * ``read_depth() -> float``: the depth sensor's newest reading in metres, positive down, taken
      since the previous call; ``NaN`` when there is none (no conversion due yet, or a sensor
      fault). Call it once per loop tick: the controller's observer coasts over a NaN.
    * ``write_volts(v1, v2) -> None``: thruster 1 and 2 voltage commands, held until the next
      write. The plant clips them to its supply voltage and applies the dead-band and lag.
    * ``advance(dt) -> None``: move simulated time forward by ``dt`` seconds (sub-stepped at
      ``max_step`` or finer, so a late tick is integrated as accurately as a regular one).

    Also: ``attitude() -> (roll, pitch)`` in rad (an IMU), ``time_s`` (simulated time),
    ``truth() -> dict`` (the ``/sitl/truth`` log payload), ``reset(seed)``.

    Built from a scenario (its plant, sensor and disturbances act on the simulated clock; its
    trajectory and controller settings are ignored here: the autopilot gets its mission over
    MAVLink), or with no scenario: the shipped vehicle in still water, floating at the surface.
    """

    def __init__(self, scenario: Scenario | str | None = None, seed: int | None = None,
                 max_step: float = 0.01) -> None:
        if isinstance(scenario, str):
            scenario = load_scenario(scenario)
        if not max_step > 0.0:
            raise ValueError(f"max_step must be > 0, got {max_step!r}")
        self.scenario = scenario
        self.max_step = max_step
        if scenario is None:
            self.world = World()
            self._seed = 0 if seed is None else seed
        else:
            self.world = World(scenario.vehicle, scenario.sensor, scenario.schedule(), scenario.faults,
                               start_depth=scenario.start_depth_m)
            self._seed = scenario.seed if seed is None else seed
        self.reset(self._seed)

    def reset(self, seed: int | None = None) -> None:
        """Back to t = 0 (vehicle at its start depth, thrusters off)."""
        self.world.reset(self._seed if seed is None else seed)
        self._volts = (0.0, 0.0)

    # --- the hardware interface ----------------------------------------------------------------
    def read_depth(self) -> float:
        return float(self.world.measure())

    def write_volts(self, v1: float, v2: float) -> None:
        if not (math.isfinite(v1) and math.isfinite(v2)):
            raise ValueError(f"thruster command must be finite, got ({v1!r}, {v2!r})")
        self._volts = (float(v1), float(v2))

    def advance(self, dt: float) -> None:
        if not dt >= 0.0 or not math.isfinite(dt):
            raise ValueError(f"dt must be a finite number ≥ 0, got {dt!r}")
        n = max(1, math.ceil(dt / self.max_step - 1e-9)) if dt > 0.0 else 0
        for _ in range(n):
            self.world.step(self._volts, dt / n)

    # --- extras --------------------------------------------------------------------------------
    def attitude(self) -> tuple[float, float]:
        return self.world.roll_pitch()

    @property
    def time_s(self) -> float:
        return self.world.t

    @property
    def volts(self) -> tuple[float, float]:
        return self._volts

    def truth(self) -> dict[str, Any]:
        """The plant's true state, as the ``/sitl/truth`` payload of ``autopilot.vocabulary.topics``."""
        p = self.world.plant
        return {"t_sim": self.world.t, "z": p.z, "w": p.depth_rate, "thrust1": p.f1, "thrust2": p.f2,
                "disturbance_force": p.f_ext, "buoyancy": -(p.buoy + p.buoyancy_delta), "current": p.current}
