"""SitlHardware: the interface the autopilot drives."""

import math

import jsonschema
import pytest

from autopilot.vocabulary.topics import TOPIC_TRUTH, topic
from sim.sitl import SitlHardware


def test_one_reading_per_conversion_then_nan_until_the_next():
    hw = SitlHardware()
    assert math.isfinite(hw.read_depth())
    assert math.isnan(hw.read_depth())  # nothing new at the same instant
    hw.advance(0.01)
    assert math.isfinite(hw.read_depth())


def test_a_long_advance_is_sub_stepped_like_many_short_ones():
    a, b = SitlHardware(seed=3), SitlHardware(seed=3)
    a.write_volts(6.0, 6.0)
    b.write_volts(6.0, 6.0)
    a.advance(0.5)
    for _ in range(50):
        b.advance(0.01)
    assert a.truth()["z"] == pytest.approx(b.truth()["z"], abs=1e-12)
    assert a.time_s == pytest.approx(0.5) and a.truth()["z"] > 0.0


def test_volts_are_held_between_writes_and_bad_values_are_refused():
    hw = SitlHardware()
    hw.write_volts(3.0, -1.0)
    hw.advance(0.1)
    assert hw.volts == (3.0, -1.0)
    with pytest.raises(ValueError, match="finite"):
        hw.write_volts(float("nan"), 0.0)
    with pytest.raises(ValueError, match="dt"):
        hw.advance(-0.01)
    assert hw.volts == (3.0, -1.0)


def test_truth_is_a_valid_sitl_truth_log_payload():
    hw = SitlHardware("paper-disturbance")
    hw.advance(1.0)
    jsonschema.validate(hw.truth(), topic(TOPIC_TRUTH).schema)


def test_scenario_disturbances_act_on_the_sitl_clock():
    hw = SitlHardware("paper-disturbance")  # first impact: +6 cm at t = 55 s; floating at the surface
    hw.advance(54.99)
    z_before = hw.truth()["z"]
    hw.advance(0.02)
    assert hw.truth()["z"] - z_before > 0.05
