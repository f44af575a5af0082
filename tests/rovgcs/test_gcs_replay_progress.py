"""Replay of a simulator run (``rov-sim run``: no MAVLink traffic, so no MISSION_CURRENT) shows the
mission progress the vehicle would have reported: waypoint n of N and the phase of the trajectory
at the time shown, derived from the time in AUTO (:func:`rovgcs.progress.seq_at`).
"""

from __future__ import annotations

import asyncio
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from gcs_helpers import text_of, wait_for

from autopilot.core.trajectory import Trajectory
from autopilot.vocabulary.mission import Waypoint
from rovgcs.app import GcsApp
from rovgcs.progress import HOLD, RAMP, hold_start, leg_of_seq, leg_seqs, mission_view
from rovgcs.replay import ReplayData, ReplaySource

#: 3 waypoints, 16 s: ramp 0–3 s, hold 3–6; ramp 6–8, hold 8–11; ramp 11–13, hold 13–16.
WAYPOINTS = (Waypoint(0.3, 0.1, 3.0), Waypoint(0.1, 0.1, 3.0), Waypoint(0.2, 0.05, 3.0))
SCENARIO = """name = "three-legs"
description = "3 short legs for the replay progress test"
duration_s = 17.0
seed = 2
controller = "extended"

[trajectory]
start_depth_m = 0.0
""" + "".join(f"\n[[trajectory.waypoint]]\ndepth_m = {w.depth}\nrate_m_s = {w.rate}\nhold_s = {w.hold}\n"
              for w in WAYPOINTS)


#: One xdist worker runs this module: its module fixtures (the rov-sim run) are built once, not once per worker.
pytestmark = pytest.mark.xdist_group("test-gcs-replay-progress")


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real ``rov-sim run`` of the 3-leg scenario, as a user makes one."""
    root = tmp_path_factory.mktemp("sim-progress")
    scenario = root / "three-legs.toml"
    scenario.write_text(SCENARIO, encoding="utf-8")
    out = root / "out"
    proc = subprocess.run([sys.executable, "-m", "sim.cli", "run", str(scenario), "--out", str(out)],
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out / "run.mcap"


def _expected(t_auto: float) -> tuple[int, str]:
    traj = Trajectory(WAYPOINTS)
    return traj.leg_at(t_auto), RAMP if traj.moving(t_auto) else HOLD


#: Mission times (s since AUTO began) well inside each phase: (waypoint index, phase).
TIMES = (1.5, 4.5, 7.0, 9.5, 12.0, 14.5)


@pytest.mark.parametrize("lazy", [True, False], ids=["before-the-whole-read", "whole-run"])
def test_replayed_progress_follows_the_trajectory_of_a_simulator_log(sim_log: Path, lazy: bool) -> None:
    data = ReplayData.open(sim_log)
    if not lazy:
        assert data.load_all()
    assert not data.has_inspector  # a simulator log: no MAVLink traffic, no MISSION_CURRENT
    origin = data.auto_origin()
    assert origin is not None and 0.0 <= origin[0] < 0.5 and origin[1] == 0.0
    seen = []
    for t_mission in TIMES:
        t = origin[0] + t_mission
        s = data.state_at(t)
        assert s.mission_seq is not None, t
        leg = leg_of_seq(leg_seqs(WAYPOINTS), s.mission_seq)
        win = data.window(t - 20.0, t)
        upto = win.t <= t
        since = hold_start(win.t[upto], win.columns["reference"][upto], WAYPOINTS[leg].depth)
        view = mission_view(WAYPOINTS, s.mission_seq, s.reference, s.time, since)
        assert view is not None
        seen.append((view.waypoint, view.phase))
        exp_leg, exp_phase = _expected(t_mission)
        assert (view.waypoint, view.phase) == (exp_leg + 1, exp_phase), (t_mission, view)
        if exp_phase == HOLD:  # the countdown is the trajectory's: hold length less the time held
            traj = Trajectory(WAYPOINTS)
            left = traj.reached_times[exp_leg] + WAYPOINTS[exp_leg].hold - t_mission
            assert view.hold_left == pytest.approx(left, abs=0.02)
    assert seen == [(1, RAMP), (1, HOLD), (2, RAMP), (2, HOLD), (3, RAMP), (3, HOLD)]
    assert data.state_at(origin[0] - 0.001).mission_seq is None  # before AUTO: nothing derived


def test_replayed_dashboard_shows_waypoint_n_of_3_and_the_phase(sim_log: Path) -> None:
    async def run() -> None:
        source = ReplaySource(sim_log, playing=False)
        app = GcsApp(source)
        async with app.run_test(size=(150, 45)) as pilot:
            progress = app.screen.query_one("#mission-progress")
            await wait_for(pilot, lambda: "REPLAY" in text_of(app.screen.query_one("#linkbar")), what="replay")
            await wait_for(pilot, lambda: source.loaded, timeout=30.0, what="the background read")
            data = source._data
            assert data is not None
            origin = data.auto_origin()
            assert origin is not None
            for t_mission, text in ((1.5, "waypoint 1 of 3  0.30 m  ramp"), (9.5, "waypoint 2 of 3  0.10 m  hold"),
                                    (12.0, "waypoint 3 of 3  0.20 m  ramp")):
                source.seek(origin[0] + t_mission)
                await wait_for(pilot, lambda text=text: text in text_of(progress), timeout=10.0,  # type: ignore[misc]
                               what=f"{text!r} at {t_mission} s (shown: {text_of(progress)!r})")
            # In the second hold 1.5 s after it began: 1.5 s of 3 left, as the trajectory says.
            source.seek(origin[0] + 9.5)
            await wait_for(pilot, lambda: "hold   1.5 s left of 3" in text_of(progress), timeout=10.0,
                           what=f"the countdown (shown: {text_of(progress)!r})")
            assert np.isfinite(app.model.state.reference)

    asyncio.run(run())
