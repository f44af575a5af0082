"""MAVLink 2 signing: state-changing messages only with a valid, fresh signature."""

from __future__ import annotations

import hashlib

import pytest

from autopilot.mavlink.intake import FrameIntake
from autopilot.mavlink.signing import SIGNING_EPOCH, Signing, key_from_passphrase, signing_timestamp
from autopilot.mavlink.wire import Encoder, mav

NOW = SIGNING_EPOCH + 300_000_000.0  # some time in 2024
KEY = key_from_passphrase("rov-l1 test key")


def param_set():
    return mav.MAVLink_param_set_message(1, 1, b"PID_KP", 9.0, mav.MAV_PARAM_TYPE_REAL32)


def heartbeat():
    return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)


@pytest.fixture
def vehicle():
    return FrameIntake(signing=Signing(KEY))


def test_key_is_mavproxys_sha256_of_the_passphrase():
    assert hashlib.sha256(b"rov-l1 test key").digest() == KEY and len(KEY) == 32
    with pytest.raises(ValueError, match="32 bytes"):
        Signing(b"short")


def test_signed_state_change_is_accepted(vehicle):
    gcs = Encoder(255, 190, signing=Signing(KEY))
    data = gcs.pack(param_set(), NOW)
    assert data[2] & mav.MAVLINK_IFLAG_SIGNED
    [msg] = vehicle.feed(data, NOW)
    assert msg.get_type() == "PARAM_SET" and msg.get_signed()


def test_unsigned_or_wrongly_signed_state_change_is_rejected(vehicle):
    unsigned = Encoder(255, 190).pack(param_set())
    wrong = Encoder(255, 190, signing=Signing(key_from_passphrase("guess"))).pack(param_set(), NOW)
    assert vehicle.feed(unsigned, NOW) == [] and vehicle.feed(wrong, NOW) == []
    assert vehicle.stats.bad_signature == 2 and vehicle.stats.accepted == 0


def test_read_only_traffic_may_stay_unsigned(vehicle):
    plain = Encoder(255, 190)
    msgs = vehicle.feed(plain.pack(heartbeat()) + plain.pack(mav.MAVLink_param_request_list_message(1, 1)), NOW)
    assert [m.get_type() for m in msgs] == ["HEARTBEAT", "PARAM_REQUEST_LIST"]


def test_a_replayed_frame_is_rejected(vehicle):
    gcs = Encoder(255, 190, signing=Signing(KEY))
    data = gcs.pack(param_set(), NOW)
    assert len(vehicle.feed(data, NOW)) == 1
    assert vehicle.feed(data, NOW + 1) == []  # same timestamp again: not newer than the last
    assert len(vehicle.feed(gcs.pack(param_set(), NOW + 1), NOW + 1)) == 1
    assert vehicle.stats.bad_signature == 1


def test_a_stale_timestamp_on_a_new_stream_is_rejected(vehicle):
    old = Encoder(255, 190, signing=Signing(KEY)).pack(param_set(), NOW - 120)
    assert vehicle.feed(old, NOW) == [] and vehicle.stats.bad_signature == 1
    recent = Encoder(254, 190, signing=Signing(KEY)).pack(param_set(), NOW - 30)
    assert len(vehicle.feed(recent, NOW)) == 1


def test_timestamps_count_ten_microseconds_since_2015():
    assert signing_timestamp(SIGNING_EPOCH) == 0
    assert signing_timestamp(SIGNING_EPOCH + 1.5) == 150_000
