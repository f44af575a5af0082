"""``rov-sim report`` and ``rov-sim export``: the commands over any log (the work is in :mod:`sim.logtools`).

    rov-sim report LOG.mcap [--out DIR]   DIR/metrics.json and DIR/report.png, as ``rov-sim run`` writes them
    rov-sim export LOG.mcap --csv DIR     the signals as CSV, one file per topic (autopilot.log.export_csv)

This module imports nothing heavy (no numpy, no log package) until its arguments are read, so
that a usage error is answered at once. Exit status: 0 done, 2 bad input, 1 when the outputs
cannot be written; errors are one line on stderr.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from autopilot.opening import UsageError, load


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(message)


def report_main(argv: Sequence[str] | None = None) -> int:
    """``rov-sim report LOG.mcap [--out DIR]``: metrics.json and report.png of a logged run."""
    p = _Parser(prog="rov-sim report", description="Metrics and figures of a run, from its MCAP log.")
    p.add_argument("log", type=Path, metavar="LOG.mcap")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="output directory (default: LOG-report/ next to the log)")
    try:
        args = p.parse_args(list(sys.argv[1:] if argv is None else argv))
    except UsageError as exc:
        print(f"rov-sim report: error: {exc}", file=sys.stderr)
        return 2
    from sim import logtools

    return logtools.report(args.log, args.out)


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
