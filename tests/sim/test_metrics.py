"""Metrics on signals whose answers are known."""

import math

import numpy as np
import pytest

from autopilot.core.trajectory import Trajectory
from autopilot.vocabulary.mission import Waypoint
from sim import metrics

TRAJ = Trajectory([Waypoint(depth=1.0, rate=0.05, hold=40.0), Waypoint(depth=0.5, rate=0.05, hold=30.0)])
T = np.arange(0.0, TRAJ.duration, 0.01)
R, RD = (np.array(v) for v in zip(*(TRAJ.sample(t) for t in T), strict=True))


def shifted(delay):
    return np.array([TRAJ.sample(t - delay)[0] for t in T])


def test_a_delayed_copy_of_the_reference_has_that_lag_and_settling_time():
    z = shifted(3.0)
    m = metrics.compute(T, R, RD, z, np.full(T.size, 1.2), TRAJ)
    assert m["lag_s"] == pytest.approx(3.0, abs=0.011)
    # Enters the 5 % band (0.95 m) when the delayed ramp passes 0.95 m: 19 s + 3 s.
    assert m["settling_time_s"] == pytest.approx(22.0, abs=0.011)
    assert m["overshoot_m"] == 0.0
    # While ramping the error is rate × delay (0.15 m), except in the first 3 s of each of the two
    # ramps (30 s in all), where it grows linearly from 0.
    expected = math.sqrt((24.0 * 0.15**2 + 2.0 * 0.05**2 * 3.0**3 / 3.0) / 30.0)
    assert m["rms_error_ramps_m"] == pytest.approx(expected, rel=1e-3)
    assert m["max_error_m"] == pytest.approx(0.15, abs=1e-9)
    assert m["holding_thrust_n"] == pytest.approx(1.2)


def test_overshoot_is_measured_beyond_the_first_hold_in_the_direction_of_approach():
    z = R.copy()
    hold = (T > 25.0) & (T < 30.0)
    z[hold] += 0.03 * np.sin(np.pi * (T[hold] - 25.0) / 5.0)
    m = metrics.compute(T, R, RD, z, np.zeros(T.size), TRAJ)
    assert m["overshoot_m"] == pytest.approx(0.03, abs=1e-4)
    assert m["lag_s"] == pytest.approx(0.0, abs=0.011)


def test_never_settling_gives_nan():
    z = R * 0.9  # stays 10 % short of the hold depth
    assert math.isnan(metrics.compute(T, R, RD, z, np.zeros(T.size), TRAJ)["settling_time_s"])


def test_recovery_from_a_disturbance_and_a_run_that_does_not_recover():
    z = R.copy()
    after = T >= 30.0
    z[after] += 0.12 * np.exp(-(T[after] - 30.0) / 2.0)  # back within 2 cm after 2 ln 6 = 3.58 s
    z_stuck = R.copy()
    z_stuck[T >= 50.0] += 0.05  # never comes back before the end
    m = metrics.compute(T, R, RD, z, np.zeros(T.size), TRAJ, events=[30.0])
    rec = m["recoveries"][0]
    assert rec["t_s"] == 30.0 and rec["peak_deviation_m"] == pytest.approx(0.12, rel=1e-3)
    assert rec["recovery_s"] == pytest.approx(2.0 * math.log(6.0), abs=0.011)
    m2 = metrics.compute(T, R, RD, z_stuck, np.zeros(T.size), TRAJ, events=[50.0])
    assert math.isnan(m2["recoveries"][0]["recovery_s"])
    assert metrics.summary(m2)["recovery_max_s"] == math.inf


def test_batch_metrics_are_the_single_run_metrics_column_by_column():
    zs = np.stack([shifted(d) for d in (0.5, 2.0, 4.0)], axis=1)
    thrust = np.ones_like(zs)
    batch = metrics.compute(T, R, RD, zs, thrust, TRAJ, events=[60.0])
    for i in range(3):
        single = metrics.compute(T, R, RD, zs[:, i], thrust[:, i], TRAJ, events=[60.0])
        for key in ("settling_time_s", "overshoot_m", "rms_error_m", "rms_error_ramps_m", "lag_s"):
            assert batch[key][i] == pytest.approx(single[key], abs=1e-12)
        assert batch["recoveries"][0]["recovery_s"][i] == pytest.approx(single["recoveries"][0]["recovery_s"])
