"""Hands each decoded message to the machines that handle its id; collects what they send.

API::

    router = Router(sysid=1, compid=1)         # our own ids: messages for others are dropped
    router.add(params_server)                  # any object with .handles, .handle(msg, now), .poll(now)
    router.add(commands, ids={...})            # or an explicit set of message ids
    send(router.handle(msg, now))              # every decoded message
    send(router.poll(now))                     # every tick: all machines' timers

Routing is by numeric message id, never by name. A message whose target_system/target_component
names someone else is not delivered; broadcasts (target 0) and untargeted messages are.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Protocol

from autopilot.mavlink.wire import Message, addressed_to


class Machine(Protocol):
    handles: frozenset[int]

    def handle(self, msg: Message, now: float) -> list[Message]: ...

    def poll(self, now: float) -> list[Message]: ...


class Router:
    def __init__(self, sysid: int, compid: int) -> None:
        self.sysid = sysid
        self.compid = compid
        self._routes: dict[int, list[Machine]] = {}
        self._machines: list[Machine] = []

    def add(self, machine: Machine, ids: Iterable[int] | None = None) -> None:
        for msg_id in (machine.handles if ids is None else ids):
            self._routes.setdefault(msg_id, []).append(machine)
        if all(m is not machine for m in self._machines):
            self._machines.append(machine)

    def handle(self, msg: Message, now: float) -> list[Message]:
        machines = self._routes.get(msg.get_msgId())
        if not machines or not addressed_to(msg, self.sysid, self.compid):
            return []
        out: list[Message] = []
        for machine in machines:
            out.extend(machine.handle(msg, now))
        return out

    def poll(self, now: float) -> list[Message]:
        out: list[Message] = []
        for machine in self._machines:
            out.extend(machine.poll(now))
        return out
