"""``rov-sim report`` and ``rov-sim export``: the commands over any log (the work is in :mod:`sim.logtools`).

    rov-sim report LOG.mcap [--out DIR]   DIR/metrics.json and DIR/report.png, as ``rov-sim run`` writes them
    rov-sim export LOG.mcap --csv DIR     the signals as CSV, one file per topic (autopilot.log.export_csv)

This module imports nothing heavy (no numpy, no log package): ``rov-sim report`` starts its drawing
process (:mod:`sim.report_worker`) as soon as its arguments are read, so that the process imports
matplotlib while this one imports the rest and reads the log. Exit status: 0 done, 2 bad input,
1 when the outputs cannot be written; errors are one line on stderr.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from autopilot.opening import UsageError, load
from sim.report_worker import ReportWorker


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(message)


def report_main(argv: Sequence[str] | None = None, *, command: bool = False) -> int:
    """``rov-sim report LOG.mcap [--out DIR]``: metrics.json and report.png of a logged run.

    The figure is drawn by a :class:`sim.report_worker.ReportWorker`, started before the log is
    read so that matplotlib is imported on another core meanwhile (where one is free).
    ``command``: this process is the command itself (``argv`` None, or ``rov-sim``'s own), so
    that a figure drawn here may import matplotlib as lean as the drawing process does.
    """
    command = command or argv is None
    p = _Parser(prog="rov-sim report", description="Metrics and figures of a run, from its MCAP log.")
    p.add_argument("log", type=Path, metavar="LOG.mcap")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="output directory (default: LOG-report/ next to the log)")
    try:
        args = p.parse_args(list(sys.argv[1:] if argv is None else argv))
    except UsageError as exc:
        print(f"rov-sim report: error: {exc}", file=sys.stderr)
        return 2
    with ReportWorker.start(lean=command) as painter:
        from sim import logtools  # (numpy, the log package: 0.3 s, while the drawing process starts)

        return logtools.report(args.log, args.out, painter)


def export_main(argv: Sequence[str] | None = None) -> int:
    """``rov-sim export LOG.mcap --csv DIR``: one CSV per topic."""
    from autopilot.log import export_csv
    from autopilot.log.progress import TerminalProgress

    p = _Parser(prog="rov-sim export", description="The signals of a run's MCAP log as CSV, one file per topic.")
    p.add_argument("log", type=Path, metavar="LOG.mcap")
    p.add_argument("--csv", type=Path, metavar="DIR", required=True, help="directory of the CSV files")
    try:
        args = p.parse_args(list(sys.argv[1:] if argv is None else argv))
        with TerminalProgress(f"reading {args.log.name}") as bar:
            run = load(args.log, progress=bar)
    except UsageError as exc:
        print(f"rov-sim export: error: {exc}", file=sys.stderr)
        return 2
    try:
        if args.csv.exists() and not args.csv.is_dir():
            raise NotADirectoryError(f"--csv {args.csv}: exists and is not a directory")
        written = export_csv(run, args.csv)
    except OSError as exc:
        print(f"rov-sim export: error: {exc}", file=sys.stderr)
        return 1
    if run.truncated:
        print(f"{args.log}: note: {run.note}")
    counts = ", ".join(f"{path.name} ({len(run.topics[topic])} rows)"
                       for topic, path in zip(run.topics, written, strict=True))
    print(f"wrote {len(written)} files to {args.csv}: {counts}")
    return 0
