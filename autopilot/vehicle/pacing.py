"""Deadline pacing of the fixed-rate loop: a hybrid sleep/spin wait and the accounting of its timing.

``time.sleep`` on Linux wakes 50 µs … 1 ms late (timer slack, scheduling). To start each tick within
a fraction of a millisecond of its deadline the wait sleeps until ``spin`` seconds before the
deadline and spins on ``perf_counter`` for the rest (bench/bench_loop.py measures the trade: a
longer spin costs CPU, a shorter one lets the sleep's late wake-ups through).

Deadlines are absolute (``t0 + k·period``) so errors do not accumulate. When the loop falls behind
by more than ``max_lag`` (a stall: swapped out, a debugger, a suspended laptop) the schedule is
moved forward instead of running a burst of late ticks; the ticks given up are counted as
``skipped``. A tick whose work ends after the next deadline is an ``overrun``.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import math
import os
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

#: Default spin window before each deadline, s.
DEFAULT_SPIN = 0.0012

Clock = Callable[[], float]


def reduce_timer_slack() -> bool:
    """Ask Linux for 1 ns timer slack (PR_SET_TIMERSLACK) so sleeps wake closer to their target.

    Returns False where not available (other systems, restricted containers); pacing still works.
    """
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        return int(libc.prctl(29, 1, 0, 0, 0)) == 0  # 29 = PR_SET_TIMERSLACK
    except (OSError, AttributeError):
        return False


def realtime_priority(priority: int, tids: Iterable[int] = (0,)) -> bool:
    """Put the given threads (0 = the caller) under SCHED_FIFO at ``priority``, as ArduPilot does on
    Linux; False where not permitted (needs CAP_SYS_NICE) or not available. Other processes then
    cannot delay the loop's wake-up, which is what dominates the period error on a busy machine."""
    policy = getattr(os, "SCHED_FIFO", None)
    if policy is None:
        return False
    try:
        for tid in tids:
            os.sched_setscheduler(tid, policy, os.sched_param(priority))
    except (OSError, AttributeError):
        return False
    return True


def normal_priority() -> None:
    """Back to the default time-sharing policy (for a child process forked from a real-time one)."""
    policy = getattr(os, "SCHED_OTHER", None)
    if policy is not None:
        with contextlib.suppress(OSError):
            os.sched_setscheduler(0, policy, os.sched_param(0))


class HybridWait:
    """Sleep to ``spin`` seconds before the deadline, then spin until it.

    With ``hold`` set, the interpreter's switch interval is raised to ``hold`` seconds from the
    wake-up until :meth:`release` (called when the tick's work is done): another Python thread
    (the log writer) that wants the interpreter during the spin and the tick then waits, instead of
    taking it at the deadline; while the loop sleeps, the short interval (``short``) lets the loop
    get it back quickly on waking.
    """

    def __init__(self, spin: float = DEFAULT_SPIN, clock: Clock = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep, hold: float | None = None,
                 short: float = 0.0005) -> None:
        if not spin >= 0.0:
            raise ValueError(f"spin must be ≥ 0, got {spin!r}")
        self.spin = spin
        self._clock = clock
        self._sleep = sleep
        self.hold = hold
        self.short = short

    def until(self, deadline: float) -> float:
        """Return when ``clock() >= deadline``; the return value is that clock reading."""
        clock = self._clock
        now = clock()
        remaining = deadline - now
        if remaining > self.spin:
            self._sleep(remaining - self.spin)
            now = clock()
        if self.hold is not None:
            sys.setswitchinterval(self.hold)
        while now < deadline:
            now = clock()
        return now

    def release(self) -> None:
        """The tick's work is done: back to the short switch interval for the sleep."""
        if self.hold is not None:
            sys.setswitchinterval(self.short)


@dataclass
class TimingStats:
    """Cumulative timing of the loop, plus a window of recent period errors for percentiles."""

    ticks: int = 0
    overruns: int = 0
    skipped: int = 0
    late_max: float = 0.0  #: worst start lateness after the deadline, s
    work_max: float = 0.0  #: longest tick work, s
    work_total: float = 0.0
    recent_late_max: float = 0.0  #: as late_max / work_max, since the last :meth:`reset_recent`
    recent_work_max: float = 0.0
    window: int = 2000
    _errors: list[float] = field(default_factory=list, repr=False)
    _i: int = 0

    def reset_recent(self) -> None:
        self.recent_late_max = self.recent_work_max = 0.0

    def record_error(self, err: float) -> None:
        if len(self._errors) < self.window:
            self._errors.append(err)
        else:
            self._errors[self._i] = err
            self._i = (self._i + 1) % self.window

    def percentile(self, q: float) -> float:
        """q-th percentile (0…100) of |period error| over the recent window, s (NaN when empty)."""
        if not self._errors:
            return math.nan
        data = sorted(abs(e) for e in self._errors)
        k = min(len(data) - 1, max(0, math.ceil(q / 100.0 * len(data)) - 1))
        return data[k]


class Pacer:
    """Absolute-deadline scheduler of a loop with period ``period`` (wall seconds).

    Use::

        pacer.start()
        while running:
            pacer.wait()        # returns at the tick's deadline
            ... work ...
            pacer.done()        # closes the tick's accounting
    """

    def __init__(self, period: float, wait: HybridWait | None = None, clock: Clock = time.perf_counter,
                 max_lag: float = 0.25, on_error: Callable[[float], None] | None = None) -> None:
        if not period > 0.0:
            raise ValueError(f"period must be > 0, got {period!r}")
        self.period = period
        self._wait = wait or HybridWait(clock=clock)
        self._clock = clock
        self.max_lag = max(max_lag, 2 * period)
        self.stats = TimingStats()
        self._on_error = on_error
        self._t0 = 0.0
        self._k = 0
        self._deadline = 0.0
        self._start = 0.0
        self._prev_start: float | None = None

    def start(self, now: float | None = None) -> None:
        self._t0 = self._clock() if now is None else now
        self._k = 0
        self._deadline = self._t0
        self._prev_start = None

    @property
    def deadline(self) -> float:
        """Deadline of the current (or next) tick, on the pacer's clock."""
        return self._deadline

    def wait(self) -> float:
        """Wait for the next deadline; return the tick's start time."""
        self._deadline = self._t0 + self._k * self.period
        start = self._wait.until(self._deadline)
        lag = start - self._deadline
        if lag > self.max_lag:
            # A stall: give up the missed ticks rather than running them late in a burst.
            missed = int(lag / self.period)
            self.stats.skipped += missed
            self._k += missed
            self._deadline = self._t0 + self._k * self.period
            self._prev_start = None
            lag = start - self._deadline
        st = self.stats
        if lag > st.late_max:
            st.late_max = lag
        if lag > st.recent_late_max:
            st.recent_late_max = lag
        if self._prev_start is not None:
            err = (start - self._prev_start) - self.period
            self.stats.record_error(err)
            if self._on_error is not None:
                self._on_error(err)
        self._prev_start = start
        self._start = start
        return start

    def done(self) -> float:
        """Close the tick: count an overrun if its work ran past the next deadline; return the work time."""
        end = self._clock()
        work = end - self._start
        st = self.stats
        st.ticks += 1
        st.work_total += work
        if work > st.work_max:
            st.work_max = work
        if work > st.recent_work_max:
            st.recent_work_max = work
        if end > self._deadline + self.period:
            st.overruns += 1
        self._k += 1
        self._wait.release()
        return work
