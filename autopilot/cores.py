"""The cores this process may run on: how many workers or threads a log read can have.

A module of its own, importing nothing: the log reader and ``rov-autopilot replay`` both ask it.
"""

from __future__ import annotations

import os


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity where the system has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)
