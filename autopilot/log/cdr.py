"""CDR encoding of the flat numeric topics: a fixed-size binary record per message, read without parsing.

The 100 Hz topics (``/controller/tick``, ``/sitl/truth``) hold only numbers, integers and booleans.
They are written as ROS 2 messages: MCAP message encoding ``cdr``, schema encoding ``ros2msg`` (the
``.msg`` text the vocabulary generates), which Foxglove and the ``mcap-ros2-support`` decoder read
as they are. Such a message has the same size every time, so the reader turns a chunk's messages
into columns with one numpy view (:meth:`CdrLayout.records`) instead of parsing text: reading an hour
of log costs little more than decompressing it (docs/logs.md measures both encodings).

The layout is the one of OMG CDR (XCDR1) as ROS 2 serialises it: a 4-byte encapsulation header
(``00 01 00 00``: CDR, little-endian), then the fields in definition order, each aligned to its
size (at most 8) counted from the end of the header. Big-endian messages (header ``00 00``) from
another writer are read too. Doubles travel as they are: NaN stays NaN, and a value read back is
the logged double bit for bit (replay relies on it).

:func:`layout` parses a definition: the writer parses the vocabulary's text and the reader the
file's own, so a log written by another version of the vocabulary is read by its own layout.
"""

from __future__ import annotations

import functools
import math
import operator
import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: CDR, little-endian (the representation identifier and two option bytes).
HEADER_LE = b"\x00\x01\x00\x00"
#: ROS 2 primitive type → struct code (the kinds the reader's columns take: see ``kind``).
_CODES = {"float64": "d", "float32": "f", "int64": "q", "int32": "i", "int16": "h", "int8": "b",
          "uint64": "Q", "uint32": "I", "uint16": "H", "uint8": "B", "byte": "B", "char": "B", "bool": "?"}
_KIND = {"d": "number", "f": "number", "?": "boolean"}


class CdrError(ValueError):
    """A payload that does not fit its topic's CDR layout (a field missing, a value of another type)."""


@dataclass(frozen=True)
class CdrLayout:
    """Where each field of a flat message lies in its CDR record, and how to write and read it."""

    names: tuple[str, ...]
    types: tuple[str, ...]  #: ROS 2 types, e.g. ``float64``
    _struct: struct.Struct = field(repr=False, compare=False)
    dtype: np.dtype = field(repr=False, compare=False)  #: structured, little-endian, header as ``_cdr``

    @property
    def size(self) -> int:
        """Bytes of one message, header included."""
        return self._struct.size

    def kind(self, name: str) -> str:
        """The field's JSON-schema type (``number``, ``integer``, ``boolean``) for the reader's columns."""
        return _KIND.get(_CODES[self.types[self.names.index(name)]], "integer")

    # --- writing ------------------------------------------------------------------------------
    @functools.cached_property
    def pack(self) -> Callable[[Mapping[str, Any]], bytes]:
        """``pack(payload) -> bytes``: the CDR record of ``payload`` (a dict with every field; extra
        keys are ignored). Built once per layout as a closure: it runs for every logged message.

        A float field that is None or absent is written as NaN (the log's "no value", which JSON logs
        wrote as null): CDR has no absent field, and a tick without one diagnostic keeps the others.
        An integral float in an integer field is accepted; a boolean field takes the value's truth
        (as ``bool()`` does, which the payload builders apply). Anything else that does not fit (an
        integer or boolean missing, a string, a value out of range) raises :class:`CdrError`.
        """
        spack = self._struct.pack
        get = operator.itemgetter(*self.names) if len(self.names) > 1 else (lambda p: (p[self.names[0]],))
        slow = self._coerced

        def pack(payload: Mapping[str, Any]) -> bytes:
            try:
                return spack(HEADER_LE, *get(payload))
            except (struct.error, KeyError, TypeError, IndexError):
                return spack(HEADER_LE, *slow(payload))

        return pack

    def _coerced(self, payload: Mapping[str, Any]) -> list[Any]:
        """The slow path of :meth:`pack`: each value converted on its own, or the reason it cannot be."""
        if not isinstance(payload, Mapping):
            raise CdrError(f"a payload must be a mapping of field → value, not {type(payload).__name__}")
        out: list[Any] = []
        for name, typ in zip(self.names, self.types, strict=True):
            code = _CODES[typ]
            if name not in payload and code not in "df":
                raise CdrError(f"field {name} ({typ}) missing")
            v = payload.get(name)
            try:
                if code in "df":
                    out.append(math.nan if v is None else float(v))
                elif code == "?":
                    out.append(bool(v))  # as struct does on the fast path
                elif v is None:
                    raise TypeError("no value (only a float field may be None: NaN)")
                else:
                    if isinstance(v, float) and v.is_integer():
                        v = int(v)
                    out.append(operator.index(v))
                    struct.pack("<" + code, out[-1])
            except (TypeError, ValueError, OverflowError, struct.error) as exc:
                raise CdrError(f"field {name} ({typ}): cannot write {v!r:.40}: {exc}") from None
        return out

    # --- reading ------------------------------------------------------------------------------
    def unpack(self, data: bytes) -> dict[str, Any]:
        """One record as a dict (the slow path: tests, and tools that want one message)."""
        rows = self.records(np.frombuffer(data, np.uint8))
        if rows.size != 1:
            raise CdrError(f"a {self.size}-byte record expected, got {len(data)} bytes")
        row = rows[0]
        return {n: bool(row[n]) if t == "bool" else row[n].item() for n, t in zip(self.names, self.types, strict=True)}

    def records(self, raw: np.ndarray) -> np.ndarray:
        """Records packed back to back in ``raw`` (uint8, a multiple of :attr:`size`) as a structured
        array, each in its own byte order; raises :class:`CdrError` on an unknown header."""
        if raw.size % self.size:
            raise CdrError(f"{raw.size} bytes are not whole {self.size}-byte records")
        rows = raw.view(self.dtype)
        ident = rows["_cdr"][:, 1]  # representation identifier, low byte: 1 = little-endian CDR
        if (rows["_cdr"][:, 0] != 0).any() or (ident > 1).any():
            raise CdrError("a message is not plain CDR (unknown encapsulation header)")
        if (ident == 0).any():  # big-endian messages (another writer): read them in their order
            rows = rows.copy()
            big = ident == 0
            swapped = raw.view(self.dtype.newbyteorder(">"))[big]
            for n in self.names:
                rows[n][big] = swapped[n]
        return rows


def _fields(definition: str) -> list[tuple[str, str]] | None:
    """(type, name) of each field of a ``.msg`` text; None if it is not a flat message of primitives."""
    out = []
    for line in definition.splitlines():
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        if text.startswith("=" * 10) or text.startswith("MSG:"):  # a nested definition follows
            return None
        if "=" in text:  # a constant (TYPE NAME=value): not a field
            continue
        parts = text.split()  # type, name and maybe a default value
        if len(parts) < 2:
            return None
        typ, name = parts[0], parts[1]
        if typ not in _CODES or not name.isidentifier():
            return None
        out.append((typ, name))
    return out or None


@functools.lru_cache(maxsize=64)
def layout(definition: str) -> CdrLayout | None:
    """The CDR layout of a flat ``.msg`` definition of primitives; None for anything else (strings,
    arrays, nested types: not a topic this reader turns into columns)."""
    fields = _fields(definition)
    if fields is None:
        return None
    fmt, names, types, offsets, formats = ["<4s"], [], [], [], []
    pos = 0
    for typ, name in fields:
        code = _CODES[typ]
        size = struct.calcsize(code)
        pad = -pos % min(size, 8)
        if pad:
            fmt.append(f"{pad}x")
        pos += pad
        names.append(name)
        types.append(typ)
        offsets.append(4 + pos)
        formats.append("?" if code == "?" else "<" + code.replace("q", "i8").replace("Q", "u8"))
        fmt.append(code)
        pos += size
    s = struct.Struct("".join(fmt))
    dtype = np.dtype({"names": ["_cdr", *names], "formats": [("u1", 4), *formats],
                      "offsets": [0, *offsets], "itemsize": s.size})
    return CdrLayout(tuple(names), tuple(types), s, dtype)
