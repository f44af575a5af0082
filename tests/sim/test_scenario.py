"""Scenario files: the shipped ones load; bad ones are refused naming file, key and problem."""

import pytest

from sim import scenario
from sim.scenario import ScenarioError

MINIMAL = """
[trajectory]
[[trajectory.waypoint]]
depth_m = 0.5
ramp_s = 10.0
hold_s = 20.0
"""


def test_every_shipped_scenario_loads_and_the_required_ones_are_there():
    ships = scenario.shipped()
    assert {"paper-tracking", "paper-disturbance", "buoyancy-change", "step"} <= set(ships)
    for name in ships:
        sc = scenario.load(name)
        assert sc.name == name and sc.duration_s > 0


def test_paper_scenarios_follow_the_paper():
    tr = scenario.load("paper-tracking")
    assert [(w.depth, round(abs(w.depth - d0) / w.rate, 6), w.hold) for w, d0 in
            zip(tr.waypoints, (0.0, 0.8, 0.4), strict=True)] == [(0.8, 40.0, 100.0), (0.4, 40.0, 70.0),
                                                                 (0.6, 60.0, 100.0)]
    dist = scenario.load("paper-disturbance")
    assert len(dist.impacts) == 11
    largest = max(dist.impacts, key=lambda i: abs(i.displacement_m))
    assert (largest.t_s, largest.displacement_m) == (367.0, 0.16)


def test_minimal_scenario_takes_its_duration_from_the_trajectory():
    sc = scenario.parse(MINIMAL, "min.toml")
    assert sc.duration_s == pytest.approx(30.0) and sc.controller == "extended" and sc.name == "min"


@pytest.mark.parametrize("text, key, problem", [
    ("colour = 'red'\n" + MINIMAL, "colour", "unknown key"),
    (MINIMAL + "[plant]\nmass_kilo = 3\n", "plant.mass_kilo", "unknown key"),
    (MINIMAL.replace("hold_s = 20.0", "hold_s = 20.0\nspeed = 1"), "trajectory.waypoint[0].speed", "unknown key"),
    (MINIMAL + "[params]\nPID_KPP = 3\n", "params.PID_KPP", "unknown parameter"),
    ("duration_s = 'long'\n" + MINIMAL, "duration_s", "must be a number"),
    ("seed = 1.5\n" + MINIMAL, "seed", "must be an integer"),
    (MINIMAL + "[plant]\nmass_kg = true\n", "plant.mass_kg", "must be a number"),
    ("duration_s = -5\n" + MINIMAL, "duration_s", "negative duration"),
    (MINIMAL.replace("hold_s = 20.0", "hold_s = -1.0"), "trajectory.waypoint[0].hold_s", "negative duration"),
    (MINIMAL + "[[impact]]\nt_s = 3\nforce_n = 2\nduration_s = -0.1\n", "impact[0].duration_s",
     "negative duration"),
    (MINIMAL.replace("depth_m = 0.5", "depth_m = -0.2"), "trajectory.waypoint[0].depth_m", "above the surface"),
    (MINIMAL.replace("[trajectory]", "[trajectory]\nstart_depth_m = -1"), "trajectory.start_depth_m",
     "above the surface"),
    (MINIMAL + "[[impact]]\nt_s = 99\ndisplacement_m = 0.1\n", "impact[0].t_s", "after the end"),
    (MINIMAL + "[[impact]]\nt_s = 3\n", "impact[0]", "exactly one of displacement_m and force_n"),
    (MINIMAL + "[params]\nPID_KP = -1\n", "params.PID_KP", "out of range"),
    (MINIMAL + "[plant]\nmass_kg = -3\n", "plant.mass_kg", "must be > 0"),
    (MINIMAL + "[[sensor_fault]]\nkind = 'smoke'\nt_s = 1\n", "sensor_fault[0].kind", "not one of"),
    ("controller = 'mpc'\n" + MINIMAL, "controller", "not one of"),
    ("name = 'x'\n", "trajectory", "missing"),
    (MINIMAL.replace("depth_m = 0.5", "depth_m = 9.0"), "trajectory.waypoint[0].depth_m", "DEPTH_MAX"),
])
def test_bad_scenarios_are_refused_with_file_key_and_problem(text, key, problem):
    with pytest.raises(ScenarioError) as err:
        scenario.parse(text, "bad.toml")
    msg = str(err.value)
    assert msg.startswith(f"bad.toml: {key}: "), msg
    assert problem in msg


def test_files_are_resolved_by_name_or_path(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(MINIMAL)
    assert scenario.load(str(path)).name == "mine"
    with pytest.raises(ScenarioError, match="unknown scenario"):
        scenario.load("no-such-scenario")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        bad = tmp_path / "broken.toml"
        bad.write_text("[trajectory\n")
        scenario.load(str(bad))
