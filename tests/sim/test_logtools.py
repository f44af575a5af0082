"""`rov-sim report` and `rov-sim export` on real `rov-sim run` logs: the run's own metrics, figures and values."""

from __future__ import annotations

import csv
import json
import struct
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from autopilot.log import RunLogger, load_run
from autopilot.vocabulary.topics import TOPIC_PARAMS, TOPIC_TICK, TOPIC_TRUTH
from sim import cli as sim_cli
from sim.log_cli import export_main, report_main
from tests.mcap_reference import decoded_messages


def rewrite(src: Path, dst: Path, keep: Callable[[str], bool]) -> Path:
    """Copy a log (same log times, payloads and metadata) without the topics ``keep`` refuses."""
    run = load_run(src)
    with RunLogger(path=dst, threaded=False, metadata=dict(run.metadata)) as logger:
        for topic, log_time, payload in decoded_messages(src):
            if keep(topic):
                logger.log(topic, payload, log_time)
    return dst


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`rov-sim run rough-water`: run.mcap, metrics.json and report.png, as a user gets them."""
    out = tmp_path_factory.mktemp("run")
    assert sim_cli.main(["run", "rough-water", "--out", str(out)]) == 0
    return out


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    w, h = struct.unpack(">II", data[16:24])
    return w, h


def test_report_of_a_run_log_is_the_runs_own_report(run_dir: Path, tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "report"
    assert report_main([str(run_dir / "run.mcap"), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"wrote {out / 'metrics.json'}, {out / 'report.png'}" in printed
    from_log = json.loads((out / "metrics.json").read_text())
    from_run = json.loads((run_dir / "metrics.json").read_text())
    assert from_log.keys() == from_run.keys()
    from_log.pop("wall_s"), from_run.pop("wall_s")
    assert from_log == from_run  # settling, errors, lag, holding thrust, every recovery: identical
    assert len(from_log["recoveries"]) >= 1
    assert _png_size(out / "report.png") == _png_size(run_dir / "report.png")
    assert (out / "report.png").stat().st_size > 30_000  # three panels of curves, not an empty figure


def test_report_defaults_to_a_directory_next_to_the_log(run_dir: Path, tmp_path: Path) -> None:
    log = tmp_path / "flight.mcap"
    log.write_bytes((run_dir / "run.mcap").read_bytes())
    assert report_main([str(log)]) == 0
    assert (tmp_path / "flight-report" / "metrics.json").is_file()
    assert (tmp_path / "flight-report" / "report.png").is_file()


def test_report_of_a_log_without_truth_uses_what_the_log_has(run_dir: Path, tmp_path: Path,
                                                             capsys: pytest.CaptureFixture[str]) -> None:
    log = rewrite(run_dir / "run.mcap", tmp_path / "no-truth.mcap", lambda topic: topic != TOPIC_TRUTH)
    out = tmp_path / "r"
    assert report_main([str(log), "--out", str(out)]) == 0
    assert "no /sitl/truth" in capsys.readouterr().out
    m = json.loads((out / "metrics.json").read_text())
    run = load_run(log)
    ticks = run.topic(TOPIC_TICK)
    p = run.params.initial
    thrust = p["THR_K"] * (p["THR_T1"] * ticks["volts1"] + p["THR_T2"] * ticks["volts2"])
    holds = (ticks["ref_rate"] == 0.0) & (ticks["ref"] > 0.0)
    assert m["holding_thrust_n"] == pytest.approx(float(np.mean(thrust[holds])), rel=1e-12)
    assert m["rms_error_m"] > 0.0 and _png_size(out / "report.png")[0] > 0


def test_export_writes_one_csv_per_topic_with_the_logged_values(run_dir: Path, tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "csv"
    assert export_main([str(run_dir / "run.mcap"), "--csv", str(out)]) == 0
    run = load_run(run_dir / "run.mcap")
    assert sorted(p.name for p in out.iterdir()) == sorted(
        name.strip("/").replace("/", "_") + ".csv" for name in run.topics)
    assert f"controller_tick.csv ({len(run.topic(TOPIC_TICK))} rows)" in capsys.readouterr().out
    with open(out / "controller_tick.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    ticks = run.topic(TOPIC_TICK)
    assert len(rows) == len(ticks)
    assert [int(r["log_time_ns"]) for r in rows] == ticks.log_time_ns.tolist()
    for name in ("depth_meas", "u_a", "volts1", "theta_hat"):
        back = np.array([float(r[name]) if r[name] else np.nan for r in rows])
        logged = ticks[name]
        assert np.array_equal(back, logged, equal_nan=True)  # exact: repr round-trips every double
    assert any(r["depth_meas"] == "" for r in rows)  # dropouts are empty cells
    with open(out / "params.csv", newline="") as fh:
        (params,) = list(csv.DictReader(fh))
    assert json.loads(params["values"]) == run.params.initial


def test_bad_files_exit_2_with_one_line(tmp_path: Path, run_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x89PNG not a log at all")
    params_only = rewrite(run_dir / "run.mcap", tmp_path / "params-only.mcap", lambda topic: topic == TOPIC_PARAMS)
    cases: list[tuple[Callable[[list[str]], int], list[str], str]] = [
        (report_main, [str(tmp_path / "missing.mcap")], "no such file"),
        (report_main, [str(junk)], "not an MCAP file"),
        (report_main, [str(params_only)], "no /controller/tick"),
        (report_main, [], "required"),
        (export_main, [str(tmp_path / "missing.mcap"), "--csv", str(tmp_path / "c")], "no such file"),
        (export_main, [str(junk), "--csv", str(tmp_path / "c")], "not an MCAP file"),
        (export_main, [str(run_dir / "run.mcap")], "--csv"),
    ]
    for fn, argv, message in cases:
        assert fn(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err and "Traceback" not in err, (argv, err)
    assert not (tmp_path / "c").exists()


def test_an_output_that_cannot_be_written_exits_1(run_dir: Path, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert report_main([str(run_dir / "run.mcap"), "--out", str(blocker)]) == 1
    assert export_main([str(run_dir / "run.mcap"), "--csv", str(blocker)]) == 1
    assert capsys.readouterr().err.count("\n") == 2
