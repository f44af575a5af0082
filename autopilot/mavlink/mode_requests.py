"""Mode changes from ground stations: COMMAND_LONG DO_SET_MODE and the legacy SET_MODE message.

API::

    mode_from_do_set_mode(cmd) -> Mode          # param1 has CUSTOM_MODE_ENABLED, param2 = custom mode
    mode_from_set_mode(msg) -> Mode             # SET_MODE.base_mode / custom_mode
    modes = ModeRequests(request)               # request(mode) -> None if taken, else the reason
    commands.register_all(modes.command_handlers())    # DO_SET_MODE -> COMMAND_ACK
    send(modes.handle(set_mode_msg, now))              # SET_MODE -> COMMAND_ACK(command = 11)

Both raise ValueError with an operator-readable reason for a base mode without the custom-mode
flag or a custom mode this vehicle does not implement. Clients believe the next HEARTBEAT; the
ACK only says whether the request was taken. SET_MODE has no ACK of its own: like ArduPilot we
answer it with a COMMAND_ACK whose ``command`` is the SET_MODE message id (11).
"""

from __future__ import annotations

import math
from collections.abc import Callable

from autopilot.mavlink.commands import Command, CommandReply, Handler, command_ack
from autopilot.mavlink.statustext import Severity, StatusTexts
from autopilot.mavlink.wire import Message, Peer, mav
from autopilot.vocabulary.modes import MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Mode

#: request(mode) -> None when the vehicle takes the mode, else why not (e.g. "no mission loaded").
ModeRequest = Callable[[Mode], "str | None"]


def _mode(base_mode: float, custom_mode: float) -> Mode:
    if not (math.isfinite(base_mode) and math.isfinite(custom_mode)):
        raise ValueError("mode numbers must be finite")
    if not int(base_mode) & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        raise ValueError(f"base mode {int(base_mode)} without the custom-mode flag is not supported")
    if custom_mode != int(custom_mode):
        raise ValueError(f"custom mode {custom_mode:g} is not an integer")
    try:
        return Mode(int(custom_mode))
    except ValueError:
        known = ", ".join(f"{m.name} {m.value}" for m in Mode)
        raise ValueError(f"mode {int(custom_mode)} not supported (modes: {known})") from None


def mode_from_do_set_mode(cmd: Command) -> Mode:
    return _mode(cmd.param(1), cmd.param(2))


def mode_from_set_mode(msg: Message) -> Mode:
    return _mode(float(msg.base_mode), float(msg.custom_mode))


class ModeRequests:
    """Decodes mode requests and hands them to the vehicle's ``request`` callback."""

    handles = frozenset({mav.MAVLINK_MSG_ID_SET_MODE})

    def __init__(self, request: ModeRequest, texts: StatusTexts | None = None) -> None:
        self._request = request
        self.texts = texts or StatusTexts()

    def do_set_mode(self, cmd: Command, now: float) -> CommandReply:
        try:
            mode = mode_from_do_set_mode(cmd)
        except ValueError as err:
            return CommandReply.denied(str(err))
        refusal = self._request(mode)
        return CommandReply.accepted() if refusal is None else CommandReply.denied(f"{mode.name}: {refusal}")

    def command_handlers(self) -> dict[int, Handler]:
        return {mav.MAV_CMD_DO_SET_MODE: self.do_set_mode}

    def handle(self, msg: Message, now: float) -> list[Message]:
        if msg.get_msgId() != mav.MAVLINK_MSG_ID_SET_MODE:
            return []
        source = Peer.of(msg)
        try:
            mode = mode_from_set_mode(msg)
        except ValueError as err:
            return self._answer(source, str(err))
        refusal = self._request(mode)
        return self._answer(source, None if refusal is None else f"{mode.name}: {refusal}")

    def _answer(self, source: Peer, refusal: str | None) -> list[Message]:
        if refusal is None:
            return [command_ack(mav.MAVLINK_MSG_ID_SET_MODE, mav.MAV_RESULT_ACCEPTED, source)]
        return [*self.texts.make(f"SET_MODE: {refusal}", Severity.WARNING),
                command_ack(mav.MAVLINK_MSG_ID_SET_MODE, mav.MAV_RESULT_DENIED, source)]

    def poll(self, now: float) -> list[Message]:
        return []
