"""How parameter values travel: C-cast encoding, float32 rounding, refusal texts.

API::

    wire_value(value) -> float             # the float32 that PARAM_VALUE/PARAM_SET carries
    from_wire(value, ptype) -> float       # back to the value a parameter holds
    same_on_wire(a, b) -> bool             # equal once both are float32
    refusal_text(name, reason) / parse_refusal(text) -> (name, reason) | None

Integer parameters travel "C-cast", as ArduPilot does: the float of the integer value (not the
bytewise union PX4 uses). A REAL32 value is float32 on the wire; :func:`from_wire` maps it back
to the shortest decimal that rounds to the same float32, so that an operator who types 0.01 stores
0.01 — not 0.009999999776, which a lower bound of 0.01 would refuse.
"""

from __future__ import annotations

import math
import struct

from autopilot.vocabulary.params import ParamType

_F32 = struct.Struct("<f")

#: Prefix of the STATUSTEXT that explains a refused PARAM_SET (parsed by the params client).
REFUSED = " refused: "


def float32(value: float) -> float:
    """``value`` rounded to the nearest float32 (NaN and ±inf pass through)."""
    if not math.isfinite(value):
        return value
    try:
        return float(_F32.unpack(_F32.pack(value))[0])
    except OverflowError:
        return math.copysign(math.inf, value)


def wire_value(value: float) -> float:
    return float32(float(value))


def shortest_float32(value: float) -> float:
    """The shortest decimal that is the same float32 as ``value``."""
    if not math.isfinite(value):
        return value
    target = float32(value)
    for digits in range(1, 10):
        candidate = float(f"{target:.{digits}g}")
        if float32(candidate) == target:
            return candidate
    return target


def from_wire(value: float, ptype: ParamType) -> float:
    """The value a parameter of type ``ptype`` holds for a received float (C-cast for integers)."""
    if ptype is ParamType.REAL32:
        return shortest_float32(value)
    return float(value)


def same_on_wire(a: float, b: float) -> bool:
    fa, fb = float32(a), float32(b)
    return fa == fb or (math.isnan(fa) and math.isnan(fb))


def refusal_text(name: str, reason: str) -> str:
    return f"{name}{REFUSED}{reason}"


def parse_refusal(text: str) -> tuple[str, str] | None:
    name, sep, reason = text.partition(REFUSED)
    if not sep or not name or " " in name:
        return None
    return name, reason
