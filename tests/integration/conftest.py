"""Fixtures of the process-level tests (helpers in :mod:`vehicle_process`)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from vehicle_process import VehicleProcess


@pytest.fixture
def start_vehicle(tmp_path: Path) -> Iterator[Callable[..., VehicleProcess]]:
    started: list[VehicleProcess] = []

    def start(*args: str, **kw: Any) -> VehicleProcess:
        v = VehicleProcess(tmp_path, *args, **kw)
        started.append(v)
        if v.gcs is not None:
            v.gcs.recv("HEARTBEAT", 20.0)
        return v

    yield start
    for v in started:
        v.stop()
        if v.gcs is not None:
            v.gcs.close()
