"""Ground-station side of the parameter protocol: fetch the whole list, set with confirmation.

API::

    client = ParamClient(target_sysid=1, target_compid=1, retry_interval=0.5, timeout=5.0)
    send(client.fetch_all(now))          # PARAM_REQUEST_LIST
    send(client.set("PID_KP", 9.5, now)) # PARAM_SET with the parameter's own type
    send(client.read("PID_KP", now))     # one PARAM_REQUEST_READ (no tracking)
    send(client.handle(msg, now))        # every PARAM_VALUE / STATUSTEXT from the vehicle
    send(client.poll(now))               # every tick: retries and timeouts
    for ev in client.take_events(): ...  # ParamReceived, FetchDone, SetResult
    client.values, client.types          # {name: value}, {name: MAV_PARAM_TYPE}
    client.progress                      # (received, total or None) of the running fetch
    client.result("PID_KP")              # the last SetResult of a name

Fetch: after a silence of ``retry_interval`` the missing indices are read one by one with
PARAM_REQUEST_READ, ``batch`` at a time (the next batch as soon as one is complete); when nothing
new arrives for ``timeout`` seconds the fetch ends with ``FetchDone(complete=False)``.

Set: the result is ACCEPTED when the vehicle echoes the requested value (as float32), REFUSED when
it echoes another value — the unchanged one — with the vehicle's reason from its STATUSTEXT
("NAME refused: reason"), TIMEOUT when no echo came within ``timeout`` (the PARAM_SET is resent
every ``retry_interval``).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from autopilot.mavlink.param_wire import from_wire, parse_refusal, same_on_wire, wire_value
from autopilot.mavlink.statustext import StatusTextJoiner
from autopilot.mavlink.wire import Message, mav, text_of
from autopilot.vocabulary.params import PARAMS, ParamType


class SetOutcome(Enum):
    ACCEPTED = "accepted"
    REFUSED = "refused"
    TIMEOUT = "timeout"


@dataclass(frozen=True)
class SetResult:
    """How a PARAM_SET ended. ``value`` is what the vehicle holds now (None when unknown)."""

    name: str
    requested: float
    outcome: SetOutcome
    value: float | None
    reason: str = ""

    def describe(self) -> str:
        if self.outcome is SetOutcome.ACCEPTED:
            return f"{self.name} set to {self.value:g}"
        if self.outcome is SetOutcome.REFUSED:
            kept = "" if self.value is None else f", keeps {self.value:g}"
            return f"{self.name} = {self.requested:g} refused: {self.reason or 'value echoed unchanged'}{kept}"
        return f"{self.name} = {self.requested:g}: no answer from the vehicle"


@dataclass(frozen=True)
class ParamReceived:
    name: str
    value: float
    ptype: int
    index: int
    count: int


@dataclass(frozen=True)
class FetchDone:
    complete: bool
    received: int
    total: int
    missing: tuple[int, ...] = ()


ParamEvent = ParamReceived | FetchDone | SetResult

_KNOWN_TYPES = frozenset(int(t) for t in ParamType)

#: PARAM_VALUE.param_index of a value that is not part of the indexed list.
NO_INDEX = 65535


@dataclass
class _PendingSet:
    requested: float
    ptype: int
    started: float
    sent_at: float
    echoed: float | None = None
    reason: str = ""


class ParamClient:
    """Clock-free parameter client; one per vehicle."""

    handles = frozenset({mav.MAVLINK_MSG_ID_PARAM_VALUE, mav.MAVLINK_MSG_ID_STATUSTEXT})

    def __init__(self, target_sysid: int = 1, target_compid: int = 1, *, retry_interval: float = 0.5,
                 timeout: float = 5.0, batch: int = 10) -> None:
        if not 0 < retry_interval <= timeout:
            raise ValueError("need 0 < retry_interval <= timeout")
        self.target_sysid = target_sysid
        self.target_compid = target_compid
        self.retry_interval = retry_interval
        self.timeout = timeout
        self.batch = batch
        self.values: dict[str, float] = {}
        self.types: dict[str, int] = {}
        self.count: int | None = None
        self._names: dict[int, str] = {}
        self._fetching = False
        self._fetch_progress_at = 0.0  # last new index (or the start)
        self._fetch_sent_at = 0.0  # last request of ours
        self._repairing = False
        self._outstanding: set[int] = set()
        self._pending: dict[str, _PendingSet] = {}
        self._results: dict[str, SetResult] = {}
        self._events: list[ParamEvent] = []
        self._joiner = StatusTextJoiner()

    # --- operations -------------------------------------------------------------------------

    def fetch_all(self, now: float) -> list[Message]:
        self._fetching = True
        self._names.clear()
        self.count = None
        self._outstanding.clear()
        self._fetch_progress_at = self._fetch_sent_at = now
        self._repairing = False
        return [self._request_list()]

    def read(self, name: str, now: float) -> list[Message]:
        return [mav.MAVLink_param_request_read_message(self.target_sysid, self.target_compid,
                                                       name.encode("ascii"), -1)]

    def set(self, name: str, value: float, now: float, ptype: int | None = None) -> list[Message]:
        if ptype is None:
            ptype = self.types.get(name)
        if ptype is None:
            ptype = int(PARAMS[name].ptype) if name in PARAMS else int(ParamType.REAL32)
        self._pending[name] = _PendingSet(float(value), ptype, now, now)
        return [self._set_msg(name)]

    def take_events(self) -> list[ParamEvent]:
        events, self._events = self._events, []
        return events

    def result(self, name: str) -> SetResult | None:
        return self._results.get(name)

    @property
    def fetching(self) -> bool:
        return self._fetching

    @property
    def progress(self) -> tuple[int, int | None]:
        return len(self._names), self.count

    @property
    def pending_sets(self) -> list[str]:
        return list(self._pending)

    # --- messages ---------------------------------------------------------------------------

    def _request_list(self) -> Message:
        return mav.MAVLink_param_request_list_message(self.target_sysid, self.target_compid)

    def _read_index(self, index: int) -> Message:
        return mav.MAVLink_param_request_read_message(self.target_sysid, self.target_compid, b"", index)

    def _set_msg(self, name: str) -> Message:
        p = self._pending[name]
        return mav.MAVLink_param_set_message(self.target_sysid, self.target_compid, name.encode("ascii"),
                                             wire_value(p.requested), p.ptype)

    def _from_target(self, msg: Message) -> bool:
        if msg.get_srcSystem() != self.target_sysid:
            return False
        return self.target_compid == 0 or msg.get_srcComponent() == self.target_compid

    def handle(self, msg: Message, now: float) -> list[Message]:
        if not self._from_target(msg):
            return []
        if msg.get_msgId() == mav.MAVLINK_MSG_ID_PARAM_VALUE:
            return self._on_value(msg, now)
        if msg.get_msgId() == mav.MAVLINK_MSG_ID_STATUSTEXT:
            text = self._joiner.feed(msg)
            if text is not None:
                self._on_text(text)
        return []

    def _on_value(self, msg: Message, now: float) -> list[Message]:
        name = text_of(msg.param_id)
        ptype = int(msg.param_type)
        raw = float(msg.param_value)
        value = from_wire(raw, ParamType(ptype)) if ptype in _KNOWN_TYPES else raw
        count, index = int(msg.param_count), int(msg.param_index)
        self.values[name] = value
        self.types[name] = ptype
        self.count = count
        self._events.append(ParamReceived(name, value, ptype, index, count))
        out: list[Message] = []
        if self._fetching and 0 <= index < count and index not in self._names:
            self._names[index] = name
            self._fetch_progress_at = now
            self._outstanding.discard(index)
            if len(self._names) >= count:
                self._finish_fetch(True)
            elif self._outstanding == set() and self._repairing:
                out.extend(self._repair_batch(now))
        self._on_echo(name, value)
        return out

    def _on_echo(self, name: str, value: float) -> None:
        pending = self._pending.get(name)
        if pending is None:
            return
        if same_on_wire(value, pending.requested):
            self._finish_set(name, SetOutcome.ACCEPTED, value)
            return
        pending.echoed = value
        # During a list fetch the same PARAM_VALUE may be the list's copy of the old value, sent
        # before our set arrived: only the refusal text or a quiet link makes it a refusal.
        if pending.reason or not self._fetching:
            self._finish_set(name, SetOutcome.REFUSED, value)

    def _on_text(self, text: str) -> None:
        refusal = parse_refusal(text)
        if refusal is None:
            return
        name, reason = refusal
        pending = self._pending.get(name)
        if pending is None:
            return
        pending.reason = reason
        if pending.echoed is not None:
            self._finish_set(name, SetOutcome.REFUSED, pending.echoed)
        elif name not in self.values and name not in PARAMS:
            self._finish_set(name, SetOutcome.REFUSED, None)

    # --- timers -----------------------------------------------------------------------------

    def _repair_batch(self, now: float) -> list[Message]:
        assert self.count is not None
        missing = [i for i in range(self.count) if i not in self._names][: self.batch]
        self._outstanding = set(missing)
        self._repairing = True
        self._fetch_sent_at = now
        return [self._read_index(i) for i in missing]

    def poll(self, now: float) -> list[Message]:
        out: list[Message] = []
        quiet = now - max(self._fetch_progress_at, self._fetch_sent_at)
        if self._fetching and now - self._fetch_progress_at >= self.timeout:
            self._finish_fetch(False)
        elif self._fetching and quiet >= self.retry_interval:
            if self.count is None:
                self._fetch_sent_at = now
                out.append(self._request_list())
            else:
                out.extend(self._repair_batch(now))
        for name, pending in list(self._pending.items()):
            if now - pending.sent_at < self.retry_interval:
                continue
            if pending.echoed is not None:
                self._finish_set(name, SetOutcome.REFUSED, pending.echoed)
            elif now - pending.started >= self.timeout:
                self._finish_set(name, SetOutcome.REFUSED if pending.reason else SetOutcome.TIMEOUT, None)
            else:
                pending.sent_at = now
                out.append(self._set_msg(name))
        return out

    def _finish_fetch(self, complete: bool) -> None:
        self._fetching = False
        total = self.count or 0
        missing = tuple(i for i in range(total) if i not in self._names)
        self._outstanding.clear()
        self._events.append(FetchDone(complete, len(self._names), total, missing))

    def _finish_set(self, name: str, outcome: SetOutcome, value: float | None) -> None:
        pending = self._pending.pop(name)
        result = SetResult(name, pending.requested, outcome, value, pending.reason)
        self._results[name] = result
        self._events.append(result)
