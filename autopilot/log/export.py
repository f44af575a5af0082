"""``export_csv``: a run's log as CSV, one file per topic (``rov-sim export LOG.mcap --csv DIR``)."""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any

from autopilot.log import encoding
from autopilot.log.reader import Run, load_run


def csv_file_name(topic: str) -> str:
    """``/controller/tick`` → ``controller_tick.csv``."""
    return topic.strip("/").replace("/", "_") + ".csv"


def _cell(value: Any) -> str:
    # Floats as repr: the shortest text that reads back as the same double (bit for bit).
    if value is None:
        return ""  # JSON null: NaN or not available
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (dict, list)):
        return encoding.encode(value).decode()
    return str(value)


def export_csv(source: str | os.PathLike[str] | Run, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write one CSV per topic of the log into ``out_dir``; return the files written.

    Columns: ``log_time_ns`` then the payload's fields. Empty cell = null (NaN or not available),
    booleans 1/0, nested values (MAVLink fields, parameter sets, waypoints) as compact JSON.
    """
    run = source if isinstance(source, Run) else load_run(source)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, data in run.topics.items():
        path = out / csv_file_name(name)
        with open(path, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(["log_time_ns", *data.fields])
            for t, rec in zip(data.log_time_ns.tolist(), data.records, strict=True):
                w.writerow([t, *(_cell(rec.get(f)) for f in data.fields)])
        written.append(path)
    return written
