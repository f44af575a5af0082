"""Which pre-arm failures the health panel shows: those of the vehicle's latest arming check.

A vehicle that refuses to arm sends one ``PreArm: …`` STATUSTEXT per failed check, together, and
again at each attempt (ArduPilot also repeats them every 30 s while disarmed). Those of one check
belong together; a later check replaces them. The texts of one check may arrive well apart on a
loaded link, so a check is not recognised by a fixed short gap but by a repeat: a failure already
in the group starts the next check. Texts :data:`GROUP_WINDOW` s apart never belong together.

Texts are timed by the vehicle's clock when the GCS knows it (time-stamped telemetry heard), else
by the GCS's own (:func:`stamp`); texts timed by different clocks never belong together.
"""

from __future__ import annotations

import math

PREFIX = "PreArm:"

#: A check lists at most this many failures (ArduPilot has a few dozen checks); more is a peer flooding.
MAX_FAILURES = 32

#: Seconds (vehicle clock) after which a pre-arm text starts a new group whatever it says.
GROUP_WINDOW = 5.0


def is_prearm(text: str) -> bool:
    return text.startswith(PREFIX)


#: When a pre-arm text arrived: (clock, seconds), the clock ``vehicle`` or ``gcs``.
Stamp = tuple[str, float]


def stamp(vehicle_time: float, gcs_time: float) -> Stamp:
    """The time a text is grouped by: the vehicle's when known (NaN before any time-stamped
    telemetry), else the GCS's clock at its arrival."""
    return ("vehicle", vehicle_time) if math.isfinite(vehicle_time) else ("gcs", gcs_time)


def add_prearm(group: list[str], group_time: Stamp | None, text: str, t: Stamp) -> tuple[list[str], Stamp]:
    """The group and its time once ``text`` (a ``PreArm:`` line arrived at ``t``) is taken in."""
    failure = text.removeprefix(PREFIX).strip()
    new_check = (group_time is None or group_time[0] != t[0] or not math.isfinite(t[1])
                 or not math.isfinite(group_time[1]) or abs(t[1] - group_time[1]) > GROUP_WINDOW
                 or failure in group)
    if new_check:
        return [failure], t
    return (group if len(group) >= MAX_FAILURES else [*group, failure]), t
