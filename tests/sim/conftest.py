"""A real Dask cluster on 127.0.0.1: one ``dask scheduler`` and two ``dask worker`` processes."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DASK = str(Path(sys.executable).with_name("dask"))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class DaskCluster:
    address: str
    scheduler: subprocess.Popen
    workers: list[subprocess.Popen] = field(default_factory=list)

    def kill_worker(self, i: int) -> None:
        """SIGKILL worker i (no nanny: nothing restarts it; the scheduler must re-run its chunks)."""
        self.workers[i].send_signal(signal.SIGKILL)
        self.workers[i].wait(timeout=10)


def _start(args: list[str]) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "DASK_DISTRIBUTED__LOGGING__DISTRIBUTED": "error"}
    return subprocess.Popen([DASK, *args], cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def _end(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def _cluster() -> Iterator[DaskCluster]:
    """Scheduler and two single-thread workers, all ended when the generator closes."""
    from distributed import Client

    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    sched = _start(["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"])
    cluster = DaskCluster(address, sched)
    try:
        for name in ("w0", "w1"):
            cluster.workers.append(_start(["worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                                           "--name", name, "--host", "127.0.0.1"]))
        deadline = time.monotonic() + 60.0
        while True:  # the scheduler may not listen yet: retry the connection until the deadline
            try:
                with Client(address, timeout=5) as client:
                    client.wait_for_workers(2, timeout=max(1.0, deadline - time.monotonic()))
                break
            except (OSError, TimeoutError):
                if time.monotonic() > deadline or sched.poll() is not None:
                    raise
                time.sleep(0.5)
        yield cluster
    finally:
        for proc in [*cluster.workers, sched]:
            with contextlib.suppress(Exception):
                _end(proc)


@pytest.fixture
def dask_cluster() -> Iterator[DaskCluster]:
    """A cluster of the test's own, started for it and ended after it (the test may kill a worker)."""
    yield from _cluster()


@pytest.fixture(scope="session")
def _shared_cluster() -> Iterator[DaskCluster]:
    yield from _cluster()


@pytest.fixture
def shared_dask_cluster(_shared_cluster: DaskCluster) -> DaskCluster:
    """One cluster for the tests that only submit work to it (each start costs about 5 s of three
    processes): they must not kill or reconfigure it. Mark them ``xdist_group("dask-cluster")`` so
    they share one worker's cluster; each checks here that every process of it still runs."""
    procs = [_shared_cluster.scheduler, *_shared_cluster.workers]
    assert all(p.poll() is None for p in procs), "a test before this one ended a process of the shared cluster"
    return _shared_cluster
