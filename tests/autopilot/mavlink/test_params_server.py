"""The vehicle's parameter server, driven with real pymavlink frames."""

from __future__ import annotations

import math

import pytest

from autopilot.mavlink.params_server import ParamServer
from autopilot.mavlink.wire import mav
from autopilot.vocabulary.params import PARAMS, ParamType, defaults

REAL32 = mav.MAV_PARAM_TYPE_REAL32


def param_set(name: str, value: float, ptype: int = REAL32):
    return mav.MAVLink_param_set_message(1, 1, name.encode(), value, ptype)


def values_of(msgs):
    return [m for m in msgs if m.get_type() == "PARAM_VALUE"]


def texts_of(msgs):
    return [m.text for m in msgs if m.get_type() == "STATUSTEXT"]


def test_list_is_paced_and_complete(carry):
    server = ParamServer(per_poll=4)
    [req] = carry([mav.MAVLink_param_request_list_message(1, 1)])
    batches = [server.handle(req, 0.0)]
    while server.listing:
        batches.append(server.poll(0.01 * len(batches)))
    assert all(len(b) <= 4 for b in batches)
    got = values_of(carry([m for b in batches for m in b], 1, 1))
    assert [m.param_index for m in got] == list(range(len(PARAMS)))
    assert {m.param_count for m in got} == {len(PARAMS)}
    table = list(PARAMS.values())
    assert [m.param_id for m in got] == [p.name for p in table]
    assert [m.param_type for m in got] == [int(p.ptype) for p in table]
    for m, p in zip(got, table, strict=True):
        assert m.param_value == pytest.approx(p.default, rel=1e-6)


def test_read_by_name_and_by_index(carry):
    server = ParamServer({"PID_KP": 12.5})
    by_name = carry([mav.MAVLink_param_request_read_message(1, 1, b"PID_KP", -1)])[0]
    index = list(PARAMS).index("PID_KD")
    by_index = carry([mav.MAVLink_param_request_read_message(1, 1, b"", index)])[0]
    [a] = carry(server.handle(by_name, 0.0), 1, 1)
    [b] = carry(server.handle(by_index, 0.0), 1, 1)
    assert (a.param_id, a.param_value) == ("PID_KP", 12.5)
    assert b.param_id == "PID_KD" and b.param_index == index
    unknown = carry([mav.MAVLink_param_request_read_message(1, 1, b"NO_SUCH", -1),
                     mav.MAVLink_param_request_read_message(1, 1, b"", 9999)])
    assert [server.handle(m, 0.0) for m in unknown] == [[], []]


def test_accepted_set_keeps_the_parameter_type_and_notifies(carry):
    server = ParamServer()
    seen: list[tuple[str, float]] = []
    server.add_listener(lambda n, v: seen.append((n, v)))
    # MAVProxy sends every PARAM_SET as REAL32; CTL_TYPE is INT8 and must stay INT8 (C-cast).
    [msg] = carry([param_set("CTL_TYPE", 1.0)])
    [echo] = carry(server.handle(msg, 0.0), 1, 1)
    assert echo.param_id == "CTL_TYPE" and echo.param_type == mav.MAV_PARAM_TYPE_INT8
    assert echo.param_value == 1.0
    assert seen == [("CTL_TYPE", 1.0)] and server.values["CTL_TYPE"] == 1.0 and server.version == 1


def test_float32_rounding_does_not_push_a_bound_out_of_range(carry):
    server = ParamServer()
    minimum = PARAMS["CTL_XFER_TC"].minimum  # 0.01 is not a float32: 0.00999999977...
    [msg] = carry([param_set("CTL_XFER_TC", minimum)])
    [echo] = server.handle(msg, 0.0)
    assert echo.get_type() == "PARAM_VALUE"
    assert server.values["CTL_XFER_TC"] == minimum


@pytest.mark.parametrize(("name", "value", "ptype", "reason_part"), [
    ("PID_KP", math.nan, REAL32, "NaN"),
    ("PID_KP", math.inf, REAL32, "infinite"),
    ("PID_KP", -math.inf, REAL32, "infinite"),
    ("PID_KP", 1e5, REAL32, "out of range"),
    ("L1_WC", 0.0, REAL32, "out of range"),
    ("CTL_TYPE", 1.5, REAL32, "not an integer"),
    ("CTL_TYPE", 7.0, mav.MAV_PARAM_TYPE_INT8, "out of range"),
    ("CTL_TYPE", 1.0, mav.MAV_PARAM_TYPE_UINT8, "sent as UINT8, it is INT8"),
    ("PID_KP", 9.0, mav.MAV_PARAM_TYPE_INT32, "sent as INT32, it is REAL32"),
])
def test_refused_set_answers_the_unchanged_value_and_the_reason(carry, name, value, ptype, reason_part):
    server = ParamServer()
    before = dict(server.values)
    changes: list[str] = []
    server.add_listener(lambda n, v: changes.append(n))
    [msg] = carry([param_set(name, value, ptype)])
    replies = carry(server.handle(msg, 0.0), 1, 1)
    # the reason comes first so that a client has it when the echo arrives
    assert [m.get_type() for m in replies] == ["STATUSTEXT", "PARAM_VALUE"]
    [text], [echo] = texts_of(replies), values_of(replies)
    assert text.startswith(f"{name} refused: ") and reason_part in text
    assert echo.param_id == name and echo.param_value == pytest.approx(before[name])
    assert echo.param_type == int(PARAMS[name].ptype)
    assert dict(server.values) == before and changes == [] and server.version == 0


def test_unknown_name_is_explained_but_not_listed(carry):
    server = ParamServer()
    [msg] = carry([param_set("NO_SUCH_PARAM", 1.0)])
    replies = carry(server.handle(msg, 0.0), 1, 1)
    assert texts_of(replies) == ["NO_SUCH_PARAM refused: unknown parameter"]
    assert values_of(replies) == []


def test_a_failing_listener_is_reported_and_the_value_stays_live(carry):
    server = ParamServer()

    def disk_full(name: str, value: float) -> None:
        raise OSError(28, "No space left on device")

    server.add_listener(disk_full)
    [msg] = carry([param_set("PID_KI", 2.0)])
    replies = carry(server.handle(msg, 0.0), 1, 1)
    assert values_of(replies)[0].param_value == 2.0 and server.values["PID_KI"] == 2.0
    assert any("not saved" in t for t in texts_of(replies))


def test_initial_values_are_validated():
    with pytest.raises(ValueError, match="PID_KP"):
        ParamServer({"PID_KP": -1.0})
    with pytest.raises(ValueError, match="unknown"):
        ParamServer({"BOGUS": 1.0})
    assert ParamServer(defaults()).values["LOOP_RATE_HZ"] == PARAMS["LOOP_RATE_HZ"].default
    assert PARAMS["LOOP_RATE_HZ"].ptype is ParamType.INT16
