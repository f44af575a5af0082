"""Depth-sensor validity: NaN, out of range, silent, stuck — clock-free, one call per tick.

A reading is *usable* when it is finite and inside the sensor's range; an unusable reading reaches
the controller as NaN (the observer coasts over it). The sensor is *unhealthy* when

* no usable reading arrived for ``timeout`` seconds (FS_SENS_TIMEOUT), or
* it is **stuck**: the usable readings stayed bit-identical for ``stuck_time`` seconds
  (FS_STUCK_TIME) *while the thrust changed* by at least ``stuck_force`` newtons.

Why "while the thrust changed" and not "while thrust is applied": a vehicle holding depth in
perfectly still water needs a constant thrust (its buoyancy) and a noiseless sensor then reads the
same value for ever — that is physics, not a fault. A change of thrust, on the other hand, moves
the vehicle (a 1 N change on the AC-ROV gives about 0.2 m/s terminal speed, a millimetre in
milliseconds), so an unchanging reading through it cannot be true. At the surface the vehicle is
pinned by its buoyancy, so there only a *downward* increase of thrust counts.

While stuck, readings are withheld from the controller (NaN) until the value changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Readings at or above this depth (m) are "at the surface", where the vehicle may be pinned.
SURFACE_BAND = 0.05


@dataclass
class SensorCounters:
    """Why readings were not used, cumulative."""

    missing: int = 0  #: NaN: no new conversion this tick
    out_of_range: int = 0
    stuck_events: int = 0


class DepthSensorHealth:
    """Judges each reading; ``healthy``/``reason`` say whether the loop may trust the sensor."""

    def __init__(self, depth_range: tuple[float, float], timeout: float, stuck_time: float,
                 stuck_force: float) -> None:
        self.depth_range = depth_range
        self.timeout = timeout
        self.stuck_time = stuck_time
        self.stuck_force = stuck_force
        self.counters = SensorCounters()
        self._last_valid_t: float | None = None
        self._last_value: float | None = None
        self._same_since = 0.0
        self._f_first = 0.0
        self._f_min = 0.0
        self._f_max = 0.0
        self._stuck = False
        self._last_bad = ""

    def configure(self, timeout: float, stuck_time: float, stuck_force: float) -> None:
        self.timeout, self.stuck_time, self.stuck_force = timeout, stuck_time, stuck_force

    def update(self, t: float, depth: float, force: float) -> float:
        """Judge the reading of tick time ``t`` given the thrust ``force`` (N, positive down) applied
        over the previous tick; return the depth the controller may use (NaN when not usable)."""
        if math.isnan(depth):
            self.counters.missing += 1
            return math.nan
        lo, hi = self.depth_range
        if not (lo <= depth <= hi):  # also catches ±inf
            self.counters.out_of_range += 1
            self._last_bad = f"depth reading {depth:g} m outside the sensor range [{lo:g}, {hi:g}]"
            return math.nan
        if depth != self._last_value:
            self._last_value = depth
            self._same_since = t
            self._f_first = self._f_min = self._f_max = force
            self._stuck = False
            self._last_valid_t = t
            return depth
        # The same value again: track how much the thrust moved meanwhile.
        if force < self._f_min:
            self._f_min = force
        if force > self._f_max:
            self._f_max = force
        if not self._stuck and t - self._same_since >= self.stuck_time:
            change = (self._f_max - self._f_first) if depth <= SURFACE_BAND else (self._f_max - self._f_min)
            if change >= self.stuck_force:
                self._stuck = True
                self.counters.stuck_events += 1
        if self._stuck:
            return math.nan
        self._last_valid_t = t
        return depth

    # --- verdict -----------------------------------------------------------------------------

    def reason(self, t: float) -> str:
        """Why the sensor is not trusted at time ``t``, or "" when it is."""
        if self._stuck:
            return (f"depth sensor stuck at {self._last_value:g} m for {t - self._same_since:.1f} s "
                    f"while thrust changed by {self._f_max - self._f_min:.2f} N")
        if self._last_valid_t is None:
            return self._last_bad or "no depth reading yet"
        age = t - self._last_valid_t
        if age > self.timeout:
            detail = f" ({self._last_bad})" if self._last_bad else ""
            return f"no valid depth reading for {age:.2f} s{detail}"
        return ""

    def healthy(self, t: float) -> bool:
        return not self.reason(t)

    @property
    def stuck(self) -> bool:
        return self._stuck

    @property
    def last_valid(self) -> float | None:
        """The last usable reading (m), None before the first."""
        return self._last_value if self._last_valid_t is not None else None
