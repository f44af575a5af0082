"""Telemetry scheduler: default rates, SET_MESSAGE_INTERVAL semantics, REQUEST_DATA_STREAM."""

from __future__ import annotations

from collections import Counter

import pytest

from autopilot.mavlink.telemetry import DEFAULT_RATES, TelemetryScheduler
from autopilot.mavlink.wire import mav

ATT = mav.MAVLINK_MSG_ID_ATTITUDE
HB = mav.MAVLINK_MSG_ID_HEARTBEAT


def count_over(sched, seconds, tick=0.01, start=0.0):
    counts: Counter[int] = Counter()
    for i in range(round(seconds / tick)):
        counts.update(sched.due(start + i * tick))
    return counts


def test_default_rates_are_kept():
    counts = count_over(TelemetryScheduler(), 10.0)
    for msg_id, rate in DEFAULT_RATES.items():
        assert counts[msg_id] == pytest.approx(rate * 10.0, abs=1), mav.mavlink_map[msg_id].msgname


def test_interval_zero_restores_default_and_minus_one_turns_off():
    sched = TelemetryScheduler()
    assert sched.set_interval(ATT, 20_000, 0.0) == mav.MAV_RESULT_ACCEPTED  # 50 Hz
    assert count_over(sched, 2.0)[ATT] == pytest.approx(100, abs=1)
    assert sched.set_interval(ATT, -1, 2.0) == mav.MAV_RESULT_ACCEPTED
    assert count_over(sched, 2.0, start=2.0)[ATT] == 0 and sched.interval_us(ATT) == -1
    assert sched.set_interval(ATT, 0, 4.0) == mav.MAV_RESULT_ACCEPTED
    assert count_over(sched, 2.0, start=4.0)[ATT] == pytest.approx(20, abs=1)


def test_rates_are_clamped_and_bad_requests_denied():
    sched = TelemetryScheduler(max_rate_hz=50.0)
    assert sched.set_interval(ATT, 1_000, 0.0) == mav.MAV_RESULT_ACCEPTED  # 1 kHz asked
    assert sched.interval_us(ATT) == 20_000
    assert sched.set_interval(ATT, -5, 0.0) == mav.MAV_RESULT_DENIED
    assert sched.set_interval(mav.MAVLINK_MSG_ID_GPS_RAW_INT, 100_000, 0.0) == mav.MAV_RESULT_DENIED
    assert sched.set_interval(HB, -1, 0.0) == mav.MAV_RESULT_DENIED
    assert sched.interval_us(mav.MAVLINK_MSG_ID_GPS_RAW_INT) == 0


def test_a_long_tick_does_not_cause_a_burst():
    sched = TelemetryScheduler()
    sched.due(0.0)
    assert sched.due(5.0).count(ATT) == 1
    assert ATT not in sched.due(5.05) and ATT in sched.due(5.1)


def test_request_data_stream_as_mavproxy_sends_it(carry):
    sched = TelemetryScheduler()
    [all_4hz] = carry([mav.MAVLink_request_data_stream_message(1, 1, mav.MAV_DATA_STREAM_ALL, 4, 1)])
    sched.handle(all_4hz, 0.0)
    counts = count_over(sched, 5.0)
    assert counts[ATT] == pytest.approx(20, abs=1)
    assert counts[mav.MAVLINK_MSG_ID_VFR_HUD] == pytest.approx(20, abs=1)
    assert counts[HB] == pytest.approx(5, abs=1)  # the heartbeat is not a stream
    [stop] = carry([mav.MAVLink_request_data_stream_message(1, 1, mav.MAV_DATA_STREAM_EXTRA1, 0, 0)])
    sched.handle(stop, 5.0)
    counts = count_over(sched, 5.0, start=5.0)
    assert counts[ATT] == 0 and counts[mav.MAVLINK_MSG_ID_VFR_HUD] == pytest.approx(20, abs=1)
    [ignored] = carry([mav.MAVLink_request_data_stream_message(1, 1, mav.MAV_DATA_STREAM_EXTRA2, 0, 1)])
    sched.handle(ignored, 10.0)
    assert count_over(sched, 5.0, start=10.0)[mav.MAVLINK_MSG_ID_VFR_HUD] == pytest.approx(20, abs=1)
