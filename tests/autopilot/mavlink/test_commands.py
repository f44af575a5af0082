"""Commands: every COMMAND_LONG / COMMAND_INT acknowledged; version, message requests, modes."""

from __future__ import annotations

import math

import pytest

from autopilot.mavlink.commands import CommandDispatcher, CommandReply
from autopilot.mavlink.message_requests import MessageRequests
from autopilot.mavlink.mode_requests import ModeRequests
from autopilot.mavlink.statustext import StatusTextJoiner
from autopilot.mavlink.telemetry import TelemetryScheduler
from autopilot.mavlink.version import autopilot_version, encode_version
from autopilot.mavlink.wire import mav
from autopilot.vocabulary.modes import Mode


def long(command, *params, target=(1, 1)):
    p = [*params, 0, 0, 0, 0, 0, 0, 0][:7]
    return mav.MAVLink_command_long_message(*target, command, 0, *p)


def answer(carry, dispatcher, msg, now=0.0):
    """The vehicle's replies as decoded frames, a chunked STATUSTEXT joined into one message."""
    [decoded] = carry([msg])
    return joined(carry(dispatcher.handle(decoded, now), 1, 1))


class Text:
    def __init__(self, text):
        self.text = text


def joined(replies):
    joiner = StatusTextJoiner()
    out = []
    for m in replies:
        if m.get_type() != "STATUSTEXT":
            out.append(m)
        elif (text := joiner.feed(m)) is not None:
            out.append(Text(text))
    return out


def test_unregistered_command_is_answered_unsupported(carry):
    replies = answer(carry, CommandDispatcher(), long(mav.MAV_CMD_NAV_TAKEOFF))
    [ack] = replies
    assert ack.get_type() == "COMMAND_ACK" and ack.command == mav.MAV_CMD_NAV_TAKEOFF
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED
    assert (ack.target_system, ack.target_component) == (255, 190)


def test_denied_and_failed_carry_a_reason_and_command_int_is_handled(carry):
    d = CommandDispatcher()
    d.register(mav.MAV_CMD_COMPONENT_ARM_DISARM, lambda cmd, now: CommandReply.denied("depth sensor not healthy"))

    def broken(cmd, now):
        raise ZeroDivisionError("bug")

    d.register(mav.MAV_CMD_DO_SET_HOME, broken)
    text, ack = answer(carry, d, long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1))
    assert text.text == "COMPONENT_ARM_DISARM: depth sensor not healthy"
    assert ack.result == mav.MAV_RESULT_DENIED
    cmd_int = mav.MAVLink_command_int_message(1, 1, 0, mav.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 0, 0, 0, 0, 0)
    text, ack = answer(carry, d, cmd_int)
    assert ack.result == mav.MAV_RESULT_FAILED and "ZeroDivisionError: bug" in text.text
    with pytest.raises(ValueError, match="already registered"):
        d.register(mav.MAV_CMD_DO_SET_HOME, broken)


def test_command_int_params_are_normalised(carry):
    d = CommandDispatcher()
    seen = []
    d.register(mav.MAV_CMD_DO_REPOSITION, lambda cmd, now: (seen.append(cmd), CommandReply.accepted())[1])
    msg = mav.MAVLink_command_int_message(1, 1, 6, mav.MAV_CMD_DO_REPOSITION, 0, 0, 1, 2, 3, 4, 473977419, 85455938,
                                          -0.5)
    [ack] = answer(carry, d, msg)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    [cmd] = seen
    assert cmd.params == (1, 2, 3, 4, 473977419, 85455938, -0.5) and cmd.frame == 6 and cmd.source.sysid == 255


@pytest.fixture
def vehicle_commands():
    d = CommandDispatcher()
    sched = TelemetryScheduler()
    requests = MessageRequests({mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION: lambda cmd: [autopilot_version("1.2.3")]},
                               sched)
    d.register_all(requests.command_handlers())
    d.register_all(sched.command_handlers())
    return d, sched


@pytest.mark.parametrize("request_msg", [
    long(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION),
    long(mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1),
])
def test_autopilot_version_both_ways(carry, vehicle_commands, request_msg):
    d, _ = vehicle_commands
    ack, version = answer(carry, d, request_msg)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    assert version.get_type() == "AUTOPILOT_VERSION"
    caps = version.capabilities
    for bit in (mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2, mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT,
                mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT, mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST):
        assert caps & bit
    assert not caps & mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    assert version.flight_sw_version == encode_version("1.2.3") == 0x010203FF


def test_request_message_of_telemetry_is_a_one_shot(carry, vehicle_commands):
    d, sched = vehicle_commands
    sched.set_interval(mav.MAVLINK_MSG_ID_ATTITUDE, -1, 0.0)
    sched.due(0.0)
    [ack] = answer(carry, d, long(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_ATTITUDE))
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    assert mav.MAVLINK_MSG_ID_ATTITUDE in sched.due(0.001)
    assert mav.MAVLINK_MSG_ID_ATTITUDE not in sched.due(5.0)
    text, ack = answer(carry, d, long(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_GPS_RAW_INT))
    assert ack.result == mav.MAV_RESULT_DENIED and "not available" in text.text


def test_set_and_get_message_interval_commands(carry, vehicle_commands):
    d, sched = vehicle_commands
    [ack] = answer(carry, d, long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE, 40_000))
    assert ack.result == mav.MAV_RESULT_ACCEPTED and sched.interval_us(mav.MAVLINK_MSG_ID_ATTITUDE) == 40_000
    ack, interval = answer(carry, d, long(mav.MAV_CMD_GET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE))
    assert interval.get_type() == "MESSAGE_INTERVAL" and interval.interval_us == 40_000
    text, ack = answer(carry, d, long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_HEARTBEAT, -1))
    assert ack.result == mav.MAV_RESULT_DENIED and "cannot be set" in text.text


class Vehicle:
    def __init__(self):
        self.mode = Mode.MANUAL
        self.mission_loaded = False

    def request(self, mode):
        if mode is Mode.AUTO and not self.mission_loaded:
            return "no mission loaded"
        self.mode = mode
        return None


@pytest.fixture
def modes():
    vehicle = Vehicle()
    requests = ModeRequests(vehicle.request)
    d = CommandDispatcher()
    d.register_all(requests.command_handlers())
    return vehicle, requests, d


def test_do_set_mode_as_mavproxy_and_qgc_send_it(carry, modes):
    vehicle, _, d = modes
    [ack] = answer(carry, d, long(mav.MAV_CMD_DO_SET_MODE, 1, Mode.ALT_HOLD))
    assert ack.result == mav.MAV_RESULT_ACCEPTED and vehicle.mode is Mode.ALT_HOLD
    # QGC also sets the armed flag in the base mode
    [ack] = answer(carry, d, long(mav.MAV_CMD_DO_SET_MODE, 1 | 128, Mode.SURFACE))
    assert ack.result == mav.MAV_RESULT_ACCEPTED and vehicle.mode is Mode.SURFACE


@pytest.mark.parametrize(("params", "reason"), [
    ((0, Mode.AUTO), "custom-mode flag"),
    ((1, 7), "mode 7 not supported"),
    ((1, 2.5), "not an integer"),
    ((1, math.nan), "finite"),
    ((1, Mode.AUTO), "AUTO: no mission loaded"),
])
def test_do_set_mode_refusals_are_explained(carry, modes, params, reason):
    vehicle, _, d = modes
    text, ack = answer(carry, d, long(mav.MAV_CMD_DO_SET_MODE, *params))
    assert ack.result == mav.MAV_RESULT_DENIED and reason in text.text and vehicle.mode is Mode.MANUAL


def test_legacy_set_mode(carry, modes):
    vehicle, requests, _ = modes
    [msg] = carry([mav.MAVLink_set_mode_message(1, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Mode.GUIDED)])
    [ack] = carry(requests.handle(msg, 0.0), 1, 1)
    assert ack.command == mav.MAVLINK_MSG_ID_SET_MODE and ack.result == mav.MAV_RESULT_ACCEPTED
    assert vehicle.mode is Mode.GUIDED
    [msg] = carry([mav.MAVLink_set_mode_message(1, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 16)])
    text, ack = joined(carry(requests.handle(msg, 0.0), 1, 1))
    assert ack.result == mav.MAV_RESULT_DENIED and "mode 16 not supported" in text.text
