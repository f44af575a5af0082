"""``rov-autopilot replay LOG.mcap``: re-run the controller on a run's logged inputs, check its outputs.

    rov-autopilot replay LOG.mcap                      exit 0: every output equals the log, bit for bit
    rov-autopilot replay LOG.mcap --set NAME=VALUE...  open-loop what-if: how the thrust would have differed
    rov-autopilot replay LOG.mcap --closed-loop --set NAME=VALUE...   SITL logs: re-simulate (sim.whatif)

A fresh :class:`~autopilot.core.controller.DepthController` is built from the logged initial
parameter set and stepped once per logged ``/controller/tick`` with that tick's inputs
(``depth_meas``, ``ref``, ``ref_rate``, ``roll``, ``pitch``, ``active``, ``dt``); when a tick's
``params_version`` differs from the previous tick's, the logged ``/params`` set of that version is
given to ``set_params`` first — exactly what the vehicle and the simulator do. Every internal and
output of the tick (``z_obs`` … ``saturated``, then the state values ``pid_integral`` …
``xfer_bump`` when the log has them) is then compared with the logged value, bit for bit (CDR
holds the doubles' bytes; NaN compares equal to NaN). Arming and disarming need nothing more: they
reach the controller as ``active``. Neither the vehicle nor the simulator ever calls
``DepthController.reset()``; a producer that does must log it at its tick, or replay reports the
tick after it as a mismatch.

That is the verdict; how it is reached on a log with the state values is faster than stepping
360 000 times an hour: each tick is re-run from its predecessor's logged state, all ticks of a piece
at once (:mod:`autopilot.tickcheck`, which says why the verdict and the replayed signals are those
of stepping). ``replay(run, batch=False)`` steps through every tick.

The loop rate: the controller's step h is ``1 / LOOP_RATE_HZ`` at construction. The vehicle builds
it with ``LOOP_RATE_HZ`` = its running rate (``--rate``, also in the metadata as ``rate_hz``), while
its ``/params`` records hold the stored value; replay uses the rate for which ``1 / rate`` is the
first tick's ``dt`` (the logged value, the metadata's ``rate_hz``, or ``1 / dt``).

Exit status: 0 outputs match (or, with ``--set``, the what-if was computed on a log that replays
exactly), 1 mismatch, 2 bad input (unreadable file, no ticks, missing ticks or parameter sets, bad
``--set``), each reported as one line.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import math
import operator
import sys
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from autopilot import tickcheck
from autopilot.core.controller import ControlInputs, DepthController
from autopilot.cores import available_cores
from autopilot.log.index import LogIndex
from autopilot.log.progress import Progress, TerminalProgress
from autopilot.log.reader import PARALLEL_MIN_BYTES, Run, TopicData, iter_batches
from autopilot.opening import UsageError, load
from autopilot.opening import index_of as _index
from autopilot.opening import load_indexed as _load_indexed
from autopilot.tickcheck import RESTORED_FIELDS, same_bits
from autopilot.vocabulary import params as vocab
from autopilot.vocabulary.topics import TOPIC_LOG, TOPIC_MISSION, TOPIC_PARAMS, TOPIC_TICK, TOPICS

__all__ = ["COMPARED_FIELDS", "INPUT_FIELDS", "Difference", "Mismatch", "Replay", "ReplayError", "UsageError",
           "build_parser", "load", "main", "parse_overrides", "replay", "replay_file", "same_bits"]

PROG = "rov-autopilot replay"

#: Tick fields fed to the controller (plus ``tick`` and ``params_version`` for sequencing).
INPUT_FIELDS = ("tick", "t_sim", "dt", "depth_meas", "ref", "ref_rate", "roll", "pitch", "active",
                "params_version")
#: Tick fields compared with the replay, in the order a mismatch is looked for.
COMPARED_FIELDS = TOPICS[TOPIC_TICK].group("internals") + TOPICS[TOPIC_TICK].group("outputs")
#: The rest of the controller's state: compared too, after the others, when the log has them (newer logs).
STATE_FIELDS = TOPICS[TOPIC_TICK].group("state")
#: Output signals a what-if (``--set``) reports on: the commanded thrust first.
THRUST_FIELDS = ("force_cmd", "force", "volts1", "volts2")
_UNITS = {"force_cmd": "N", "force": "N", "volts1": "V", "volts2": "V"}
#: Ticks checked as one batch (autopilot.tickcheck): arrays of 64 kB, which stay in the cache.
CHECK_BLOCK = 8192
_WHAT = {False: "outputs and internals", True: "outputs, internals and state values"}
#: Parameters whose change open-loop replay cannot represent: the log's ticks fix the loop rate.
FIXED_BY_LOG = ("LOOP_RATE_HZ",)


class ReplayError(ValueError):
    """The log cannot be replayed (bad input): missing ticks, parameter sets, fields."""


@dataclass(frozen=True)
class Mismatch:
    """The first tick at which the replay differs from the log."""

    index: int  #: position among the logged ticks
    tick: int  #: the tick counter
    t_sim: float
    signal: str  #: the first differing signal, in COMPARED_FIELDS order
    logged: float
    replayed: float
    others: tuple[str, ...] = ()  #: further signals differing at the same tick


@dataclass(frozen=True)
class Difference:
    """How one output signal of a what-if differs from the logged run."""

    signal: str
    max_abs: float
    at_index: int
    at_tick: int
    at_t_sim: float
    rms: float
    logged_rms: float
    first_index: int | None  #: first tick at which it differs at all (None: never)


@dataclass
class Replay:
    """The outcome of :func:`replay`: replayed and logged signals, and the first mismatch."""

    ticks: np.ndarray  #: the tick counters
    t_sim: np.ndarray
    replayed: dict[str, np.ndarray]
    logged: dict[str, np.ndarray]
    loop_rate_hz: float
    param_changes: list[tuple[int, int]] = field(default_factory=list)  #: (tick, version) applied
    overrides: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    fields: tuple[str, ...] = COMPARED_FIELDS  #: the signals compared (the state fields too, when logged)
    #: ticks the controller was stepped through one by one; the others were checked as a batch from
    #: the logged state (:mod:`autopilot.tickcheck`)
    stepped: int = 0

    def __len__(self) -> int:
        return len(self.ticks)

    def first_mismatch(self) -> Mismatch | None:
        """The first tick (and signal) whose replayed value is not the logged one, bit for bit."""
        n = len(self.ticks)
        if n == 0:
            return None
        bad = np.zeros(n, dtype=bool)
        per_field = {}
        for name in self.fields:
            if self.logged[name] is self.replayed[name]:  # (a batch check that found every tick)
                continue
            differs = ~same_bits(self.logged[name], self.replayed[name])
            per_field[name] = differs
            bad |= differs
        if not bad.any():
            return None
        i = int(np.argmax(bad))
        names = [name for name, differs in per_field.items() if differs[i]]
        return Mismatch(i, int(self.ticks[i]), float(self.t_sim[i]), names[0],
                        float(self.logged[names[0]][i]), float(self.replayed[names[0]][i]), tuple(names[1:]))

    def differences(self, signals: Sequence[str] = THRUST_FIELDS) -> list[Difference]:
        """Per signal: largest and RMS difference replayed − logged, and where (what-if reports)."""
        out = []
        for name in signals:
            d = self.replayed[name] - self.logged[name]
            d = np.where(same_bits(self.replayed[name], self.logged[name]), 0.0, d)
            absd = np.abs(d)
            finite = np.isfinite(absd)
            i = int(np.argmax(np.where(finite, absd, -1.0))) if len(d) else 0
            nz = np.flatnonzero(absd != 0.0)
            logged = self.logged[name][np.isfinite(self.logged[name])]
            out.append(Difference(
                name, float(absd[i]) if len(d) else 0.0, i, int(self.ticks[i]) if len(d) else 0,
                float(self.t_sim[i]) if len(d) else 0.0,
                float(np.sqrt(np.mean(d[finite] ** 2))) if finite.any() else math.nan,
                float(np.sqrt(np.mean(logged ** 2))) if logged.size else math.nan,
                int(nz[0]) if nz.size else None))
        return out


def _rate_for(dt: float, candidates: Sequence[Any]) -> float | None:
    """A loop rate r with ``1.0 / r == dt`` exactly: the first candidate that gives it, else 1/dt (± 1 ulp)."""
    for c in candidates:
        try:
            r = float(c)
        except (TypeError, ValueError):
            continue
        if r > 0.0 and 1.0 / r == dt:
            return r
    if not dt > 0.0:
        return None
    x = 1.0 / dt
    for r in (x, math.nextafter(x, math.inf), math.nextafter(x, 0.0)):
        if 1.0 / r == dt:
            return r
    return None


def _check_fields(path: Path, ticks: TopicData) -> None:
    missing = [f for f in (*INPUT_FIELDS, *COMPARED_FIELDS) if f not in ticks]
    if missing:
        raise ReplayError(f"{path}: {TOPIC_TICK} lacks the field(s) {', '.join(missing)}")
    if ticks["tick"].dtype.kind not in "iu":
        raise ReplayError(f"{path}: {TOPIC_TICK} tick counters are not integers")


class _Replayer:
    """One controller stepped through the logged ticks, piece by piece (pieces in log order).

    The whole of :func:`replay`'s work, so that a log can be replayed while it is being decoded
    (:func:`replay_file`) as well as from a loaded :class:`Run` (:func:`replay`).

    A log whose ticks hold the controller's whole state (the ``state`` fields) and no what-if
    (``overrides``) is checked tick by tick from the logged state, many ticks at once
    (:mod:`autopilot.tickcheck`: the same verdict). The controller is still stepped where that does
    not apply: over the first ticks (until a valid depth has started the estimators), at each
    parameter change or new step h, to decide a tick the array code disagrees on, and from the
    first tick that does not follow from its predecessor on (the replay diverges from the log there).
    Logs without the state fields, and what-ifs, are stepped through from the start.
    """

    def __init__(self, run: Run, overrides: Mapping[str, float] | None, *, batch: bool = True) -> None:
        self.path = run.path
        self.params = run.params
        self.metadata = run.metadata
        self.over = dict(overrides or {})
        if not run.params.records:
            raise ReplayError(f"{run.path}: no /params record: the initial parameter set is unknown")
        self.ctl: DepthController | None = None
        self.rate = math.nan
        self.version = 0
        self.notes: list[str] = []
        self.changes: list[tuple[int, int]] = []
        #: what was replayed, stretch by stretch: (first, end, ticks × fields), or None where it
        #: equals the log (positions count every tick fed)
        self.stretches: list[tuple[int, int, np.ndarray | None]] = []
        self.last_tick: int | None = None
        self.count = 0
        self.fields: tuple[str, ...] = COMPARED_FIELDS
        self.batch = batch and not self.over
        self.diverged = False  #: a replayed tick differed from the log: stepped from there on
        self.stepped = 0  #: ticks stepped one by one (the rest were checked as a batch)
        self._last: dict[str, Any] = {}  #: the previous piece's last record (its state, dt, version)
        self._arrays: tuple[tuple[int, float], DepthController] | None = None

    def _values(self, version: int) -> dict[str, float]:
        try:
            return self.params.version(version)
        except KeyError as exc:
            raise ReplayError(f"{self.path}: {exc.args[0]}") from None

    def _in_force(self, values: Mapping[str, float]) -> dict[str, float]:
        # The vehicle's in-force set: the stored values with the running loop rate; then the what-if.
        return {**values, "LOOP_RATE_HZ": self.rate, **self.over}

    def _start(self, version: int, dt0: float) -> DepthController:
        self.version = version
        initial = self._values(version)
        rate = _rate_for(dt0, [initial.get("LOOP_RATE_HZ"), self.metadata.get("rate_hz")])
        if rate is None:
            rate = initial.get("LOOP_RATE_HZ", vocab.defaults()["LOOP_RATE_HZ"])
            self.notes.append(f"no loop rate gives the first tick's dt = {dt0!r} s: the controller rebuilds "
                              "on tick 0")
        elif rate != initial.get("LOOP_RATE_HZ"):
            self.notes.append(f"loop rate {rate:g} Hz from the ticks' dt (the /params set says "
                              f"LOOP_RATE_HZ = {initial.get('LOOP_RATE_HZ', math.nan):g})")
        self.rate = rate
        return DepthController(self._in_force(initial))

    def feed(self, ticks: TopicData) -> None:
        """Replay the next logged ticks (continuing the previous piece)."""
        n = len(ticks)
        if n == 0:
            return
        counters = ticks["tick"]
        first = int(counters[0])
        if self.last_tick is None and first != 0:
            raise ReplayError(f"{self.path}: the first logged tick is {first}, not 0: "
                              "replay needs the run from its first tick")
        if self.last_tick is not None and first != self.last_tick + 1:
            raise ReplayError(f"{self.path}: tick {self.last_tick} is followed by tick {first} "
                              "(a gap in the tick sequence, e.g. dropped messages): replay needs every tick")
        gaps = np.flatnonzero(np.diff(counters) != 1)
        if gaps.size:
            g = int(gaps[0])
            raise ReplayError(f"{self.path}: tick {int(counters[g])} is followed by tick {int(counters[g + 1])} "
                              f"({gaps.size} gap(s) in the tick sequence, e.g. dropped messages): "
                              "replay needs every tick")
        self.last_tick = int(counters[-1])
        if self.ctl is None:
            self.fields = _fields_of(ticks)
            self.batch = self.batch and self.fields != COMPARED_FIELDS  # (no state logged: stepped)
            self.ctl = self._start(int(ticks["params_version"][0]), float(ticks["dt"][0]))
        cols = {f: ticks[f] for f in (*INPUT_FIELDS, *self.fields)}
        # Numbers of the schema's types only; anything else is stepped, which names the bad record.
        numeric = all(c.dtype.kind in "fiub" for c in cols.values())
        batch = self.batch and not self.diverged and numeric and (bool(self._last) or not self.ctl.started)
        try:
            if batch:
                self._check(cols, n)
            else:
                self._step(cols, 0, n)
        finally:
            self.count += n
        # The predecessor of the next piece's first tick (stepped or checked, it is the replayed state
        # unless the replay diverged, and then the next pieces are stepped).
        keep = self.batch and numeric
        self._last = {f: cols[f][-1].item() for f in (*RESTORED_FIELDS, "dt", "params_version")} if keep else {}

    def _step(self, cols: Mapping[str, np.ndarray], lo: int, hi: int) -> None:
        """Step the controller through ticks ``lo:hi`` of the piece, from its present state."""
        if lo >= hi:
            return
        ctl = self.ctl
        assert ctl is not None
        step = ctl.step
        # Python values from the columns: the same doubles the log held (null is NaN already).
        tick_l, dt_l, depth_l, ref_l, rate_l, roll_l, pitch_l, active_l, version_l = (
            cols[f][lo:hi].tolist() for f in ("tick", "dt", "depth_meas", "ref", "ref_rate", "roll", "pitch",
                                              "active", "params_version"))
        # The tick loop does little but step the controller: its compared outputs go into one flat
        # list of floats (one C call a tick: no per-signal appends, and no ControlOutputs kept
        # alive for the garbage collector to scan), made a float64 block once per stretch.
        outs: list[Any] = []
        keep = outs.extend
        outputs_of = operator.attrgetter(*self.fields)
        inp = ControlInputs(0.0, 0.0)
        version = self.version
        i = 0
        try:
            for i, (v, dt, depth, ref, ref_rate, roll, pitch, active) in enumerate(zip(
                    version_l, dt_l, depth_l, ref_l, rate_l, roll_l, pitch_l, active_l, strict=True)):
                if v != version:
                    version = int(v)
                    ctl.set_params(self._in_force(self._values(version)))
                    self.changes.append((int(tick_l[i]), version))
                inp.depth = depth
                inp.ref = ref
                inp.ref_rate = ref_rate
                inp.roll = roll
                inp.pitch = pitch
                inp.active = active
                keep(outputs_of(step(inp, dt)))
        except (KeyError, TypeError, ValueError, ArithmeticError) as exc:  # a malformed record (dt = 0 …)
            raise ReplayError(f"{self.path}: {TOPIC_TICK} message #{self.count + lo + i} cannot be replayed: "
                              f"{type(exc).__name__}: {exc}") from None
        finally:
            self.version = version
            self.stepped += len(outs) // len(self.fields)
            if outs:
                # None (never produced by the controller today) would become NaN, as before.
                block = np.array(outs, dtype=np.float64).reshape(-1, len(self.fields))
                self.stretches.append((self.count + lo, self.count + lo + len(block), block))
                if self.batch and not self.diverged and not all(
                        same_bits(block[:, j], cols[f][lo:lo + len(block)]).all() for j, f in enumerate(self.fields)):
                    self.diverged = True

    def _as_logged(self, lo: int, hi: int) -> None:
        """Ticks ``lo:hi`` of the piece replayed to exactly their logged values."""
        first, end = self.count + lo, self.count + hi
        if self.stretches and self.stretches[-1][2] is None and self.stretches[-1][1] == first:
            first = self.stretches.pop()[0]
        self.stretches.append((first, end, None))

    def _check(self, cols: Mapping[str, np.ndarray], n: int) -> None:
        """Check ticks ``0:n`` of the piece from their predecessors' records (see the class doc)."""
        ctl = self.ctl
        assert ctl is not None
        a = 0
        if not ctl.started:
            # The fresh controller's own first ticks, up to the first valid depth (the estimators start).
            valid = np.flatnonzero(np.isfinite(cols["depth_meas"]))
            a = int(valid[0]) + 1 if valid.size else n
            self._step(cols, 0, a)
            if self.diverged or a == n:
                self._step(cols, a, n)
                return

        def before(col: np.ndarray, last: Any) -> np.ndarray:  # each tick's predecessor's value
            return col[a - 1:n - 1] if a else np.concatenate((np.asarray([last], dtype=col.dtype), col[:n - 1]))

        prev = {f: before(cols[f], self._last.get(f)) for f in RESTORED_FIELDS}
        dt, version = cols["dt"][a:], cols["params_version"][a:]
        special = np.flatnonzero((dt != before(cols["dt"], self._last.get("dt")))
                                 | (version != before(cols["params_version"], self._last.get("params_version"))))
        if special.size > max(8, (n - a) // 100):
            # A step h that changes all the time (a real-time log?): stepping is as fast.
            self._resume(prev, 0)
            self._step(cols, a, n)
            return
        lo = a
        for t in [*(special + a).tolist(), n]:
            if lo < t and self._check_stretch(cols, prev, a, lo, t):
                return
            if t == n:
                break
            # A parameter change or a new h: the controller, from the previous record, as it happened.
            self._resume(prev, t - a)
            self._step(cols, t, t + 1)
            if self.diverged:
                self._step(cols, t + 1, n)
                return
            lo = t + 1

    def _resume(self, prev: Mapping[str, np.ndarray], j: int) -> None:
        """The scalar controller in the state of record ``prev[...][j]`` (its parameters and h are in force)."""
        assert self.ctl is not None
        self.ctl.restore(SimpleNamespace(**{f: prev[f][j].item() for f in RESTORED_FIELDS}))

    def _check_stretch(self, cols: Mapping[str, np.ndarray], prev: Mapping[str, np.ndarray], a: int, lo: int,
                       hi: int) -> bool:
        """Ticks ``lo:hi`` (same parameters and h) as one batch; True if the replay diverged among them."""
        ctl = self.ctl
        assert ctl is not None
        key = (self.version, ctl.dt)
        if self._arrays is None or self._arrays[0] != key:
            self._arrays = (key, tickcheck.array_controller(ctl.params))
        bad = np.zeros(hi - lo, dtype=bool)
        # In blocks whose arrays stay in the cache: the hour at once took 2.6 times as long.
        for b in range(lo, hi, CHECK_BLOCK):
            e = min(hi, b + CHECK_BLOCK)
            try:
                with np.errstate(all="ignore"):  # inf and NaN from a log are the scalar code's to judge
                    bad[b - lo:e - lo] = tickcheck.differing(
                        self._arrays[1], ctl.dt, {f: c[b - a:e - a] for f, c in prev.items()},
                        {f: c[b:e] for f, c in cols.items()}, self.fields)
            except (TypeError, ValueError, ArithmeticError):
                bad[b - lo:e - lo] = True  # stepped one by one, which names the bad record
        done = lo
        for j in np.flatnonzero(bad).tolist():
            # The array code disagrees: the scalar controller decides, from the previous record.
            t = lo + j
            if done < t:
                self._as_logged(done, t)
            self._resume(prev, t - a)
            self._step(cols, t, t + 1)
            done = t + 1
            if self.diverged:
                self._step(cols, done, len(cols["tick"]))
                return True
        if done < hi:
            self._as_logged(done, hi)
        return False

    def replayed(self, logged: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The replayed signals, given the logged ones (all ticks fed): the very arrays where all equal."""
        if self.batch and not self.diverged:  # every tick, stepped or checked, is its logged value
            return {name: logged[name] for name in self.fields}
        out = {name: np.empty(self.count) for name in self.fields}
        for first, end, block in self.stretches:
            for j, name in enumerate(self.fields):
                out[name][first:end] = logged[name][first:end] if block is None else block[:, j]
        return out


def _result(rep: _Replayer, ticks: np.ndarray, t_sim: np.ndarray, logged: dict[str, np.ndarray],
            truncated: bool) -> Replay:
    if rep.count == 0:
        raise ReplayError(f"{rep.path}: no {TOPIC_TICK} messages: nothing to replay")
    notes = list(rep.notes)
    if truncated:
        notes.append(f"the log has no footer (killed run?): replayed the {rep.count} ticks recovered")
    logged = {f: logged[f] for f in rep.fields}
    return Replay(ticks, t_sim, rep.replayed(logged), logged, rep.rate, rep.changes, rep.over, notes, rep.fields,
                  rep.stepped)


def _fields_of(ticks: TopicData) -> tuple[str, ...]:
    """The fields a replay of these ticks compares: the state fields too when they are logged."""
    return COMPARED_FIELDS + (STATE_FIELDS if all(f in ticks for f in STATE_FIELDS) else ())


def replay(run: Run, overrides: Mapping[str, float] | None = None, *, batch: bool = True) -> Replay:
    """Feed the logged inputs to a fresh controller; ``overrides`` replace parameters all along.

    ``batch=False`` steps the controller through every tick even where the log's state would let
    it check the ticks as a batch (same verdict: :mod:`autopilot.tickcheck`). Raises
    :class:`ReplayError` when the log cannot be replayed.
    """
    ticks = run.topic(TOPIC_TICK)
    if len(ticks) == 0:
        raise ReplayError(f"{run.path}: no {TOPIC_TICK} messages: nothing to replay")
    _check_fields(run.path, ticks)
    rep = _Replayer(run, overrides, batch=batch)
    rep.feed(ticks)
    logged = {name: np.asarray(ticks[name], dtype=np.float64) for name in _fields_of(ticks)}
    return _result(rep, np.asarray(ticks["tick"]), np.asarray(ticks["t_sim"], dtype=np.float64), logged,
                   run.truncated)


def replay_file(path: Path, overrides_sets: Sequence[Mapping[str, float] | None] = (None,),
                progress: Progress | None = None) -> tuple[Run, list[Replay]]:
    """Replay a log while it is decoded: one replay per entry of ``overrides_sets``, in one pass.

    The run's parameter history is read first (from the few chunks that hold ``/params``); then
    the ticks arrive piece by piece from :func:`autopilot.log.reader.iter_batches` and every
    replayer goes through each piece. Returns the run (without its ticks) and the replays. Raises
    :class:`UsageError` for an unreadable file, :class:`ReplayError` as :func:`replay`.
    """
    index = _index(path)
    if not any(overrides_sets) and _logs_state(index):
        # Checked from the logged state, the ticks cost little beside their decoding: read them
        # whole, as load_run does (their columns are then views of one array, not copies per piece).
        run = _load_indexed(path, index, (TOPIC_PARAMS, TOPIC_MISSION, TOPIC_LOG, TOPIC_TICK), progress)
        result = replay(run)
        return dataclasses.replace(run, topics={k: v for k, v in run.topics.items() if k != TOPIC_TICK}), \
            [result for _ in overrides_sets]
    run = _load_indexed(path, index, (TOPIC_PARAMS, TOPIC_MISSION, TOPIC_LOG))
    reps = [_Replayer(run, over) for over in overrides_sets]
    ticks_parts: list[np.ndarray] = []
    t_parts: list[np.ndarray] = []
    logged_parts: dict[str, list[np.ndarray]] = {}
    # Stepping the controller (what-ifs, logs without the state fields: about 6 µs a tick) is the
    # work here: the decoding goes to worker processes beside it, piece by piece.
    workers = available_cores() if path.stat().st_size >= PARALLEL_MIN_BYTES else 1
    for piece in iter_batches(path, (TOPIC_TICK,), index=index, progress=progress, workers=workers):
        ticks = piece.get(TOPIC_TICK)
        if ticks is None or not len(ticks):
            continue
        if not logged_parts:
            _check_fields(path, ticks)
            logged_parts = {name: [] for name in _fields_of(ticks)}
        for rep in reps:
            rep.feed(ticks)
        ticks_parts.append(np.asarray(ticks["tick"]))
        t_parts.append(np.asarray(ticks["t_sim"], dtype=np.float64))
        for name, parts in logged_parts.items():
            parts.append(np.asarray(ticks[name], dtype=np.float64))

    def cat(parts: list[np.ndarray]) -> np.ndarray:
        return np.concatenate(parts) if parts else np.zeros(0)

    ticks_all, t_all = cat(ticks_parts), cat(t_parts)
    logged = {name: cat(parts) for name, parts in logged_parts.items()}
    return run, [_result(rep, ticks_all, t_all, logged, run.truncated) for rep in reps]


def _logs_state(index: LogIndex) -> bool:
    """Whether the file's tick schema declares the state fields (logs before them do not)."""
    tick_schemas = [index.schemas.get(c.schema_id) for c in index.channels.values() if c.topic == TOPIC_TICK]
    return bool(tick_schemas) and all(s is not None and all(f.encode() in s.data for f in STATE_FIELDS)
                                      for s in tick_schemas)


# --- command line ------------------------------------------------------------------------------

class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(message)


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    """The arguments of ``rov-autopilot replay`` (``sim.whatif`` takes the same)."""
    p = _Parser(prog=prog, description="Re-run the depth controller on a run's logged inputs and check "
                "that its outputs equal the logged ones bit for bit; or what-if with changed parameters.")
    p.add_argument("log", type=Path, metavar="LOG.mcap", help="the run's MCAP log")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", dest="set",
                   help="re-run with this parameter changed (repeatable; names and bounds from the "
                        "parameter vocabulary) and report how the commanded thrust differs")
    p.add_argument("--closed-loop", action="store_true",
                   help="SITL logs: re-simulate the whole run with the changed parameters and write a "
                        "new log (sim.whatif)")
    p.add_argument("--out", type=Path, metavar="PATH",
                   help="--closed-loop: the new log's file (default: LOG-whatif.mcap next to LOG)")
    return p


def parse_overrides(items: Sequence[str], base: Mapping[str, float], *,
                    fixed: Sequence[str] = ()) -> dict[str, float]:
    """``NAME=VALUE`` texts → values, each checked by the vocabulary, the whole set by ``validate_set``.

    ``base`` is the parameter set they change (the log's initial one); names in ``fixed`` are refused.
    Raises :class:`UsageError` with the vocabulary's words.
    """
    out: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip().upper()
        if not sep or not name:
            raise UsageError(f"--set {item!r}: expected NAME=VALUE")
        if name in fixed:
            raise UsageError(f"--set {name}: fixed by the log's ticks in open-loop replay (use --closed-loop)")
        try:
            out[name] = vocab.parse_value_for(name, text)
        except vocab.ParamError as exc:
            raise UsageError(f"--set {exc}") from None
    merged = {**vocab.defaults(), **base, **out}
    for err in vocab.validate_set(merged):
        raise UsageError(f"--set {err}")
    return out


def _num(x: float) -> str:
    """A value with its exact bits: repr, and float.hex when repr could hide a last-bit difference."""
    return "NaN (null)" if math.isnan(x) else f"{x!r} ({float(x).hex()})"


def format_mismatch(path: Path | str, m: Mismatch) -> str:
    more = f"; also {', '.join(m.others)}" if m.others else ""
    return (f"{path}: MISMATCH at tick {m.tick} (t_sim = {m.t_sim:g} s, tick #{m.index} of the log): "
            f"{m.signal} logged {_num(m.logged)}, replayed {_num(m.replayed)}{more}")


def format_differences(result: Replay) -> list[str]:
    lines = []
    for d in result.differences():
        unit = _UNITS.get(d.signal, "")
        if d.first_index is None:
            lines.append(f"  {d.signal:>9}: no difference at any tick")
            continue
        lines.append(f"  {d.signal:>9}: max |Δ| {d.max_abs:.4g} {unit} at tick {d.at_tick} "
                     f"(t_sim = {d.at_t_sim:g} s), RMS Δ {d.rms:.4g} {unit} (logged RMS {d.logged_rms:.4g} {unit}), "
                     f"first differs at tick {int(result.ticks[d.first_index])}")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    # scipy (the controller's design, 0.3–0.4 s to import) loads beside the reading of the log,
    # which spends much of its time in zstd without the GIL; the first controller waits for it.
    threading.Thread(target=importlib.import_module, args=("scipy.linalg",), name="import scipy",
                     daemon=True).start()
    try:
        args = build_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
        if args.closed_loop:
            raise UsageError("--closed-loop re-simulates the run, which is sim.whatif.main's job: "
                             "rov-autopilot (autopilot/cli.py) hands it there")
        if args.out is not None:
            raise UsageError("--out only applies to --closed-loop")
        return _run(args)
    except (UsageError, ReplayError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


def _run(args: argparse.Namespace) -> int:
    index = _index(args.log)
    head = _load_indexed(args.log, index, (TOPIC_PARAMS,))
    overrides = parse_overrides(args.set, head.params.initial, fixed=FIXED_BY_LOG) if args.set else {}
    with TerminalProgress(f"replaying {args.log.name}") as bar:
        _head, results = replay_file(args.log, [None, overrides] if overrides else [None], progress=bar)
    base = results[0]
    for note in base.notes:
        print(f"{args.log}: note: {note}")
    mismatch = base.first_mismatch()
    changes = (f"; {len(base.param_changes)} parameter change(s), first at tick {base.param_changes[0][0]}"
               if base.param_changes else "")
    if mismatch is None:
        print(f"{args.log}: {len(base)} ticks replayed at {base.loop_rate_hz:g} Hz: all "
              f"{len(base.fields)} {_WHAT[len(base.fields) > len(COMPARED_FIELDS)]} equal the log bit for bit{changes}")
    else:
        print(format_mismatch(args.log, mismatch))
    if not overrides:
        return 0 if mismatch is None else 1

    whatif = results[1]
    what = ", ".join(f"{k}={v:g}" for k, v in overrides.items())
    print(f"what-if {what}, open loop (the logged depths are fed back; the vehicle's response to the "
          f"changed thrust is not simulated):")
    for line in format_differences(_against(whatif, base)):
        print(line)
    if mismatch is not None:
        print(f"{args.log}: warning: the log itself does not replay exactly, so the differences above are "
              "against the replayed baseline, not the logged outputs")
        return 1
    return 0


def _against(whatif: Replay, base: Replay) -> Replay:
    """The what-if with the baseline replay as its reference (identical to the log when it matches)."""
    return Replay(whatif.ticks, whatif.t_sim, whatif.replayed, base.replayed, whatif.loop_rate_hz,
                  whatif.param_changes, whatif.overrides, whatif.notes)


if __name__ == "__main__":
    sys.exit(main())
