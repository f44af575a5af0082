"""export_csv writes one CSV per topic whose cells read back as the logged values."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from autopilot.log import export_csv, load_run
from autopilot.log.export import csv_file_name
from autopilot.vocabulary.topics import TOPIC_MAVLINK_IN, TOPIC_PARAMS, TOPIC_TICK, TOPICS


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_one_csv_per_topic_with_exact_values(run_writer, tmp_path: Path) -> None:
    exp = run_writer()
    out = tmp_path / "csv"
    written = export_csv(exp.path, out)
    assert sorted(p.name for p in written) == sorted(csv_file_name(t) for t in TOPICS)
    assert (out / "controller_tick.csv").exists() and (out / "mavlink_in.csv").exists()

    rows = _rows(out / "controller_tick.csv")
    assert list(rows[0]) == ["log_time_ns", *TOPICS[TOPIC_TICK].field_names]
    assert len(rows) == exp.n_ticks
    for row, logged, t in zip(rows, exp.payloads[TOPIC_TICK], exp.log_times[TOPIC_TICK], strict=True):
        assert int(row["log_time_ns"]) == t
        assert int(row["tick"]) == logged["tick"] and row["armed"] == "1"
        for f in ("ref", "force", "theta_hat", "volts1", "u_pid"):
            assert float(row[f]) == logged[f]  # bit for bit: floats are written as repr
        if math.isnan(logged["depth_meas"]):
            assert row["depth_meas"] == ""
        else:
            assert float(row["depth_meas"]) == logged["depth_meas"]

    params = _rows(out / "params.csv")
    assert [int(r["version"]) for r in params] == [1, 2]
    assert json.loads(params[1]["changed"]) == ["PID_KP"]
    assert json.loads(params[1]["values"])["PID_KP"] == 9.5
    frames = _rows(out / "mavlink_in.csv")
    assert [r["msg_type"] for r in frames] == [p["msg_type"] for p in exp.payloads[TOPIC_MAVLINK_IN]]
    assert json.loads(frames[0]["fields"]) == exp.payloads[TOPIC_MAVLINK_IN][0]["fields"]


def test_export_takes_a_loaded_run_too(run_writer, tmp_path: Path) -> None:
    run = load_run(run_writer().path)
    written = export_csv(run, tmp_path / "out")
    assert len(_rows(tmp_path / "out" / csv_file_name(TOPIC_PARAMS))) == len(run.params.records)
    assert len(written) == len(run.topics)
