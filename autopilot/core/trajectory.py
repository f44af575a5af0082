"""Depth reference generator: waypoints (depth, vertical rate, hold) → r(t), ṙ(t).

Legs are straight ramps at the waypoint's rate followed by a hold, as in the experiment of
section V.A; after the last hold the reference stays at the last depth.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass

from autopilot.vocabulary.mission import Waypoint, paper_trajectory


@dataclass(frozen=True)
class Segment:
    t0: float
    t1: float
    r0: float
    rate: float  # signed, m/s


class Trajectory:
    """Piecewise-linear depth reference starting at ``start_depth`` at t = 0."""

    def __init__(self, waypoints: Sequence[Waypoint], start_depth: float = 0.0) -> None:
        segments: list[Segment] = []
        t, depth = 0.0, start_depth
        for i, wp in enumerate(waypoints):
            if not wp.rate > 0.0:
                raise ValueError(f"waypoint {i}: vertical rate must be positive, got {wp.rate!r}")
            if not wp.hold >= 0.0:
                raise ValueError(f"waypoint {i}: hold must be ≥ 0, got {wp.hold!r}")
            if not wp.depth >= 0.0:
                raise ValueError(f"waypoint {i}: depth must be ≥ 0 (positive down), got {wp.depth!r}")
            dz = wp.depth - depth
            duration = abs(dz) / wp.rate
            if duration > 0.0:
                segments.append(Segment(t, t + duration, depth, dz / duration))
            t += duration
            if wp.hold > 0.0:
                segments.append(Segment(t, t + wp.hold, wp.depth, 0.0))
            t += wp.hold
            depth = wp.depth
        self.waypoints = tuple(waypoints)
        self.segments = tuple(segments)
        self.duration = t
        self.final_depth = depth
        self.start_depth = start_depth
        self._starts = [s.t0 for s in segments]
        # Time at which each waypoint's depth is reached (end of its ramp), for MISSION_ITEM_REACHED.
        self.reached_times: list[float] = []
        t, depth = 0.0, start_depth
        for wp in waypoints:
            t += abs(wp.depth - depth) / wp.rate
            self.reached_times.append(t)
            t += wp.hold
            depth = wp.depth

    @classmethod
    def paper(cls) -> Trajectory:
        """The profile of section V.A (ERRATA note 8)."""
        return cls(paper_trajectory())

    def sample(self, t: float) -> tuple[float, float]:
        """(r, ṙ) at time ``t`` since the trajectory's start."""
        if not self.segments or t <= 0.0:
            return (self.start_depth if t <= 0.0 or not self.segments else self.final_depth), 0.0
        if t >= self.duration:
            return self.final_depth, 0.0
        s = self.segments[bisect.bisect_right(self._starts, t) - 1]
        return s.r0 + s.rate * (t - s.t0), s.rate

    def leg_at(self, t: float) -> int:
        """Index of the waypoint being flown at time t (len(waypoints) once finished)."""
        ends = [rt + wp.hold for rt, wp in zip(self.reached_times, self.waypoints, strict=True)]
        return bisect.bisect_right(ends, t)

    def moving(self, t: float) -> bool:
        """True while the reference is ramping."""
        return self.sample(t)[1] != 0.0
