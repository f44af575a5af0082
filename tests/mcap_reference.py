"""Every message of a log as the ``mcap`` package's own readers decode it: the tests' reference.

CDR channels are decoded by ``mcap-ros2-support`` (the decoder of the MCAP project itself, as
Foxglove reads them), JSON channels by the standard library's ``json``: nothing of ours is used, so
a test comparing ``load_run`` with this compares two independent readings of the same file.
Payloads come back as dicts, with None for a NaN of a CDR float (the reader's records give None
where the log had no value, as JSON logs wrote null).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

from mcap.decoder import DecoderFactory
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory

from autopilot.vocabulary.topics import all_json

#: The vocabulary as logs written before the CDR topics had it: every topic JSON. Such logs must
#: still read the same; the tests write them with ``RunLogger(topics=JSON_TOPICS)``.
JSON_TOPICS = all_json()


class JsonDecoderFactory(DecoderFactory):
    """JSON channels (message encoding ``json``), decoded with the standard library."""

    def decoder_for(self, message_encoding: str, schema: Schema | None) -> Callable[[bytes], Any] | None:
        return json.loads if message_encoding == "json" else None


def _plain(value: Any) -> Any:
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def as_dict(decoded: Any) -> Any:
    """A decoded message as a dict (a ROS 2 message object's fields in definition order)."""
    if isinstance(decoded, dict):
        return decoded
    return {name: _plain(getattr(decoded, name)) for name in decoded.__slots__}


def decoded_messages(path: str | Path, topics: Iterable[str] | None = None
                     ) -> Iterator[tuple[str, int, dict[str, Any]]]:
    """(topic, log time, payload) of every message, in file order."""
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[Ros2DecoderFactory(), JsonDecoderFactory()])
        for _schema, channel, msg, decoded in reader.iter_decoded_messages(
                topics=list(topics) if topics is not None else None, log_time_order=False):
            yield channel.topic, msg.log_time, as_dict(decoded)
