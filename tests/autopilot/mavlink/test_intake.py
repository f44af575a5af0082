"""Defensive frame intake: bad frames are counted and dropped, never raised, never delivered."""

from __future__ import annotations

import math
import random
import struct

import pytest

from autopilot.mavlink.intake import FrameIntake
from autopilot.mavlink.wire import Encoder, mav


def heartbeat():
    return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)


def frame(msg, sysid=255, compid=190):
    return Encoder(sysid, compid).pack(msg)


def types(msgs):
    return [m.get_type() for m in msgs]


def test_garbage_between_frames_is_skipped():
    intake = FrameIntake()
    data = frame(heartbeat()) + b"\x01\x02hello garbage\x00" + frame(heartbeat())
    assert types(intake.feed(data)) == ["HEARTBEAT", "HEARTBEAT"]
    assert intake.stats.garbage == 1 and intake.stats.accepted == 2


def test_bad_crc_is_dropped_and_the_next_frame_decodes():
    intake = FrameIntake()
    bad = bytearray(frame(heartbeat()))
    bad[-1] ^= 0xFF
    assert intake.feed(bytes(bad)) == []
    assert types(intake.feed(frame(heartbeat()))) == ["HEARTBEAT"]
    assert intake.stats.bad_crc == 1 and "CRC" in intake.stats.last_reason


def test_truncated_datagram_does_not_swallow_the_next_one():
    intake = FrameIntake()
    good = frame(mav.MAVLink_param_request_list_message(1, 1))
    assert intake.feed(good[:-4]) == []
    assert intake.stats.truncated == 1
    assert types(intake.feed(good)) == ["PARAM_REQUEST_LIST"]


def test_a_byte_stream_may_split_frames_anywhere():
    intake = FrameIntake()
    data = frame(heartbeat()) + frame(mav.MAVLink_param_request_list_message(1, 1))
    out = []
    for i in range(0, len(data), 5):
        out += intake.feed(data[i:i + 5], datagram=False)
    assert types(out) == ["HEARTBEAT", "PARAM_REQUEST_LIST"] and intake.stats.dropped == 0


def _v2_frame(msg_id: int, payload: bytes, incompat: int = 0) -> bytes:
    header = struct.pack("<BBBBBBBHB", 0xFD, len(payload), incompat, 0, 0, 255, 190, msg_id & 0xFFFF, msg_id >> 16)
    return header + payload + b"\x00\x00"


def test_unknown_message_id_and_bad_flags_are_counted():
    intake = FrameIntake()
    assert intake.feed(_v2_frame(60_000, b"\x01\x02\x03")) == []
    assert intake.stats.unknown_id == 1
    assert intake.feed(_v2_frame(0, b"\x00" * 9, incompat=0x80)) == []
    assert intake.stats.malformed == 1


@pytest.mark.parametrize(("msg", "why"), [
    (mav.MAVLink_manual_control_message(1, 5000, 0, 500, 0, 0), "x = 5000"),
    (mav.MAVLink_set_position_target_local_ned_message(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 0b110111111000,
                                                       0, 0, math.nan, 0, 0, 0, 0, 0, 0, 0, 0), "z is nan"),
    (mav.MAVLink_set_position_target_local_ned_message(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 0b110111111000,
                                                       0, 0, 1e6, 0, 0, 0, 0, 0, 0, 0, 0), "beyond"),
])
def test_absurd_values_are_dropped(msg, why):
    intake = FrameIntake()
    assert intake.feed(frame(msg)) == []
    assert intake.stats.absurd == 1 and why in intake.stats.last_reason


def test_plausible_and_protocol_answered_values_pass():
    intake = FrameIntake()
    # A NaN parameter value must reach the parameter server, which refuses it with a reason.
    nan_set = mav.MAVLink_param_set_message(1, 1, b"PID_KP", math.nan, mav.MAV_PARAM_TYPE_REAL32)
    # A set-point with NaN only in ignored fields (velocity, acceleration, yaw masked off) is fine.
    depth_only = mav.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 0b110111111000, 0, 0, 1.5, math.nan, 0, 0, 0, 0, 0, math.nan, 0)
    sticks = mav.MAVLink_manual_control_message(1, 32767, 32767, 500, 0, 0)
    assert types(intake.feed(frame(nan_set) + frame(depth_only) + frame(sticks))) == [
        "PARAM_SET", "SET_POSITION_TARGET_LOCAL_NED", "MANUAL_CONTROL"]
    assert intake.stats.dropped == 0


def test_fuzzed_frames_never_raise_and_never_deliver_a_corrupted_message():
    rng = random.Random(7)
    intake = FrameIntake()
    enc = Encoder(255, 190)
    originals = [mav.MAVLink_param_set_message(1, 1, b"PID_KP", 1.0 + i, mav.MAV_PARAM_TYPE_REAL32)
                 for i in range(2000)]
    delivered = []
    for msg in originals:
        data = bytearray(enc.pack(msg))
        for _ in range(rng.randint(0, 3)):
            data[rng.randrange(len(data))] = rng.randrange(256)
        if rng.random() < 0.2:
            data = data[: rng.randrange(len(data))]
        delivered += intake.feed(bytes(data))
    burst = bytes(rng.randrange(256) for _ in range(50_000))
    intake.feed(burst)
    after = intake.feed(enc.pack(heartbeat()))
    assert types(after) == ["HEARTBEAT"]  # the link is unbroken after a burst of garbage
    values = {1.0 + i for i in range(2000)}
    for m in delivered:  # whatever got through is a message that was really sent (CRC held)
        assert m.get_type() != "PARAM_SET" or (m.param_id == "PID_KP" and m.param_value in values)
    s = intake.stats
    assert s.dropped > 100 and s.accepted >= len(delivered)
