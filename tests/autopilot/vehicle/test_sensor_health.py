"""Depth-sensor validity: NaN and out-of-range readings, silence, stuck values — and no false alarm."""

from __future__ import annotations

import math

from autopilot.vehicle.sensor_health import DepthSensorHealth


def health() -> DepthSensorHealth:
    return DepthSensorHealth((-0.5, 50.0), timeout=0.5, stuck_time=20.0, stuck_force=1.2)


def test_valid_readings_pass_through_and_keep_the_sensor_healthy() -> None:
    h = health()
    assert h.reason(0.0) == "no depth reading yet"
    for k in range(100):
        assert h.update(k * 0.01, 1.0 + 0.001 * k, 1.0) == 1.0 + 0.001 * k
    assert h.healthy(1.0)


def test_out_of_range_and_nan_are_withheld_and_time_out() -> None:
    h = health()
    h.update(0.0, 1.0, 0.0)
    assert math.isnan(h.update(0.01, 400.0, 0.0))
    assert math.isnan(h.update(0.02, math.inf, 0.0))
    assert math.isnan(h.update(0.03, math.nan, 0.0))
    assert h.healthy(0.4)  # short gaps are bridged by the observer
    assert "no valid depth reading" in h.reason(0.6)
    assert "outside the sensor range" in h.reason(0.6)
    assert h.counters.out_of_range == 2


def test_still_water_hover_with_a_noiseless_sensor_is_not_stuck() -> None:
    h = health()
    # One hour at one depth with the (constant) hover thrust: physics, not a fault.
    for k in range(360_000):
        h.update(k * 0.01, 0.6, 1.2 + 1e-9 * (k % 3))
    assert h.healthy(3600.0)


def test_floating_at_the_surface_while_the_controller_pushes_up_is_not_stuck() -> None:
    h = health()
    for k in range(5000):
        h.update(k * 0.01, 0.0, -0.05 * k)  # thrust grows upward: the vehicle is pinned, reading stays 0
    assert h.healthy(50.0)


def test_a_reading_that_does_not_move_while_the_thrust_changes_is_stuck() -> None:
    h = health()
    t = 0.0
    for k in range(2500):
        t = k * 0.01
        force = 1.0 + 2.0 * math.sin(0.5 * t)  # the controller works hard, the value never changes
        used = h.update(t, 0.8, force)
    assert h.stuck
    assert math.isnan(used)
    assert "stuck at 0.8 m" in h.reason(t)
    # A new value clears it.
    assert h.update(t + 0.01, 0.801, 1.0) == 0.801
    assert h.healthy(t + 0.01)
