"""STATUSTEXT messages: operator-facing text, split into 50-character chunks when longer.

API::

    texts = StatusTexts()
    texts.make("PID_KP refused: NaN is not a valid value", Severity.WARNING)  # -> list[Message]
    joiner = StatusTextJoiner()
    text = joiner.feed(msg)          # the whole text once its last chunk arrived, else None
    text_of_statustext(msg) -> str   # one message's own text

MAVLink 2 STATUSTEXT carries 50 characters; a longer text goes out as several chunks sharing a
non-zero ``id`` with ``chunk_seq`` 0, 1, … (QGroundControl reassembles them, MAVProxy prints each).
The last chunk is the one shorter than 50 characters (an empty one follows a text whose length is a
multiple of 50).
Share one :class:`StatusTexts` between the machines of a vehicle so that chunk ids do not collide.
"""

from __future__ import annotations

from enum import IntEnum

from autopilot.mavlink.wire import Message, mav, text_of

TEXT_LEN = 50


class Severity(IntEnum):
    """MAV_SEVERITY."""

    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7


class StatusTexts:
    """Builds STATUSTEXT messages; owns the rolling id of multi-chunk texts."""

    def __init__(self) -> None:
        self._next_id = 0

    def make(self, text: str, severity: Severity = Severity.INFO) -> list[Message]:
        raw = text.encode("utf-8", errors="replace")
        if len(raw) <= TEXT_LEN:
            return [mav.MAVLink_statustext_message(int(severity), raw, 0, 0)]
        self._next_id = self._next_id % 65535 + 1
        chunks = [raw[i:i + TEXT_LEN] for i in range(0, len(raw), TEXT_LEN)]
        if len(chunks[-1]) == TEXT_LEN:
            chunks.append(b"")
        return [mav.MAVLink_statustext_message(int(severity), c, self._next_id, n) for n, c in enumerate(chunks)]


def text_of_statustext(msg: Message) -> str:
    return text_of(msg.text)


class StatusTextJoiner:
    """Reassembles chunked STATUSTEXT; a lost middle chunk leaves a gap, not a lost text."""

    MAX_PENDING = 8

    def __init__(self) -> None:
        self._pending: dict[tuple[int, int, int], dict[int, str]] = {}

    def feed(self, msg: Message) -> str | None:
        text = text_of_statustext(msg)
        chunk_id = int(getattr(msg, "id", 0))
        if chunk_id == 0:
            return text
        key = (msg.get_srcSystem(), msg.get_srcComponent(), chunk_id)
        chunks = self._pending.setdefault(key, {})
        chunks[int(msg.chunk_seq)] = text
        if len(text.encode("utf-8")) >= TEXT_LEN:
            while len(self._pending) > self.MAX_PENDING:
                del self._pending[next(iter(self._pending))]
            return None
        del self._pending[key]
        return "".join(chunks[i] for i in sorted(chunks))
