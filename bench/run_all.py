"""Run every benchmark one after the other and print their figures.

    python bench/run_all.py            # full durations (several minutes: the loop bench alone is 60 s ×2)
    python bench/run_all.py --quick    # shorter runs, for a first look

Figures on a shared machine are noisy; each benchmark compares ratios measured in the same run.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

FULL = [
    ["bench_sim.py"],
    ["bench_logging.py"],
    ["bench_mcapfile.py"],
    ["bench_logs.py"],
    ["bench_figure.py"],
    ["bench_log_hours.py"],
    ["bench_loop.py", "--duration", "60"],
    ["bench_loop.py", "--duration", "60", "--no-log"],
    ["bench_gcs.py", "--seconds", "20"],
    ["bench_stability.py"],
    ["bench_ardusub.py"],
    ["bench_campaign.py"],
    ["bench_storm.py"],
    ["bench_gcs_receive.py", "--rounds", "5"],
    ["bench_bridge.py"],
    ["bench_drift.py"],
]
QUICK = [
    ["bench_sim.py", "--runs", "200", "--scalar-runs", "4", "--repeat", "2"],
    ["bench_logging.py", "--quick", "--repeats", "2"],
    ["bench_mcapfile.py", "--repeat", "3"],
    ["bench_logs.py", "--quick", "--repeat", "1"],
    ["bench_figure.py", "--repeat", "2"],
    ["bench_log_hours.py", "--quick"],
    ["bench_loop.py", "--duration", "10"],
    ["bench_loop.py", "--duration", "10", "--no-log"],
    ["bench_gcs.py", "--seconds", "8"],
    ["bench_stability.py", "--repeat", "5"],
    ["bench_ardusub.py"],
    ["bench_campaign.py", "--runs", "200", "--duration", "60", "--repeat", "1"],
    ["bench_storm.py", "--frames", "10000", "--quiet", "10", "--after", "5"],
    ["bench_gcs_receive.py", "--frames", "5000", "--storm", "10000", "--rounds", "3"],
    ["bench_bridge.py", "--quick"],
    ["bench_drift.py", "--quick", "--runs", "8", "--hold", "150", "--real-hours", "0"],
]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="shorter runs")
    args = ap.parse_args()
    failed = 0
    for cmd in QUICK if args.quick else FULL:
        print(f"\n===== {' '.join(cmd)}", flush=True)
        rc = subprocess.call([sys.executable, str(HERE / cmd[0]), *cmd[1:]])
        failed += rc != 0
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
