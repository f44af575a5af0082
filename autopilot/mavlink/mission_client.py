"""Ground-station side of the MAVLink mission protocol: upload, download, clear.

API::

    client = MissionClient(target_sysid=1, target_compid=1, retry_interval=0.25, timeout=5.0)
    send(client.upload(items, now))     # items: Sequence[MissionItem] (vocabulary.mission.encode)
    send(client.download(now))
    send(client.clear(now))
    send(client.cancel(now))            # abandon the running operation (tells the vehicle)
    send(client.handle(msg, now))       # every MISSION_* / STATUSTEXT from the vehicle
    send(client.poll(now))              # every tick: resends and timeouts
    client.busy, client.operation, client.progress   # progress = (done, total)
    for ev in client.take_events(): ... # MissionProgress, MissionDone

One operation at a time (starting another while busy raises :class:`MissionBusy`). Upload progress
counts the distinct items the vehicle asked for and got; download progress the items received.
When the vehicle says nothing for ``retry_interval`` the last message is sent again (the COUNT,
the last item — whose ACK may have been lost —, the request); when nothing useful has come from
the vehicle for ``timeout`` seconds the operation ends as timed out. The short default interval
matches the vehicle's own re-request period (0.25 s): on a lossy link every item needs a few tries
and the budget must cover them. :class:`MissionDone` says in words how it ended: the
MISSION_ACK result, and for a refused upload the vehicle's reason from its STATUSTEXT.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

from autopilot.mavlink.mission_wire import (
    MISSION_TYPE_MISSION,
    REFUSAL_PREFIX,
    ack_msg,
    item_float_msg,
    item_from_msg,
    item_int_msg,
    result_words,
)
from autopilot.mavlink.statustext import StatusTextJoiner
from autopilot.mavlink.wire import Message, Peer, mav
from autopilot.vocabulary.mission import MissionItem


class MissionOp(Enum):
    UPLOAD = "upload"
    DOWNLOAD = "download"
    CLEAR = "clear"


class MissionBusy(RuntimeError):
    """Another mission operation is still running."""


@dataclass(frozen=True)
class MissionProgress:
    op: MissionOp
    done: int
    total: int


@dataclass(frozen=True)
class MissionDone:
    """How an operation ended. ``code`` is the MAV_MISSION_RESULT, None on timeout or cancel."""

    op: MissionOp
    ok: bool
    code: int | None
    text: str
    items: tuple[MissionItem, ...] = ()


MissionEvent = MissionProgress | MissionDone


class MissionClient:
    """Clock-free mission client; one per vehicle."""

    handles = frozenset({
        mav.MAVLINK_MSG_ID_MISSION_REQUEST_INT, mav.MAVLINK_MSG_ID_MISSION_REQUEST,
        mav.MAVLINK_MSG_ID_MISSION_ACK, mav.MAVLINK_MSG_ID_MISSION_COUNT,
        mav.MAVLINK_MSG_ID_MISSION_ITEM_INT, mav.MAVLINK_MSG_ID_MISSION_ITEM, mav.MAVLINK_MSG_ID_STATUSTEXT,
    })

    def __init__(self, target_sysid: int = 1, target_compid: int = 1, *, retry_interval: float = 0.25,
                 timeout: float = 5.0) -> None:
        if not 0 < retry_interval <= timeout:
            raise ValueError("need 0 < retry_interval <= timeout")
        self.target = Peer(target_sysid, target_compid)
        self.retry_interval = retry_interval
        self.timeout = timeout
        self._op: MissionOp | None = None
        self._items: list[MissionItem] = []  # upload: to send; download: received
        self._total = 0
        self._sent: set[int] = set()
        self._last: Message | None = None
        self._sent_at = 0.0
        self._heard_at = 0.0
        self._reason = ""
        self._joiner = StatusTextJoiner()
        self._events: list[MissionEvent] = []

    # --- operations -------------------------------------------------------------------------

    def _start(self, op: MissionOp, first: Message, now: float) -> list[Message]:
        if self._op is not None:
            raise MissionBusy(f"mission {self._op.value} still running")
        self._op = op
        self._sent.clear()
        self._reason = ""
        self._heard_at = now
        return [self._send(first, now)]

    def upload(self, items: Sequence[MissionItem], now: float) -> list[Message]:
        for i, item in enumerate(items):
            if item.seq != i:
                raise ValueError(f"item {i} has sequence number {item.seq}")
        count = mav.MAVLink_mission_count_message(self.target.sysid, self.target.compid, len(items),
                                                  MISSION_TYPE_MISSION)
        out = self._start(MissionOp.UPLOAD, count, now)
        self._items, self._total = list(items), len(items)
        return out

    def download(self, now: float) -> list[Message]:
        request = mav.MAVLink_mission_request_list_message(self.target.sysid, self.target.compid,
                                                           MISSION_TYPE_MISSION)
        out = self._start(MissionOp.DOWNLOAD, request, now)
        self._items, self._total = [], 0
        return out

    def clear(self, now: float) -> list[Message]:
        clear = mav.MAVLink_mission_clear_all_message(self.target.sysid, self.target.compid,
                                                      MISSION_TYPE_MISSION)
        out = self._start(MissionOp.CLEAR, clear, now)
        self._items, self._total = [], 0
        return out

    def cancel(self, now: float) -> list[Message]:
        if self._op is None:
            return []
        self._done(False, None, "cancelled by the operator")
        return [ack_msg(self.target, mav.MAV_MISSION_OPERATION_CANCELLED)]

    @property
    def busy(self) -> bool:
        return self._op is not None

    @property
    def operation(self) -> MissionOp | None:
        return self._op

    @property
    def progress(self) -> tuple[int, int]:
        if self._op is MissionOp.UPLOAD:
            return len(self._sent), self._total
        return len(self._items), self._total

    def take_events(self) -> list[MissionEvent]:
        events, self._events = self._events, []
        return events

    # --- messages ---------------------------------------------------------------------------

    def _send(self, msg: Message, now: float) -> Message:
        self._last = msg
        self._sent_at = now
        return msg

    def handle(self, msg: Message, now: float) -> list[Message]:
        if msg.get_srcSystem() != self.target.sysid:
            return []
        if self.target.compid and msg.get_srcComponent() != self.target.compid:
            return []
        msg_id = msg.get_msgId()
        if msg_id == mav.MAVLINK_MSG_ID_STATUSTEXT:
            text = self._joiner.feed(msg)
            if text is not None and text.startswith(REFUSAL_PREFIX) and self._op is MissionOp.UPLOAD:
                self._reason = text.removeprefix(REFUSAL_PREFIX)
            return []
        if getattr(msg, "mission_type", MISSION_TYPE_MISSION) != MISSION_TYPE_MISSION or self._op is None:
            return []
        if msg_id == mav.MAVLINK_MSG_ID_MISSION_ACK:
            return self._on_ack(int(msg.type))
        if self._op is MissionOp.UPLOAD and msg_id in (mav.MAVLINK_MSG_ID_MISSION_REQUEST_INT,
                                                       mav.MAVLINK_MSG_ID_MISSION_REQUEST):
            return self._on_request(int(msg.seq), msg_id == mav.MAVLINK_MSG_ID_MISSION_REQUEST_INT, now)
        if self._op is MissionOp.DOWNLOAD and msg_id == mav.MAVLINK_MSG_ID_MISSION_COUNT:
            return self._on_count(int(msg.count), now)
        if self._op is MissionOp.DOWNLOAD and msg_id in (mav.MAVLINK_MSG_ID_MISSION_ITEM_INT,
                                                         mav.MAVLINK_MSG_ID_MISSION_ITEM):
            return self._on_item(msg, now)
        return []

    def _on_ack(self, code: int) -> list[Message]:
        op = self._op
        if op is MissionOp.DOWNLOAD and code == mav.MAV_MISSION_ACCEPTED:
            return []  # not an answer to anything a download asks
        if op is MissionOp.UPLOAD and code == mav.MAV_MISSION_ACCEPTED and len(self._sent) < self._total:
            return []  # a stale ACK of an earlier upload
        words = result_words(code)
        if code != mav.MAV_MISSION_ACCEPTED and self._reason:
            words = f"{words}: {self._reason}"
        self._done(code == mav.MAV_MISSION_ACCEPTED, code, words)
        return []

    def _on_request(self, seq: int, as_int: bool, now: float) -> list[Message]:
        if not 0 <= seq < self._total:
            return []
        self._heard_at = now
        if seq not in self._sent:
            self._sent.add(seq)
            self._events.append(MissionProgress(MissionOp.UPLOAD, len(self._sent), self._total))
        item = self._items[seq]
        msg = item_int_msg(item, self.target) if as_int else item_float_msg(item, self.target)
        return [self._send(msg, now)]

    def _request_item(self, seq: int, now: float) -> Message:
        return self._send(mav.MAVLink_mission_request_int_message(self.target.sysid, self.target.compid, seq,
                                                                  MISSION_TYPE_MISSION), now)

    def _on_count(self, count: int, now: float) -> list[Message]:
        if self._total or self._items:
            return []  # a repeated COUNT: we are already fetching items
        self._heard_at = now
        self._total = count
        if count == 0:
            return self._download_complete()
        return [self._request_item(0, now)]

    def _on_item(self, msg: Message, now: float) -> list[Message]:
        seq = int(msg.seq)
        if self._total == 0 or seq != len(self._items):
            return []
        self._heard_at = now
        self._items.append(item_from_msg(msg))
        self._events.append(MissionProgress(MissionOp.DOWNLOAD, len(self._items), self._total))
        if len(self._items) < self._total:
            return [self._request_item(len(self._items), now)]
        return self._download_complete()

    def _download_complete(self) -> list[Message]:
        self._done(True, mav.MAV_MISSION_ACCEPTED, f"received {self._total} items")
        return [ack_msg(self.target, mav.MAV_MISSION_ACCEPTED)]

    # --- timers -----------------------------------------------------------------------------

    def poll(self, now: float) -> list[Message]:
        if self._op is None or self._last is None:
            return []
        if now - self._heard_at >= self.timeout:
            op = self._op
            done, total = self.progress
            self._done(False, None, f"no answer from the vehicle ({op.value} stopped at {done}/{total})")
            return [ack_msg(self.target, mav.MAV_MISSION_OPERATION_CANCELLED)] if op is not MissionOp.CLEAR else []
        if now - self._sent_at < self.retry_interval:
            return []
        return [self._send(self._last, now)]

    def _done(self, ok: bool, code: int | None, text: str) -> None:
        op = self._op
        assert op is not None
        items = tuple(self._items) if op is MissionOp.DOWNLOAD and ok else ()
        self._op = None
        self._last = None
        self._events.append(MissionDone(op, ok, code, text, items))
