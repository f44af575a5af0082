"""Closed-loop what-if (sim.whatif, `rov-autopilot replay --closed-loop`): a re-simulated run in a new log."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from autopilot.log import RunLogger, load_run
from autopilot.replay import main as replay_main
from autopilot.vocabulary.topics import TOPIC_TICK, TOPIC_TRUTH
from sim import cli as sim_cli
from sim.whatif import main
from tests.mcap_reference import decoded_messages


def copy_with_metadata(src: Path, dst: Path, **metadata: object) -> Path:
    """The same messages (log times, payloads) under changed run metadata."""
    run = load_run(src)
    with RunLogger(path=dst, threaded=False, metadata={**run.metadata, **metadata}) as lg:
        for topic, log_time, payload in decoded_messages(src):
            lg.log(topic, payload, log_time)
    return dst


SCENARIO = """
name = "short-rough"
description = "30 s: a dive, a current, roll and pitch, a knock, a dropout and a spike"
duration_s = 30.0
seed = 5
controller = "extended"
[trajectory]
start_depth_m = 0.0
[[trajectory.waypoint]]
depth_m = 0.5
rate_m_s = 0.1
hold_s = 25.0
[[current]]
t_s = 8.0
velocity_m_s = 0.02
[attitude]
roll_deg = 5.0
roll_period_s = 4.0
pitch_deg = 3.0
pitch_period_s = 6.5
[[impact]]
t_s = 12.0
force_n = 6.0
duration_s = 0.3
[[sensor_fault]]
kind = "nan"
t_s = 15.0
duration_s = 0.3
[[sensor_fault]]
kind = "spike"
t_s = 20.0
amplitude_m = 0.4
"""


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`rov-sim run` of a scenario file, with a parameter already changed on its command line."""
    d = tmp_path_factory.mktemp("run")
    (d / "short-rough.toml").write_text(SCENARIO)
    assert sim_cli.main(["run", str(d / "short-rough.toml"), "--out", str(d / "out"), "--set", "PID_KI=2"]) == 0
    return d / "out" / "run.mcap"


def test_closed_loop_what_if_resimulates_with_the_change_into_a_new_log(
        sim_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    new = tmp_path / "whatif.mcap"
    assert main([str(sim_log), "--closed-loop", "--set", "PID_KP=3", "--out", str(new)]) == 0
    out = capsys.readouterr().out
    assert "re-simulated exactly" in out and "what-if PID_KP=3" in out and f"wrote {new}" in out
    before, after = load_run(sim_log), load_run(new)
    # The what-if keeps everything of the run (the earlier --set PID_KI=2 too) but the change.
    assert after.params.initial == {**before.params.initial, "PID_KP": 3.0}
    assert after.metadata["whatif_of"] == str(sim_log) and after.metadata["whatif_set"] == {"PID_KP": 3.0}
    assert after.metadata["seed"] == before.metadata["seed"]
    t0, t1 = before.topic(TOPIC_TICK), after.topic(TOPIC_TICK)
    assert len(t0) == len(t1)
    assert np.array_equal(t0["ref"], t1["ref"])  # same mission
    z0, z1 = before.topic(TOPIC_TRUTH)["z"], after.topic(TOPIC_TRUTH)["z"]
    assert not np.array_equal(z0, z1)  # closed loop: the vehicle itself moves differently
    # The new log is a run like any other: it replays bit for bit.
    assert replay_main([str(new)]) == 0


def test_the_default_output_sits_next_to_the_log_and_never_overwrites(
        sim_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "flight.mcap"
    log.write_bytes(sim_log.read_bytes())
    assert main([str(log), "--set", "L1_GAMMA=2000"]) == 0
    assert main([str(log), "--set", "L1_GAMMA=3000"]) == 0
    assert (tmp_path / "flight-whatif.mcap").is_file() and (tmp_path / "flight-whatif-1.mcap").is_file()
    assert load_run(tmp_path / "flight-whatif-1.mcap").params.initial["L1_GAMMA"] == 3000.0
    assert main([str(log), "--set", "L1_GAMMA=3000", "--out", str(tmp_path / "flight-whatif.mcap")]) == 2
    assert "never overwrites" in capsys.readouterr().err


def test_a_log_the_scenario_does_not_reproduce_is_refused(sim_log: Path, tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    wrong = copy_with_metadata(sim_log, tmp_path / "wrong-seed.mcap", seed=99)
    assert main([str(wrong), "--set", "PID_KP=3"]) == 1
    err = capsys.readouterr().err
    assert "does not re-simulate" in err and "depth_meas" in err and err.count("\n") == 1
    assert not (tmp_path / "wrong-seed-whatif.mcap").exists()


def test_bad_input_exits_2_with_one_line(sim_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    vehicle = copy_with_metadata(sim_log, tmp_path / "vehicle.mcap", process="rov-autopilot")
    lost = copy_with_metadata(sim_log, tmp_path / "lost.mcap", scenario_file="/nowhere/x.toml", scenario="nowhere")
    for argv, message in [
        ([str(sim_log)], "needs at least one --set"),
        ([str(sim_log), "--set", "NOPE=1"], "NOPE"),
        ([str(tmp_path / "missing.mcap"), "--set", "PID_KP=3"], "no such file"),
        ([str(vehicle), "--set", "PID_KP=3"], "not a `rov-sim run` log"),
    ]:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err and "Traceback" not in err, (argv, err)
    # The scenario's text travels in the log, so a run whose scenario file is gone can still be re-flown.
    assert main([str(lost), "--set", "PID_KP=3", "--out", str(tmp_path / "lost-whatif.mcap")]) == 0
