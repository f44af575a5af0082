"""Router: delivery by message id and target; one vehicle endpoint assembled from the machines."""

from __future__ import annotations

from autopilot.mavlink.commands import CommandDispatcher
from autopilot.mavlink.mission_server import MissionServer
from autopilot.mavlink.params_server import ParamServer
from autopilot.mavlink.router import Router
from autopilot.mavlink.wire import mav


def vehicle_router():
    router = Router(sysid=1, compid=1)
    router.add(ParamServer(per_poll=5))
    router.add(MissionServer())
    router.add(CommandDispatcher())
    return router


def test_messages_for_another_system_or_component_are_not_delivered(carry):
    router = vehicle_router()
    for target in ((2, 1), (1, 2)):
        [msg] = carry([mav.MAVLink_param_request_read_message(*target, b"PID_KP", -1)])
        assert router.handle(msg, 0.0) == []
    for target in ((1, 1), (1, 0), (0, 0)):
        [msg] = carry([mav.MAVLink_param_request_read_message(*target, b"PID_KP", -1)])
        assert [m.get_type() for m in router.handle(msg, 0.0)] == ["PARAM_VALUE"]


def test_each_message_reaches_its_machine_and_timers_run(carry):
    router = vehicle_router()
    msgs = carry([
        mav.MAVLink_param_request_list_message(1, 1),
        mav.MAVLink_mission_request_list_message(1, 1, 0),
        mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 0),
        mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3),
    ])
    replies = [m.get_type() for msg in msgs for m in router.handle(msg, 0.0)]
    assert replies == ["PARAM_VALUE"] * 5 + ["MISSION_COUNT", "COMMAND_ACK"]
    assert [m.get_type() for m in router.poll(0.01)] == ["PARAM_VALUE"] * 5
