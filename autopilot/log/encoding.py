"""JSON encoding of log payloads: one function each way, identical values with or without orjson.

Floats are written in their shortest round-trip form (Python's ``repr``, or orjson's, which parses
back to the same double), so a logged value read back is bit for bit the value that was logged:
replay relies on it. JSON has no NaN or infinity; both are written as ``null`` (the reader turns
``null`` back into NaN). ``bytes`` become base64 strings (Foxglove's convention for binary data),
numpy scalars and arrays their Python values.

orjson is used when it is installed: it encodes a controller tick about 20 times faster than the
standard library (bench/bench_logging.py), which matters to the fast-time simulator.
"""

from __future__ import annotations

import base64
import functools
import json
import math
from collections.abc import Callable
from typing import Any

_orjson: Any
try:  # optional speed-up, same output values
    import orjson as _orjson
except ImportError:  # pragma: no cover - depends on the environment
    _orjson = None


def _default(obj: Any) -> Any:
    """Types JSON does not know: bytes → base64, numpy scalars/arrays → Python values."""
    if isinstance(obj, (bytes, bytearray, memoryview)):
        return base64.b64encode(bytes(obj)).decode("ascii")
    tolist = getattr(obj, "tolist", None)  # numpy arrays and scalars, without importing numpy
    if tolist is not None:
        return tolist()
    raise TypeError(f"cannot log a value of type {type(obj).__name__}: {obj!r:.80}")


def _finite_only(obj: Any) -> Any:
    """A copy of ``obj`` with every non-finite float replaced by None (slow path, rare)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite_only(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite_only(v) for v in obj]
    tolist = getattr(obj, "tolist", None)
    if tolist is not None and not isinstance(obj, (bytes, bytearray, memoryview)):
        return _finite_only(tolist())
    return obj


_STDLIB = json.JSONEncoder(separators=(",", ":"), allow_nan=False, ensure_ascii=False, default=_default)


def _encode_stdlib(payload: Any) -> bytes:
    try:
        return _STDLIB.encode(payload).encode()
    except ValueError:  # a NaN or infinity somewhere: replace them by null, as orjson does
        return _STDLIB.encode(_finite_only(payload)).encode()


#: ``encode(payload) -> bytes``: the JSON text of one message. With orjson it is orjson.dumps itself
#: (a partial, no Python frame: this runs for every logged message): orjson writes NaN and ±inf as
#: null itself and numpy values go through _default (tolist), so both encoders give the same values.
encode: Callable[[Any], bytes] = (functools.partial(_orjson.dumps, default=_default) if _orjson is not None
                                  else _encode_stdlib)

#: Name of the encoder in use (recorded in the run metadata).
ENCODER = "orjson" if _orjson is not None else "json"


def decode(data: bytes) -> Any:
    """The payload of one message (``null`` stays None; the reader makes numeric columns NaN)."""
    if _orjson is not None:
        return _orjson.loads(data)
    return json.loads(data)
