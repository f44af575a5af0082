"""The lockstep runner: deterministic, the same loop as the autopilot on SitlHardware, logged to MCAP."""

import math
import time

import numpy as np
import pytest

from autopilot.core.controller import ControlInputs, DepthController
from autopilot.core.trajectory import Trajectory
from autopilot.log import RunLogger, load_run
from autopilot.vocabulary.topics import TOPIC_TICK, TOPIC_TRUTH
from sim import runner, scenario
from sim.metrics import METRIC_KEYS
from sim.sitl import SitlHardware

SHORT = scenario.parse("""
duration_s = 20.0
seed = 9
[trajectory]
[[trajectory.waypoint]]
depth_m = 0.5
ramp_s = 10.0
hold_s = 10.0
[[impact]]
t_s = 15.0
displacement_m = 0.05
""", "short.toml")


def test_same_seed_same_run_other_seed_other_noise():
    a = runner.run(SHORT, "extended")
    b = runner.run(SHORT, "extended")
    c = runner.run(SHORT, "extended", seed=10)
    assert np.array_equal(a.trace.depth, b.trace.depth) and np.array_equal(a.trace.volts1, b.trace.volts1)
    assert not np.array_equal(a.trace.depth_meas, c.trace.depth_meas)


def test_metrics_have_exactly_the_issue_keys():
    m = runner.run(SHORT, "pid").metrics
    assert tuple(m) == METRIC_KEYS
    assert m["sim_s"] == pytest.approx(20.0) and m["wall_s"] > 0.0
    assert [r["t_s"] for r in m["recoveries"]] == [15.0]


def test_the_autopilot_loop_on_sitl_hardware_flies_exactly_like_the_runner():
    # What the autopilot does each tick with --sitl: read the sensor, step the core, write, advance.
    ref = runner.run(SHORT, "extended")
    hw = SitlHardware(SHORT)
    ctl = DepthController(SHORT.controller_params("extended"))
    traj = Trajectory(SHORT.waypoints)
    depths = []
    for k in range(round(SHORT.duration_s / ctl.dt)):
        r, rd = traj.sample(k * ctl.dt)
        depths.append(hw.truth()["z"])
        out = ctl.step(ControlInputs(depth=hw.read_depth(), ref=r, ref_rate=rd))
        hw.write_volts(out.volts1, out.volts2)
        hw.advance(ctl.dt)
    assert np.array_equal(np.array(depths), ref.trace.depth)


def test_controllers_differ_as_the_paper_says_on_a_ramp():
    lag = {c: runner.run(SHORT, c).metrics["lag_s"] for c in ("pid", "l1", "extended")}
    assert lag["extended"] < lag["pid"] < lag["l1"]


def test_a_logged_run_reads_back_tick_for_tick(tmp_path):
    path = tmp_path / "run.mcap"
    with RunLogger(path=path, threaded=False, scenario=SHORT.name) as logger:
        res = runner.run(SHORT, "extended", logger=logger)
    log = load_run(path)
    ticks, truth = log.topic(TOPIC_TICK), log.topic(TOPIC_TRUTH)
    n = res.trace.t.size
    assert len(ticks) == n and len(truth) == n
    np.testing.assert_array_equal(truth["z"], res.trace.depth)
    np.testing.assert_array_equal(ticks["volts1"], res.trace.volts1)
    assert log.params.initial["CTL_TYPE"] == 2.0
    assert any("impact" in e.message for e in log.events)


def test_a_logged_run_starts_where_its_log_starts_however_long_the_set_up(tmp_path):
    """Log time = the log's start + t_sim: a replay's time axis puts the run's first tick at 0 s,
    even when the run began a while after the logger was opened (a loaded machine, imports)."""
    path = tmp_path / "run.mcap"
    with RunLogger(path=path, threaded=False, scenario=SHORT.name) as logger:
        time.sleep(0.3)  # (set-up between opening the log and the first tick)
        runner.run(SHORT, "extended", logger=logger)
    log = load_run(path)
    ticks = log.topic(TOPIC_TICK)
    offsets = (ticks.log_time_ns - log.start_time_ns) / 1e9
    np.testing.assert_allclose(offsets, ticks["t_sim"], atol=1e-6)


def test_realtime_pacing_takes_the_simulated_time_on_the_wall_clock():
    sc = scenario.parse("duration_s = 0.3\n[trajectory]\n[[trajectory.waypoint]]\ndepth_m = 0.1\nramp_s = 1.0\n",
                        "rt.toml")
    t0 = time.perf_counter()
    res = runner.run(sc, "extended", realtime=1.0)
    assert time.perf_counter() - t0 >= 0.29
    assert math.isclose(res.metrics["sim_s"], 0.3)
