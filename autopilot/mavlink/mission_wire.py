"""How mission items travel: MISSION_ITEM(_INT) <-> vocabulary MissionItem, results in words.

API::

    item_from_msg(msg) -> MissionItem                  # MISSION_ITEM or MISSION_ITEM_INT
    item_int_msg(item, target, mission_type) -> MISSION_ITEM_INT
    item_float_msg(item, target, mission_type) -> MISSION_ITEM
    result_words(code) -> str                          # "accepted", "invalid param7 (…)"
    REFUSAL_PREFIX                                     # STATUSTEXT that explains a refused upload

MISSION_ITEM_INT carries x/y as integers: degrees·10⁷ in global frames, metres·10⁴ in local
frames, the raw value in MAV_FRAME_MISSION. A non-finite x/y (not representable) goes out as
INT32_MAX, MAVLink's "unused" marker.
"""

from __future__ import annotations

import math

from autopilot.mavlink.wire import Message, Peer, mav
from autopilot.vocabulary.mission import MissionItem

MISSION_TYPE_MISSION = mav.MAV_MISSION_TYPE_MISSION

GLOBAL_FRAMES = frozenset({
    mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_FRAME_GLOBAL_INT,
    mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_FRAME_GLOBAL_TERRAIN_ALT, mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
})
INT32_MAX = 2**31 - 1

#: First words of the STATUSTEXT a vehicle sends with a refusing MISSION_ACK.
REFUSAL_PREFIX = "Mission refused: "


def _scale(frame: int) -> float:
    if frame in GLOBAL_FRAMES:
        return 1e7
    if frame == mav.MAV_FRAME_MISSION:
        return 1.0
    return 1e4


def _to_int(value: float, scale: float) -> int:
    if not math.isfinite(value):
        return INT32_MAX
    return max(-INT32_MAX - 1, min(INT32_MAX, round(value * scale)))


def item_from_msg(msg: Message) -> MissionItem:
    frame = int(msg.frame)
    x, y = float(msg.x), float(msg.y)
    if msg.get_msgId() == mav.MAVLINK_MSG_ID_MISSION_ITEM_INT:
        s = _scale(frame)
        x, y = x / s, y / s
    return MissionItem(seq=int(msg.seq), frame=frame, command=int(msg.command),
                       param1=float(msg.param1), param2=float(msg.param2), param3=float(msg.param3),
                       param4=float(msg.param4), x=x, y=y, z=float(msg.z),
                       autocontinue=int(msg.autocontinue), current=int(msg.current))


def item_int_msg(item: MissionItem, target: Peer, mission_type: int = MISSION_TYPE_MISSION) -> Message:
    s = _scale(item.frame)
    return mav.MAVLink_mission_item_int_message(
        target.sysid, target.compid, item.seq, item.frame, item.command, item.current, item.autocontinue,
        item.param1, item.param2, item.param3, item.param4, _to_int(item.x, s), _to_int(item.y, s), item.z,
        mission_type)


def item_float_msg(item: MissionItem, target: Peer, mission_type: int = MISSION_TYPE_MISSION) -> Message:
    return mav.MAVLink_mission_item_message(
        target.sysid, target.compid, item.seq, item.frame, item.command, item.current, item.autocontinue,
        item.param1, item.param2, item.param3, item.param4, item.x, item.y, item.z, mission_type)


def ack_msg(target: Peer, code: int, mission_type: int = MISSION_TYPE_MISSION) -> Message:
    return mav.MAVLink_mission_ack_message(target.sysid, target.compid, code, mission_type)


def result_words(code: int) -> str:
    """MAV_MISSION_RESULT as words: 'accepted', or the name and pymavlink's description."""
    if code == mav.MAV_MISSION_ACCEPTED:
        return "accepted"
    entry = mav.enums["MAV_MISSION_RESULT"].get(code)
    if entry is None:
        return f"unknown mission result {code}"
    name = entry.name.removeprefix("MAV_MISSION_").replace("_", " ").lower()
    return f"{name} ({entry.description.rstrip('.')})"
