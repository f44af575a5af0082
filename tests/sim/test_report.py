"""`rov-sim report`'s figure, as a user sees the PNG: every spike of a long log, the metrics in the
titles, the same pixels whichever process drew them, and no process left behind."""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import pty
import select
import signal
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
from sim.report_worker import ReportWorker

ROOT = Path(__file__).resolve().parents[2]
SECONDS = 300.0  # 30 000 ticks: 15 samples in each of the envelope's buckets
SPIKE_THETA_AT = 0.7  # fraction of the run: one tick of θ̂ far above its band
SPIKE_THRUST_AT = 0.4  # one tick of thruster 1
BLUE = np.array([31, 119, 180])  # matplotlib's first colour (tab:blue): θ̂ in (c), thruster 1 in (b)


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
    # x axis: the plotting area spans the figure's margins; matplotlib pads the data by 5 % a side.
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
    assert title == (f"step: extended $\\mathcal{{L}}_1$ (+PID) — settling {m['settling_time_s']:.1f} s, "
                     f"rms error on ramps {m['rms_error_ramps_m'] * 100:.2f} cm, lag {m['lag_s']:.2f} s")
    assert thrust == f"holding thrust {m['holding_thrust_n']:.2f} N total"
    assert f"holding thrust {m['holding_thrust_n']:.2f} N" in printed
    img = _pixels(out / "report.png")
    assert (img[:25].sum(axis=2) < 200).sum() > 300  # the title is drawn: dark text above panel (a)
    assert (img[320:345].sum(axis=2) < 200).sum() > 150  # and panel (b)'s


def test_a_run_logs_report_is_the_runs_own_figure_pixel_for_pixel(step_run: Path, tmp_path: Path) -> None:
    assert report_main([str(step_run / "run.mcap"), "--out", str(tmp_path)]) == 0
    assert np.array_equal(_pixels(step_run / "report.png"), _pixels(tmp_path / "report.png"))


def _fig8(curves: report.Curves, *, titles: bool = True) -> report.Fig8:
    fig = report.Fig8()
    fig.curves(curves, "extended", [(12.0, "current")])
    if titles:
        fig.titles("hold-5min", "extended", {"settling_time_s": 1.5, "rms_error_ramps_m": 0.0042, "lag_s": 0.12,
                                            "holding_thrust_n": 1.21})
    return fig


def _drawn(fig: report.Fig8, tmp_path: Path, name: str) -> np.ndarray:
    return _pixels(fig.save(tmp_path / f"{name}.png"))


def test_a_figure_drawn_in_parts_is_matplotlibs_figure_pixel_for_pixel(spikes: Path, tmp_path: Path) -> None:
    """(c) drawn by one process and (a)-(b) by another, titles drawn last: the same PNG as savefig's one draw."""
    from sim.logtools import _rebuild, load

    curves = report.Curves.of(_rebuild(load(spikes)).trace)
    whole = _fig8(curves)
    whole.figure.savefig(tmp_path / "savefig.png", dpi=report.DPI)  # matplotlib's own: one draw of everything
    reference = _pixels(tmp_path / "savefig.png")
    assert np.array_equal(_drawn(_fig8(curves), tmp_path, "one"), reference)

    parts = _fig8(curves, titles=False)
    parts.draw(panels=[2])  # what the drawing process's copy does
    lower = parts.lower_part()
    assert lower is not None and lower.shape == (990 - parts.join_row(), 1100, 4)
    parts.draw(panels=[0, 1])  # and the drawing process, meanwhile
    assert report._is_background(parts.pixels()[parts.join_row():])  # (c) left blank here
    parts.titles("hold-5min", "extended", {"settling_time_s": 1.5, "rms_error_ramps_m": 0.0042, "lag_s": 0.12,
                                          "holding_thrust_n": 1.21})  # drawn onto the canvas
    assert parts.join(lower)
    assert np.array_equal(_drawn(parts, tmp_path, "parts"), reference)


def test_parts_that_would_overlap_are_not_joined_and_the_figure_is_drawn_whole(spikes: Path,
                                                                              tmp_path: Path) -> None:
    from sim.logtools import _rebuild, load

    curves = report.Curves.of(_rebuild(load(spikes)).trace)
    for panel, y, where in ((2, 1.08, "(c) above the join"), (1, -0.08, "(b) below it"),
                            (0, 1.03, "(a) where its title goes")):
        fig = _fig8(curves, titles=False)
        fig.axes[panel].text(0.5, y, "a note", transform=fig.axes[panel].transAxes, fontsize=9)
        fig.draw(panels=[2])
        lower = fig.lower_part()
        fig.draw(panels=[0, 1])
        fig.titles("hold-5min", "extended", {"settling_time_s": 1.5, "holding_thrust_n": 1.21})
        assert (lower is None) == (panel == 2), where  # the copy sees (c) above the join itself
        assert not fig.join(lower), where  # (and the titles' case: drawn last, they would not be in turn)
        reference = _fig8(curves)
        reference.axes[panel].text(0.5, y, "a note", transform=reference.axes[panel].transAxes, fontsize=9)
        reference.titles("hold-5min", "extended", {"settling_time_s": 1.5, "holding_thrust_n": 1.21})
        reference.figure.savefig(tmp_path / "savefig.png", dpi=report.DPI)
        assert np.array_equal(_drawn(fig, tmp_path, "fig"), _pixels(tmp_path / "savefig.png")), where


def test_a_title_is_drawn_clear_of_an_axis_multiplier_and_depths_read_as_they_are(tmp_path: Path) -> None:
    """Depths of 0.1 µm get an axis multiplier ("1e−7") above panel (a), under its long title's fixed
    place: the title is then placed clear of it, as matplotlib places it. Depths of 10.000-10.001 m
    are labelled so, not as offsets from "+1e1"."""
    t = np.linspace(0.0, 60.0, 6001)
    wave = np.sin(t)

    def figure(depth: np.ndarray, staged: bool) -> report.Fig8:
        lines = {"ref": (t, depth), "depth": (t, depth), "thrust1": (t, wave), "thrust2": (t, wave),
                 "theta_hat": (t, wave), "sigma_hat": (t, -wave)}
        fig = report.Fig8()
        fig.curves(report.Curves(lines), "extended", [])
        if staged:  # titles drawn onto a drawn figure, as the drawing process does
            fig.draw()
        fig.titles("a surface hold of the tethered vehicle at the harbour wall, second attempt", "extended",
                   {"settling_time_s": 1.5, "rms_error_ramps_m": 0.0042, "lag_s": 0.12, "holding_thrust_n": 1.2})
        fig.save(tmp_path / "r.png")
        return fig

    for staged in (False, True):
        fig = figure(1e-7 * wave, staged)
        a = fig.axes[0]
        renderer = fig.figure.canvas.get_renderer()  # type: ignore[attr-defined]
        offset = a.yaxis.get_offset_text()
        assert offset.get_text()  # (the case in point)
        title, multiplier = a.title.get_window_extent(renderer), offset.get_window_extent(renderer)
        assert title.x0 < multiplier.x1  # the title is wide enough to reach over it
        assert title.y0 >= multiplier.y1 - 1, staged  # and drawn above it
        fig = figure(10.0 + 0.001 * wave, staged)
        assert not fig.axes[0].yaxis.get_offset_text().get_text()
        labels = [tick.get_text() for tick in fig.axes[0].get_yticklabels() if tick.get_text()]
        assert labels and all(9.99 < float(label.replace("\u2212", "-")) < 10.01 for label in labels), labels


def test_the_copys_part_is_taken_only_whole_and_a_late_copy_is_ended(spikes: Path) -> None:
    """What the drawing process accepts from its copy (here a process writing bytes on the same pipe)."""
    from sim.logtools import _rebuild, load
    from sim.report_worker import LowerPart

    fig = _fig8(report.Curves.of(_rebuild(load(spikes)).trace), titles=False)
    fig.draw()
    size = fig.pixels()[fig.join_row():].size
    for label, sent, wait in (("whole", size, 30.0), ("too much", size + 100, 30.0), ("cut short", size // 2, 30.0),
                              ("late", 0, 0.5)):
        read_fd, write_fd = os.pipe()
        code = (f"import os, time; os.write({write_fd}, bytes([255]) * {sent}) if {sent} else None; "
                f"time.sleep(0 if {sent} else 60)")
        copy = subprocess.Popen([sys.executable, "-c", code], pass_fds=(write_fd,))
        os.close(write_fd)
        try:
            rows = LowerPart(copy.pid, read_fd).rows(fig, timeout_s=wait)
            assert (rows is not None) == (label == "whole"), label
            if rows is not None:
                assert rows.shape == fig.pixels()[fig.join_row():].shape and (rows == 255).all()
            with pytest.raises(ProcessLookupError):  # ended and reaped, whatever it did (the late one killed)
                os.kill(copy.pid, 0)
        finally:  # (should the code under test have left it running: ours to end)
            with contextlib.suppress(ChildProcessError):
                if os.waitpid(copy.pid, os.WNOHANG) == (0, 0):
                    os.kill(copy.pid, signal.SIGKILL)
                    os.waitpid(copy.pid, 0)


def test_the_same_pixels_from_a_forked_child_a_spawned_one_and_this_process(spikes: Path,
                                                                             tmp_path: Path) -> None:
    assert report_main([str(spikes), "--out", str(tmp_path / "command")]) == 0
    reference = _pixels(tmp_path / "command" / "report.png")
    from sim.logtools import _metrics, _name, _rebuild, load

    run = load(spikes)
    rb = _rebuild(run)
    metrics = _metrics(run, rb)
    cases = {"forked": {"cores": 2, "others": 0.0}, "spawned": {"cores": 2, "others": 0.0, "method": "spawn"},
             "killed": {"cores": 2, "others": 0.0}, "one core": {"cores": 1, "others": 0.0},
             "busy": {"cores": 2, "others": 1.0}}
    for label, kw in cases.items():
        with ReportWorker.start(**kw) as w:
            assert (w.child is None) == (label in ("one core", "busy"))  # a core free for it, or none
            if label == "killed":  # the child dies before drawing: the figure is drawn here
                assert w.child is not None
                os.kill(w.child.pid, signal.SIGKILL)
                w.child.join(10)
            w.curves(report.Curves.of(rb.trace), rb.controller, rb.events)
            png = w.finish(_name(run), metrics, tmp_path / label / "report.png")
        # A child draws with a copy of itself on Linux ((c) on the other core): still the same pixels.
        expected = {"one core": "here", "busy": "here", "killed": "here"}.get(
            label, "child and its copy" if sys.platform.startswith("linux") else "child")
        assert w.drawn_by == expected, label
        assert np.array_equal(_pixels(png), reference), label
        assert multiprocessing.active_children() == []


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the copy is forked on Linux only")
def test_a_child_that_cannot_have_its_copy_draws_the_figure_whole(spikes: Path, tmp_path: Path,
                                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    import sim.report_worker

    class NoPipes:  # the child's `os`, as on a system out of descriptors
        def __getattr__(self, name: str) -> object:
            return getattr(os, name)

        def pipe(self) -> tuple[int, int]:
            raise OSError(24, "Too many open files")

    from sim.logtools import _metrics, _name, _rebuild, load

    run = load(spikes)
    rb = _rebuild(run)
    assert report_main([str(spikes), "--out", str(tmp_path / "command")]) == 0
    monkeypatch.setattr(sim.report_worker, "os", NoPipes())
    with ReportWorker.start(cores=2, others=0.0) as w:  # (forked: the child has the patched module)
        assert w.child is not None
        w.curves(report.Curves.of(rb.trace), rb.controller, rb.events)
        png = w.finish(_name(run), _metrics(run, rb), tmp_path / "report.png")
    assert w.drawn_by == "child"
    assert np.array_equal(_pixels(png), _pixels(tmp_path / "command" / "report.png"))
    assert multiprocessing.active_children() == []


def test_a_stalled_child_does_not_wedge_the_report(spikes: Path, tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    import sim.report_worker

    monkeypatch.setattr(sim.report_worker, "DRAW_TIMEOUT_S", 0.5)
    from sim.logtools import _metrics, _name, _rebuild, load

    run = load(spikes)
    rb = _rebuild(run)
    with ReportWorker.start(cores=2, others=0.0) as w:
        assert w.child is not None
        os.kill(w.child.pid, signal.SIGSTOP)  # alive, reading nothing, answering nothing
        w.curves(report.Curves.of(rb.trace), rb.controller, rb.events)
        png = w.finish(_name(run), _metrics(run, rb), tmp_path / "report.png")  # drawn here instead
        assert w.child is None
    assert _pixels(png).shape == (990, 1100, 3)
    assert multiprocessing.active_children() == []


def test_a_child_only_where_a_core_is_free_for_it() -> None:
    from sim.report_worker import core_is_free, others_running

    assert core_is_free(2, 0.0) and core_is_free(8, 5.0)  # a quiet laptop, a busy workstation
    assert not core_is_free(2, 1.0) and not core_is_free(2, 0.6) and not core_is_free(1, 0.0)
    assert others_running() >= 0.0
    if sys.platform.startswith("linux"):  # a process computing beside this one is counted (runnable throughout)
        hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        try:
            time.sleep(0.3)  # (its start-up done)
            assert others_running() >= 0.9
            assert not core_is_free(2, others_running())
        finally:
            hog.kill()
            hog.wait()


def test_no_drawing_process_outlives_the_command(step_run: Path, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    blocked = tmp_path / "out"
    (blocked / "report.png").mkdir(parents=True)  # the child cannot write its file
    assert report_main([str(step_run / "run.mcap"), "--out", str(blocked)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "report.png" in err and "Traceback" not in err
    assert multiprocessing.active_children() == []
    from sim.logtools import _metrics, _rebuild, load

    run = load(step_run / "run.mcap")
    rb = _rebuild(run)
    with ReportWorker.start(cores=2, others=0.0) as w:  # the same from the child, whatever the load now
        w.curves(report.Curves.of(rb.trace), rb.controller, rb.events)
        with pytest.raises(IsADirectoryError):
            w.finish("step", _metrics(run, rb), blocked / "report.png")
    assert multiprocessing.active_children() == []
    assert report_main([str(tmp_path / "missing.mcap")]) == 2  # (a child, if one was started, ended)
    assert "no such file" in capsys.readouterr().err
    assert multiprocessing.active_children() == []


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
    # A fresh command's child imports matplotlib itself (without the keyword docs): the same
    # pixels as `rov-sim run` drew in this process.
    assert np.array_equal(_pixels(tmp_path / "r" / "report.png"), _pixels(step_run / "report.png"))
