"""A process that logs at 100 Hz and is killed with SIGKILL leaves a log readable to ~1 s before the kill."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

from autopilot.log import load_run
from autopilot.vocabulary.topics import TOPIC_TICK, TOPICS

# The child logs controller ticks at 100 Hz with the default RunLogger settings until it is killed.
CHILD = """
import sys, time
from autopilot.log import RunLogger
from autopilot.vocabulary.topics import TOPIC_TICK, TOPICS
names = TOPICS[TOPIC_TICK].field_names
logger = RunLogger(sys.argv[1], scenario="sigkill")
print(logger.path, flush=True)
start = time.monotonic()
k = 0
while True:
    payload = {n: 0.25 for n in names}
    payload.update(tick=k, t_sim=k * 0.01, mode=3, armed=True, active=True, params_version=1, saturated=0)
    logger.log(TOPIC_TICK, payload)
    k += 1
    time.sleep(max(0.0, start + k * 0.01 - time.monotonic()))
"""


def test_sigkilled_process_leaves_a_log_readable_to_about_a_second_before(tmp_path: Path) -> None:
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(tmp_path)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        ready, _, _ = select.select([proc.stdout], [], [], 30.0)
        assert ready, "the child did not start logging"
        assert proc.stdout is not None
        path = Path(proc.stdout.readline().strip())
        time.sleep(2.5)
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        kill_ns = time.time_ns()
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()
    assert proc.returncode == -signal.SIGKILL

    run = load_run(path)
    assert run.truncated and run.end_metadata is None
    assert run.metadata["scenario"] == "sigkill"
    ticks = run.topic(TOPIC_TICK)
    assert ticks["tick"].tolist() == list(range(len(ticks)))  # nothing missing before the cut
    assert set(ticks.fields) == set(TOPICS[TOPIC_TICK].field_names)
    lost_s = (kill_ns - int(ticks.log_time_ns[-1])) / 1e9
    assert lost_s < 1.0, f"the last {lost_s:.2f} s before the kill are missing"
    assert len(ticks) >= 150  # ~2.5 s at 100 Hz, minus at most a second
