"""Replay: a simulator run's MCAP log feeds the same dashboard, with play/pause, speed, seek and step."""

from __future__ import annotations

import asyncio
import math
import re
from pathlib import Path

import numpy as np
import pytest
from gcs_helpers import text_of, wait_for
from textual.widgets import DataTable, RichLog

from autopilot.log import RunLogger, load_run
from rovgcs.app import GcsApp
from rovgcs.replay import ReplayData, ReplaySource
from rovgcs.screens.mission import MissionScreen
from rovgcs.screens.parameters import ParametersScreen
from sim.runner import run as run_scenario
from sim.scenario import load as load_scenario

#: One xdist worker runs this module: its module fixtures (the two logs) are built once, not once per worker.
pytestmark = pytest.mark.xdist_group("test-gcs-replay")


@pytest.fixture(scope="module")
def step_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, float]]:
    """A real 60 s run of the shipped ``step`` scenario, logged by the real recorder."""
    path = tmp_path_factory.mktemp("replay") / "step.mcap"
    scenario = load_scenario("step")
    with RunLogger(path=path, scenario=scenario.name, threaded=False) as logger:
        result = run_scenario(scenario, logger=logger)
    return path, result.metrics


def test_replay_data_matches_the_run(step_log: tuple[Path, dict[str, float]]) -> None:
    path, metrics = step_log
    data = ReplayData(load_run(path))
    # From the logger's start: the runner starts its clock a little later (more on a loaded machine).
    assert data.duration == pytest.approx(60.0, abs=0.2)
    assert len(data.t) == 6000
    ours = data.tracking_metrics()
    for key in ("rms_error_m", "max_error_m", "settling_time_s", "overshoot_m", "holding_thrust_n"):
        assert ours[key] == pytest.approx(metrics[key], rel=1e-6), key
    state = data.state_at(30.0)
    assert state.reference == pytest.approx(0.5) and state.armed and state.mode_name == "AUTO"
    assert abs(state.depth - 0.5) < 0.05
    assert [w.depth for w in data.waypoints] == [0.5]


def test_dashboard_plays_seeks_and_steps(step_log: tuple[Path, dict[str, float]]) -> None:
    path, _ = step_log

    async def run() -> None:
        source = ReplaySource(path, playing=False)
        app = GcsApp(source)
        async with app.run_test(size=(150, 45)) as pilot:
            bar = app.screen.query_one("#linkbar")
            await wait_for(pilot, lambda: "REPLAY step.mcap" in text_of(bar), what="the replay line")
            assert "paused" in text_of(bar) and re.search(r"/ 60\.\d s", text_of(bar))
            await wait_for(pilot, lambda: "rms error" in text_of(app.screen.query_one("#metrics")))
            assert "0.0348 m" in text_of(app.screen.query_one("#metrics"))

            await pilot.press("t")
            app.screen.query_one("#answer").value = "30"
            await pilot.press("enter")
            await wait_for(pilot, lambda: "   30.0 / 60." in text_of(app.screen.query_one("#linkbar")))
            await wait_for(pilot, lambda: "reference 0.500 m" in text_of(app.screen.query_one("#vehicle")))
            assert "ARMED" in text_of(app.screen.query_one("#vehicle"))
            assert len(app.model.history) > 2000  # the whole past up to t = 30 s, for the plot window
            plot = app.screen.query_one("#plot-depth")
            await wait_for(pilot, lambda: "⠀" not in text_of(plot) and any(0x2800 < ord(c) <= 0x28FF
                                                                         for c in text_of(plot)))

            await pilot.press("full_stop")  # step 1 s
            await wait_for(pilot, lambda: "   31.0 / 60." in text_of(app.screen.query_one("#linkbar")))
            await pilot.press("left")  # back 10 s
            await wait_for(pilot, lambda: "   21.0 / 60." in text_of(app.screen.query_one("#linkbar")))

            await pilot.press("plus", "plus", "plus")  # ×1 → ×2 → ×5 → ×10
            assert source.speed == 10.0
            await pilot.press("space")
            await wait_for(pilot, lambda: source.position > 25.0, what="playback at ×10")
            assert "playing" in text_of(app.screen.query_one("#linkbar"))
            await pilot.press("space")
            paused_at = source.position
            await pilot.pause(0.3)
            assert source.position == paused_at and not source.playing

    asyncio.run(run())


def test_mission_and_parameters_show_the_log_read_only(step_log: tuple[Path, dict[str, float]]) -> None:
    path, _ = step_log

    async def run() -> None:
        app = GcsApp(ReplaySource(path, playing=False))
        async with app.run_test(size=(150, 45)) as pilot:
            await wait_for(pilot, lambda: app.model.vehicle_mission is not None, what="the log's trajectory")
            await pilot.press("f2")
            assert isinstance(app.screen, MissionScreen)
            assert app.model.mission[0].depth == 0.5
            assert not app.screen.check_action("upload", ())
            await pilot.press("f3")
            assert isinstance(app.screen, ParametersScreen)
            table = app.screen.query_one("#params", DataTable)
            await wait_for(pilot, lambda: str(table.get_row("PID_KP")[1]) == "8", what="the logged values")
            assert "parameters as recorded in the log" in text_of(app.screen.query_one("#param-progress"))
            await pilot.press("e")
            assert isinstance(app.screen, ParametersScreen), "no editing in a replay"

    asyncio.run(run())


def test_message_log_is_stamped_with_the_log_time(step_log: tuple[Path, dict[str, float]]) -> None:
    """Each line of the message log carries the time of the log (vehicle) it came from, not the GCS's clock."""
    path, _ = step_log

    async def run() -> None:
        source = ReplaySource(path, playing=False)
        app = GcsApp(source)
        async with app.run_test(size=(150, 45)) as pilot:
            await wait_for(pilot, lambda: "REPLAY step.mcap" in text_of(app.screen.query_one("#linkbar")))
            source.seek(30.0)
            await wait_for(pilot, lambda: any(not line.local for line in app.model.log), what="the log's events")
            data = ReplayData(load_run(path))
            logged = [(round(e.t, 3), e.text) for e in data.events_between(-1.0, 30.0)]
            assert logged, "the run logs events"
            shown = [(round(line.time, 3), line.text) for line in app.model.log if not line.local]
            assert shown == logged
            rich_log = app.screen.query_one("#log", RichLog)

            def rendered() -> list[str]:
                return ["".join(seg.text for seg in strip) for strip in rich_log.lines]

            first_event = f"{logged[0][0]:7.1f} veh {logged[0][1]}"
            # The RichLog renders on its next refresh, after the model has the line.
            await wait_for(pilot, lambda: any(r.startswith(first_event[:30]) for r in rendered()),
                           what=f"{first_event!r} in the message log")
            assert any(r.startswith("    0.0 gcs replaying step.mcap") for r in rendered()), rendered()

    asyncio.run(run())


T0 = 1_797_000_000_000_000_000


@pytest.fixture(scope="module")
def guided_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """100 s at 100 Hz in small chunks: AUTO holding 0.5 m, then a GUIDED step to 1.0 m at t = 60 s.

    ẑ (z_obs) trails the step: error −0.209 m at the step, decaying; the measured depth is noisy
    (±5 cm), the observer rate w_obs a steady ±0.005 m/s during the holds.
    """
    path = tmp_path_factory.mktemp("guided") / "guided.mcap"
    rng = np.random.default_rng(3)
    with RunLogger(path=path, threaded=False, chunk_size=32768, scenario="guided-test") as logger:
        start = logger.start_time_ns
        logger.log("/params", {"version": 1, "values": {"THR_VMAX": 12.0}, "changed": [], "source": "test"}, start)
        for k in range(10_000):
            t = k * 0.01
            guided = t >= 60.0
            ref = 1.0 if guided else 0.5
            z = 1.0 - 0.209 * math.exp(-(t - 60.0) / 2.0) if guided else 0.5 + 0.002 * math.sin(t)
            w = 0.005 if k % 2 else -0.005
            rec = {"tick": k, "t_sim": t, "dt": 0.01, "depth_meas": z + float(rng.normal(0, 0.05)), "ref": ref,
                   "ref_rate": 0.0, "roll": 0.0, "pitch": 0.0, "active": True, "mode": 4 if guided else 3,
                   "armed": True, "params_version": 1, "z_obs": z, "w_obs": w, "z_hat": z, "w_hat": w,
                   "theta_hat": 0.1, "sigma_hat": 0.2, "u_a": 0.0, "u_m": 0.0, "u_pid": 0.0, "force_cmd": 1.0,
                   "force": 1.0, "volts1": 3.0, "volts2": 3.0, "saturated": 0}
            logger.log("/controller/tick", rec, start + 10_000_000 * (k + 1))
    return path


def test_replay_shows_the_logged_rate_and_depth_not_a_difference_of_noisy_depth(guided_log: Path) -> None:
    data = ReplayData(load_run(guided_log))
    for t in (10.005, 30.015, 99.0):
        s = data.state_at(t)
        assert abs(s.depth_rate) == pytest.approx(0.005)  # the logged ŵ, as LOCAL_POSITION_NED.vz live
        i = data.index_at(t) - 1
        assert s.depth == data.run.topic("/controller/tick").z_obs[i]  # ẑ, as LOCAL_POSITION_NED.z live


def test_metrics_say_the_mode_and_span_they_cover(guided_log: Path) -> None:
    data = ReplayData(load_run(guided_log))
    errors = data.error_metrics()
    assert set(errors) == {"AUTO", "GUIDED"}
    assert errors["GUIDED"]["max_abs"] == pytest.approx(0.209, abs=1e-6)
    assert errors["GUIDED"]["signed"] == pytest.approx(-0.209, abs=1e-6)
    assert errors["GUIDED"]["at"] == pytest.approx(60.01, abs=0.02)
    assert errors["GUIDED"]["t0"] == pytest.approx(60.01, abs=0.02) and errors["GUIDED"]["t1"] > 99.9
    assert errors["AUTO"]["max_abs"] < 0.003 and errors["AUTO"]["t1"] < 60.01
    rows = dict(data.metrics())
    assert rows[" GUIDED"].startswith("60.0–100.0 s") and rows[" AUTO"].startswith("0.0–60.0 s")
    text = "\n".join(f"{k} {v}" for k, v in data.metrics())
    assert "0.209 m at 60.0 s" in text


def test_a_log_opens_from_its_index_and_decodes_only_around_the_position(
        guided_log: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from autopilot.log import chunks as chunks_mod
    from autopilot.log.index import read_index

    n_chunks = len(read_index(guided_log).chunks)
    read: list[int] = []
    real = chunks_mod.read_chunk
    monkeypatch.setattr(chunks_mod, "read_chunk", lambda fd, info: (read.append(info.offset), real(fd, info))[1])
    data = ReplayData.open(guided_log)
    assert not data.complete and data.duration == pytest.approx(100.0, abs=0.05)
    s = data.state_at(80.0)
    assert s.mode_name == "GUIDED" and s.reference == 1.0 and abs(s.time - 80.0) < 0.011
    samples = data.samples_between(50.0, 80.0)
    assert len(samples) == 3000 and samples[-1].t == s.time
    assert len(read) < n_chunks / 2, (len(read), n_chunks)
    assert "reading the log" in dict(data.metrics())["whole-run metrics"]
    fractions: list[float] = []
    data.load_all(fractions.append)
    assert data.complete and fractions[-1] == 1.0 and len(data.t) == 10_000
    assert data.error_metrics()["GUIDED"]["max_abs"] == pytest.approx(0.209, abs=1e-6)
    assert data.state_at(80.0) == s


def test_dashboard_shows_the_logged_rate_and_per_mode_metrics(guided_log: Path) -> None:
    async def run() -> None:
        source = ReplaySource(guided_log, playing=False)
        app = GcsApp(source)
        async with app.run_test(size=(150, 45)) as pilot:
            await wait_for(pilot, lambda: source.loaded, timeout=30.0, what="the background read of the run")
            source.seek(30.0)
            vehicle = app.screen.query_one("#vehicle")
            await wait_for(pilot, lambda: "rate      -0.005 m/s" in text_of(vehicle)
                           or "rate      +0.005 m/s" in text_of(vehicle), timeout=15.0, what="the logged rate")
            metrics = app.screen.query_one("#metrics")
            await wait_for(pilot, lambda: "GUIDED" in text_of(metrics), timeout=15.0, what="per-mode metrics")
            assert "0.209 m at 60.0 s" in text_of(metrics)

    asyncio.run(run())


def test_whole_run_metrics_are_computed_by_the_loader_and_the_playback_thread_never_waits(
        guided_log: Path) -> None:
    """An hour's metrics take a third of a second: a seek or a frame asked for meanwhile gets
    "computing …" at once instead of computing them a second time in the playback thread."""
    import threading

    started, release = threading.Event(), threading.Event()

    class HeldMetrics(ReplayData):  # the real metrics, held at their start until the test releases them
        def tracking_metrics(self) -> dict[str, float]:
            started.set()
            assert release.wait(10)
            return super().tracking_metrics()

    data = HeldMetrics.open(guided_log)
    loader = threading.Thread(target=data.load_all)
    loader.start()
    try:
        assert started.wait(30), "the loader never started the metrics"
        assert data.complete  # the ticks are in: the playback thread may seek and draw the whole past
        rows = dict(data.metrics())
        assert rows["whole-run metrics"] == "computing …" and "ticks" not in rows
        s = data.state_at(80.0)
        assert s.mode_name == "GUIDED"
    finally:
        release.set()
        loader.join(30)
    assert not loader.is_alive()
    rows = dict(data.metrics())
    assert rows["ticks"] == "10000" and " GUIDED" in rows
