"""The depth sensor: rate, resolution, noise, bias, delay, faults, determinism."""

import math

import numpy as np
import pytest

from autopilot.core.ops import ARRAY
from sim.sensor import DepthSensorModel, SensorFault
from sim.vehicle import DepthSensor

QUIET = DepthSensor(noise_m=0.0, resolution_m=0.0)


def readings(sensor, depth_of_t, seconds=2.0, dt=0.01):
    return [(k * dt, sensor.sample(k * dt, depth_of_t(k * dt))) for k in range(round(seconds / dt))]


def test_a_slower_sensor_gives_nan_between_conversions():
    s = DepthSensorModel(DepthSensor(rate_hz=25.0, noise_m=0.0, resolution_m=0.0))
    ys = [y for _, y in readings(s, lambda t: 1.0, seconds=1.0)]
    valid = [y for y in ys if not math.isnan(y)]
    assert len(valid) == 25 and valid == [1.0] * 25
    assert all(math.isnan(y) for y in ys[1:4])  # 100 Hz polling, one conversion every 4th tick


def test_readings_are_quantized_to_the_resolution():
    s = DepthSensorModel(DepthSensor(resolution_m=0.002, noise_m=0.0))
    for depth in (0.1234, 0.5, 0.77777):
        s.reset(0)
        y = s.sample(0.0, depth)
        assert y == pytest.approx(round(depth / 0.002) * 0.002, abs=1e-12)
        assert abs(y - depth) <= 0.001 + 1e-12


def test_noise_has_the_specified_spread_and_the_bias_shifts_the_mean():
    s = DepthSensorModel(DepthSensor(noise_m=0.003, resolution_m=0.0, bias_m=0.02))
    y = np.array([v for _, v in readings(s, lambda t: 1.0, seconds=100.0)])
    assert y.std() == pytest.approx(0.003, rel=0.05)
    assert y.mean() == pytest.approx(1.02, abs=3 * 0.003 / math.sqrt(y.size))


def test_delay_reports_the_depth_of_earlier_conversions():
    s = DepthSensorModel(DepthSensor(noise_m=0.0, resolution_m=0.0, delay_s=0.05))
    out = readings(s, lambda t: t, seconds=1.0)
    for t, y in out[10:]:
        assert y == pytest.approx(t - 0.05, abs=1e-12)


def test_faults_nan_stuck_and_spike():
    faults = [SensorFault("nan", 0.2, duration_s=0.1), SensorFault("stuck", 0.5, duration_s=0.2),
              SensorFault("spike", 0.9, amplitude_m=0.5)]
    s = DepthSensorModel(QUIET, faults=faults)
    out = dict((round(t, 2), y) for t, y in readings(s, lambda t: t, seconds=1.2))
    assert all(math.isnan(out[t]) for t in (0.2, 0.25, 0.29)) and out[0.3] == pytest.approx(0.3)
    stuck = {out[t] for t in (0.5, 0.55, 0.6, 0.69)}
    assert stuck == {out[0.49]} and out[0.7] == pytest.approx(0.7)  # bit-identical while stuck
    assert out[0.9] == pytest.approx(1.4) and out[0.91] == pytest.approx(0.91)  # one reading off


def test_same_seed_same_noise_other_seed_other_noise():
    def noise(seed):
        s = DepthSensorModel()
        s.reset(seed)
        return [y for _, y in readings(s, lambda t: 0.5)]

    assert noise(7) == noise(7)
    assert noise(7) != noise(8)


def test_batch_run_i_sees_the_noise_of_a_single_run_with_seed_i():
    batch = DepthSensorModel(ops=ARRAY, n=3)
    batch.reset([11, 12, 13])
    rows = [batch.sample(k * 0.01, np.full(3, 0.5)) for k in range(3000)]  # across noise blocks
    for i, seed in enumerate((11, 12, 13)):
        single = DepthSensorModel()
        single.reset(seed)
        assert [r[i] for r in rows] == [single.sample(k * 0.01, 0.5) for k in range(3000)]
