"""Trajectory files the Mission screen opens and saves.

* QGC WPL 110 ``.waypoints`` (MAVProxy, QGroundControl's legacy export): parsed and validated by
  the vocabulary (:func:`autopilot.vocabulary.mission.from_wpl` and ``decode``);
* QGroundControl ``.plan`` (JSON): its ``SimpleItem`` mission items become the same mission items
  and go through the same decoder, so a file means the same thing whichever form it comes in;
* a scenario ``.toml`` of the simulator: its trajectory, read by :func:`sim.scenario.load`;
* the paper's preset (:func:`autopilot.vocabulary.mission.paper_trajectory`).

Saving writes ``.waypoints`` atomically (a temporary file renamed over the target), so a crash never
leaves half a mission on disk.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from autopilot.paramstore import atomic_write
from autopilot.vocabulary.mission import (
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL,
    MissionError,
    MissionItem,
    MissionLimits,
    Waypoint,
    decode,
    encode,
    from_wpl,
    to_wpl,
)


class MissionFileError(ValueError):
    """A trajectory file could not be used; the message names the file and the problem."""


def plan_items(document: dict[str, Any], source: str) -> list[MissionItem]:
    """The mission items of a QGC ``.plan`` document, item 0 being the planned home position."""
    if document.get("fileType") != "Plan":
        raise MissionFileError(f"{source}: not a QGroundControl plan (fileType is {document.get('fileType')!r})")
    mission = document.get("mission", {})
    home = mission.get("plannedHomePosition") or [0.0, 0.0, 0.0]
    items = [MissionItem(0, MAV_FRAME_GLOBAL, MAV_CMD_NAV_WAYPOINT, x=float(home[0]), y=float(home[1]),
                         z=float(home[2]), current=1)]
    for n, raw in enumerate(mission.get("items", []), start=1):
        if raw.get("type") != "SimpleItem":
            raise MissionFileError(f"{source}: mission item {n} is a {raw.get('type')!r}; "
                                   "only simple items (waypoints, speed changes) make a depth trajectory")
        params = [0.0 if p is None else float(p) for p in raw.get("params", [])]
        if len(params) != 7:
            raise MissionFileError(f"{source}: mission item {n} has {len(params)} params, expected 7")
        p1, p2, p3, p4, x, y, z = params
        items.append(MissionItem(len(items), int(raw["frame"]), int(raw["command"]), p1, p2, p3, p4, x, y, z,
                                 autocontinue=int(bool(raw.get("autoContinue", True)))))
    return items


def scenario_waypoints(path: Path) -> list[Waypoint]:
    """The trajectory of a simulator scenario (a file or a shipped name), read by the simulator's own
    loader: one format, one parser."""
    from sim.scenario import ScenarioError, load  # lazy: only this file type needs the simulator

    try:
        scenario = load(str(path))
    except ScenarioError as exc:
        raise MissionFileError(str(exc)) from None
    if scenario.start_depth_m != 0.0:
        raise MissionFileError(f"{path}: the scenario starts at {scenario.start_depth_m:g} m; a mission "
                               "trajectory starts at the surface")
    return list(scenario.waypoints)


def load_trajectory(path: str | Path, limits: MissionLimits | None = None) -> list[Waypoint]:
    """Read a trajectory from ``path`` and validate it against ``limits``.

    The type is chosen by the suffix: ``.plan`` (QGC JSON), ``.toml`` (scenario), anything else QGC
    WPL. A bare name that is not a file is looked up among the simulator's shipped scenarios
    (``paper-tracking``, ``step``, …).
    """
    path = Path(path)
    source = str(path)
    suffix = path.suffix.lower()
    try:
        if suffix == ".toml" or (not suffix and not path.exists()):
            waypoints = scenario_waypoints(path)
            decode(encode(waypoints), limits)  # the same bounds as any other mission
            return waypoints
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise MissionFileError(f"{source}: {getattr(exc, 'strerror', None) or exc}") from None
        if suffix == ".plan":
            try:
                document = json.loads(text)
            except json.JSONDecodeError as exc:
                raise MissionFileError(f"{source}: not JSON ({exc})") from None
            return decode(plan_items(document, source), limits)
        try:
            items = from_wpl(text, source)
        except ValueError as exc:
            raise MissionFileError(str(exc)) from None
        return decode(items, limits)
    except MissionError as exc:
        raise MissionFileError(f"{source}: {exc}") from None


def save_waypoints(path: str | Path, waypoints: Sequence[Waypoint]) -> None:
    """Write ``waypoints`` as QGC WPL 110, atomically."""
    text = to_wpl(encode(waypoints))
    atomic_write(path, text.encode("utf-8"))
