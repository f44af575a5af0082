"""Deadline pacing: absolute deadlines, overrun and stall accounting, the hybrid wait's accuracy."""

from __future__ import annotations

import time

import pytest

from autopilot.vehicle.pacing import HybridWait, Pacer, TimingStats


class FakeClock:
    """A clock that advances only when told (sleep) or by the work the test simulates."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        self.t += 1e-6  # every reading costs a microsecond, so spin loops terminate
        return self.t

    def sleep(self, dt: float) -> None:
        self.t += dt


def make(period: float = 0.01) -> tuple[Pacer, FakeClock]:
    clock = FakeClock()
    wait = HybridWait(spin=0.001, clock=clock, sleep=clock.sleep)
    pacer = Pacer(period, wait, clock=clock)
    pacer.start(0.0)
    return pacer, clock


def test_ticks_start_at_absolute_deadlines_without_drift() -> None:
    pacer, clock = make()
    starts = []
    for _ in range(100):
        starts.append(pacer.wait())
        clock.t += 0.003  # 3 ms of work
        pacer.done()
    assert starts[-1] == pytest.approx(0.99, abs=1e-4)
    assert pacer.stats.overruns == 0
    assert pacer.stats.ticks == 100


def test_work_longer_than_a_period_is_an_overrun_and_the_schedule_catches_up() -> None:
    pacer, clock = make()
    pacer.wait()
    pacer.done()
    pacer.wait()
    clock.t += 0.015  # this tick runs over the next deadline
    pacer.done()
    start = pacer.wait()  # late: starts at once
    pacer.done()
    assert pacer.stats.overruns == 1
    assert start == pytest.approx(0.025, abs=1e-4)
    assert pacer.wait() == pytest.approx(0.03, abs=1e-4)  # back on the grid


def test_a_stall_skips_ticks_instead_of_bursting() -> None:
    pacer, clock = make()
    pacer.wait()
    clock.t += 1.0  # a one-second stall
    pacer.done()
    pacer.wait()
    assert pacer.stats.skipped >= 90
    pacer.done()
    nxt = pacer.wait()
    assert nxt - clock.t < 0.011  # the next tick is a period away, not immediate


def test_percentiles_of_period_error() -> None:
    stats = TimingStats(window=4)
    for e in (0.001, -0.002, 0.0005, 0.0001, 0.003):  # the oldest falls out of the window
        stats.record_error(e)
    assert stats.percentile(100) == pytest.approx(0.003)
    assert stats.percentile(50) == pytest.approx(0.0005)


def test_hybrid_wait_never_wakes_before_the_deadline() -> None:
    # How late it wakes is a figure of bench/bench_loop.py, not an assertion (noisy machines).
    wait = HybridWait(spin=0.002)
    lates = []
    for _ in range(20):
        deadline = time.perf_counter() + 0.004
        lates.append(wait.until(deadline) - deadline)
    assert min(lates) >= 0.0
