"""rov-sim: what a user types and what they get back."""

import json

import pytest

from autopilot.log import load_run
from sim.cli import main
from sim.metrics import METRIC_KEYS

SHORT = """
duration_s = 12.0
[trajectory]
[[trajectory.waypoint]]
depth_m = 0.3
ramp_s = 6.0
hold_s = 6.0
"""


@pytest.fixture
def short(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    return str(path)


def test_scenarios_lists_the_shipped_ones(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in ("paper-tracking", "paper-disturbance", "buoyancy-change", "step"):
        assert name in out


def test_run_writes_metrics_report_and_log(short, tmp_path, capsys):
    out_dir = tmp_path / "out"
    assert main(["run", short, "--controller", "l1", "--out", str(out_dir), "--json"]) == 0
    metrics = json.loads((out_dir / "metrics.json").read_text())
    assert tuple(metrics) == METRIC_KEYS
    assert (out_dir / "report.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(load_run(out_dir / "run.mcap").topic("/controller/tick")) == 1200
    printed = capsys.readouterr().out
    assert json.loads(printed[printed.index("{"):]) == metrics


def test_run_without_log(short, tmp_path):
    assert main(["run", short, "--out", str(tmp_path / "o"), "--no-log", "--set", "PID_KP=12"]) == 0
    assert not (tmp_path / "o" / "run.mcap").exists()


def test_compare_overlays_the_three_controllers(short, tmp_path):
    assert main(["compare", short, "--out", str(tmp_path / "c")]) == 0
    data = json.loads((tmp_path / "c" / "metrics.json").read_text())
    assert set(data) == {"pid", "l1", "extended"}
    assert (tmp_path / "c" / "compare.png").exists()


def test_batch_prints_percentiles_and_writes_csv(short, tmp_path, capsys):
    args = ["batch", short, "--runs", "3", "--seed", "4", "--out", str(tmp_path / "b"), "--workers", "1",
            "--controller", "extended", "--vary", "mass=0.2"]
    assert main(args) == 0
    out = capsys.readouterr()
    assert "p95" in out.out and "extended" in out.out and "100%" in out.err
    assert len((tmp_path / "b" / "batch.csv").read_text().splitlines()) == 4


@pytest.mark.parametrize("argv, message", [
    (["run", "no-such-scenario"], "unknown scenario"),
    (["run", "step", "--set", "PID_KP=-3"], "PID_KP"),
    (["run", "step", "--set", "NOPE=1"], "unknown parameter"),
    (["run", "step", "--controller", "mpc"], "invalid choice"),
    (["batch", "step", "--runs", "0"], "--runs"),
    (["batch", "step", "--runs", "2", "--vary", "colour=0.1"], "cannot vary"),
    ([], "required"),
])
def test_errors_are_one_line_and_a_non_zero_exit(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) != 0
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_a_bad_scenario_file_names_file_and_key(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SHORT.replace("depth_m = 0.3", "depth_m = -0.3"))
    assert main(["run", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert f"{bad}: trajectory.waypoint[0].depth_m: " in err and "above the surface" in err
