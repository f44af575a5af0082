"""`rov-sim report`'s figure, as a user sees the PNG: every spike of a long log, the metrics in the
titles, the same figure as the run's own, and clear errors."""

from __future__ import annotations

import json
import os
import pty
import select
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from autopilot.log import RunLogger
from autopilot.vocabulary.params import defaults
from autopilot.vocabulary.topics import TOPIC_PARAMS, TOPIC_TICK, TOPIC_TRUTH
from sim import cli as sim_cli
from sim import report
from sim.log_cli import report_main

ROOT = Path(__file__).resolve().parents[2]
SECONDS = 300.0  # 30 000 ticks: 15 samples in each of the envelope's buckets
SPIKE_THETA_AT = 0.7  # fraction of the run: one tick of θ̂ far above its band
SPIKE_THRUST_AT = 0.4  # one tick of thruster 1
BLUE = np.array([31, 119, 180])  # tab:blue: θ̂ in (c), thruster 1 in (b)


def _write_log(path: Path) -> Path:
    """Five minutes of a vehicle holding 0.5 m, written by the logger as a run writes it, with noisy
    estimates, and one tick of θ̂ and one of thruster 1 far outside their bands."""
    n = int(SECONDS * 100)
    rng = np.random.default_rng(7)
    t = np.arange(n) * 0.01
    theta = 1.0 + 0.3 * rng.standard_normal(n)
    sigma = -2.0 + 0.5 * rng.standard_normal(n)
    thrust = 0.6 + 0.05 * rng.standard_normal(n)
    depth = 0.5 + 0.002 * rng.standard_normal(n)
    k_theta, k_thrust = int(SPIKE_THETA_AT * n) + 7, int(SPIKE_THRUST_AT * n) + 3  # inside a bucket
    theta[k_theta] = 25.0
    thrust[k_thrust] = 6.0
    t0 = 1_766_000_000 * 10**9
    with RunLogger(path=path, threaded=False, metadata={"scenario": "hold-5min"}) as logger:
        logger.log(TOPIC_PARAMS, {"version": 1, "values": defaults(), "changed": [], "source": "test"}, t0)
        for k in range(n):
            ns = t0 + k * 10_000_000
            logger.log(TOPIC_TICK, {
                "tick": k, "t_sim": float(t[k]), "dt": 0.01, "depth_meas": float(depth[k]), "ref": 0.5,
                "ref_rate": 0.0, "roll": 0.0, "pitch": 0.0, "active": True, "mode": 3, "armed": True,
                "params_version": 1, "theta_hat": float(theta[k]), "sigma_hat": float(sigma[k]),
                "force_cmd": float(2 * thrust[k]), "force": float(2 * thrust[k]), "volts1": 1.0, "volts2": 1.0,
                "saturated": 0}, ns)
            logger.log(TOPIC_TRUTH, {"t_sim": float(t[k]), "z": float(depth[k]), "w": 0.0,
                                     "thrust1": float(thrust[k]), "thrust2": 0.6, "disturbance_force": 0.0,
                                     "buoyancy": 0.0, "current": 0.0}, ns)
    return path


@pytest.fixture(scope="module")
def spikes(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _write_log(tmp_path_factory.mktemp("logs") / "spikes.mcap")


@pytest.fixture(scope="module")
def step_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`rov-sim run step`: run.mcap, metrics.json and report.png, as a user gets them."""
    out = tmp_path_factory.mktemp("step")
    assert sim_cli.main(["run", "step", "--out", str(out)]) == 0
    return out


def _pixels(path: Path) -> np.ndarray:
    with Image.open(path) as im:
        assert im.size == (1100, 990)  # 10 × 9 in at 110 dpi, as ever
        return np.asarray(im.convert("RGB")).astype(int)


def _tallest_blue_run(img: np.ndarray, rows: slice, x_frac: float) -> int:
    """Longest vertical run of θ̂/thruster-1 blue pixels in the columns where ``x_frac`` of the run is drawn."""
    # x axis: the plotting area spans the figure's margins; the data are padded by 5 % a side.
    left, right = 0.075 * 1100, 0.985 * 1100
    x = left + (x_frac + 0.05) / 1.1 * (right - left)
    cols = img[rows, int(x) - 6:int(x) + 7]
    blue = np.abs(cols - BLUE).sum(axis=2) < 90
    best = 0
    for c in range(blue.shape[1]):
        run = 0
        for v in blue[:, c]:
            run = run + 1 if v else 0
            best = max(best, run)
    return best


PANEL_B, PANEL_C = slice(340, 630), slice(655, 935)  # rows of panels (b) and (c) (fixed margins)


def test_a_one_tick_spike_in_five_minutes_of_log_is_drawn_at_its_height(spikes: Path,
                                                                        tmp_path: Path) -> None:
    assert report_main([str(spikes), "--out", str(tmp_path)]) == 0
    img = _pixels(tmp_path / "report.png")
    # The spike stretches the axis: where it is, a line across most of the panel's height; elsewhere
    # the band of the noisy signal, a few pixels high.
    assert _tallest_blue_run(img, PANEL_C, SPIKE_THETA_AT) > 150
    assert _tallest_blue_run(img, PANEL_B, SPIKE_THRUST_AT) > 150
    for elsewhere in (0.2, 0.55, 0.9):
        assert _tallest_blue_run(img, PANEL_C, elsewhere) < 50
        assert _tallest_blue_run(img, PANEL_B, elsewhere) < 50


def test_the_envelope_keeps_every_extreme_and_the_gaps() -> None:
    rng = np.random.default_rng(3)
    n = 360_000  # an hour at 100 Hz
    t = np.arange(n) * 0.01
    y = rng.standard_normal(n)
    y[123_457] = 40.0
    y[300_001] = -40.0
    y[200_000:200_500] = np.nan  # five seconds without a value
    tt, yy = report.envelope(t, y)
    assert len(yy) <= 2 * report.BUCKETS + 2 and report.BUCKETS >= 2 * 1000  # two buckets a pixel column
    assert np.all(np.diff(tt) > 0)  # in time order, each sample once
    assert 40.0 in yy and -40.0 in yy
    assert tt[0] == t[0] and tt[-1] == t[-1]
    assert np.isnan(yy).any()  # the gap is still a gap
    per = -(-n // report.BUCKETS)
    for k in range(0, n, 50 * per):  # each bucket's min and max are there
        block = y[k:k + per]
        if np.isfinite(block).any():
            assert np.nanmax(block) in yy and np.nanmin(block) in yy
    short = np.arange(1000.0)
    assert np.array_equal(report.envelope(short, short)[1], short)  # short series: every sample


def test_the_titles_hold_the_metrics_of_metrics_json(step_run: Path, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r"
    assert report_main([str(step_run / "run.mcap"), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    m = json.loads((out / "metrics.json").read_text())
    with Image.open(out / "report.png") as im:
        title, thrust = im.text["Title"], im.text["Description"]
    assert title == (f"step: extended ℒ₁ (+PID) — settling {m['settling_time_s']:.1f} s, "
                     f"rms error on ramps {m['rms_error_ramps_m'] * 100:.2f} cm, lag {m['lag_s']:.2f} s")
    assert thrust == f"holding thrust {m['holding_thrust_n']:.2f} N total"
    assert f"holding thrust {m['holding_thrust_n']:.2f} N" in printed
    img = _pixels(out / "report.png")
    assert (img[:25].sum(axis=2) < 200).sum() > 300  # the title is drawn: dark text above panel (a)
    assert (img[320:345].sum(axis=2) < 200).sum() > 150  # and panel (b)'s


def test_a_run_logs_report_is_the_runs_own_figure_pixel_for_pixel(step_run: Path, tmp_path: Path) -> None:
    assert report_main([str(step_run / "run.mcap"), "--out", str(tmp_path)]) == 0
    assert np.array_equal(_pixels(step_run / "report.png"), _pixels(tmp_path / "report.png"))


def test_an_unwritable_report_is_one_line_and_loses_the_metrics_file_not(step_run: Path, tmp_path: Path,
                                                                       capsys: pytest.CaptureFixture[str]) -> None:
    blocked = tmp_path / "out"
    (blocked / "report.png").mkdir(parents=True)  # the figure cannot be written
    assert report_main([str(step_run / "run.mcap"), "--out", str(blocked)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "report.png" in err and "Traceback" not in err
    assert json.loads((blocked / "metrics.json").read_text())["settling_time_s"] > 0  # written before the figure
    assert report_main([str(tmp_path / "missing.mcap")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_a_progress_bar_on_a_terminal_and_the_runs_own_pixels(step_run: Path, tmp_path: Path) -> None:
    master, slave = pty.openpty()
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "sim.cli", "report", str(step_run / "run.mcap"), "--out",
                             str(tmp_path / "r")], stdout=subprocess.DEVNULL, stderr=slave, env=env)
    os.close(slave)
    seen = b""
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 0.5)
            if ready:
                try:
                    chunk = os.read(master, 4096)
                except OSError:  # the terminal closed: the command has ended
                    break
                if not chunk:
                    break
                seen += chunk
            elif proc.poll() is not None:
                break
        assert proc.wait(timeout=60) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(master)
    assert b"reading run.mcap [" in seen and b"100 %" in seen
    assert seen.endswith(b"\r\x1b[K")  # erased when done
    # A fresh command: the same pixels as `rov-sim run` drew in this process.
    assert np.array_equal(_pixels(tmp_path / "r" / "report.png"), _pixels(step_run / "report.png"))
