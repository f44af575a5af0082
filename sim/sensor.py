"""The depth sensor: conversions at a fixed rate, with resolution, noise, bias, delay and faults.

A reading is produced at each conversion instant m / rate_hz; between conversions
:meth:`DepthSensorModel.sample` returns NaN ("no new reading"), which the controller's observer
treats as a missing measurement and coasts over. A reading is

    y = q(z(t − d) + bias + n),    n ~ N(0, noise²),    q(x) = resolution · round(x / resolution)   (half to even)

Faults (scheduled, the same for every run of a batch): ``nan`` (no valid reading for a while),
``stuck`` (the last good reading repeated bit for bit), ``spike`` (one reading off by an amount).

Noise comes from one ``numpy.random.Generator`` per run, drawn in blocks, so run i of a batch
sees exactly the noise of a single run with the same seed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from autopilot.core.ops import ARRAY, SCALAR, Ops
from sim.vehicle import AC_ROV_SENSOR, DepthSensor

#: Noise samples drawn per generator call.
_BLOCK = 1024
#: Slack when comparing the clock with a conversion instant (float sums of dt).
_EPS_T = 1e-9

FAULT_KINDS = ("nan", "stuck", "spike")


@dataclass(frozen=True)
class SensorFault:
    """``kind`` from t_s for duration_s (nan, stuck) or once at t_s (spike, by amplitude_m)."""

    kind: str
    t_s: float
    duration_s: float = 0.0
    amplitude_m: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"sensor fault kind {self.kind!r} is not one of {', '.join(FAULT_KINDS)}")


class DepthSensorModel:
    """The sensor of one vehicle (``ops=SCALAR``) or of a batch of ``n`` (``ops=ARRAY``)."""

    __slots__ = (
        "_bi",
        "_block",
        "_faults",
        "_gens",
        "_last",
        "_next_k",
        "_ri",
        "_ring",
        "n",
        "ops",
        "period",
        "spec",
    )

    def __init__(self, spec: DepthSensor = AC_ROV_SENSOR, ops: Ops = SCALAR, n: int | None = None,
                 faults: Sequence[SensorFault] = ()) -> None:
        if (ops is ARRAY) != (n is not None):
            raise ValueError("give n (number of runs) exactly when ops is ARRAY")
        spec.check()
        self.spec = spec
        self.ops = ops
        self.n = n
        self.period = 1.0 / spec.rate_hz
        self._faults = tuple(sorted(faults, key=lambda f: f.t_s))
        self.reset(0)

    def reset(self, seed: int | Sequence[int]) -> None:
        """Restart the sensor; ``seed`` is one int, or one per run for a batch."""
        if self.n is None:
            if not isinstance(seed, int):
                raise TypeError("a single sensor takes one integer seed")
            self._gens = [np.random.default_rng(seed)]
        else:
            seeds = [seed + i for i in range(self.n)] if isinstance(seed, int) else list(seed)
            if len(seeds) != self.n:
                raise ValueError(f"{len(seeds)} seeds for {self.n} runs")
            self._gens = [np.random.default_rng(s) for s in seeds]
        self._bi = _BLOCK
        self._block: Any = None
        self._next_k = 0
        delay_n = round(self.spec.delay_s * self.spec.rate_hz)
        self._ring: list[Any] = [None] * (delay_n + 1)
        self._ri = 0
        self._last: Any = math.nan if self.n is None else np.full(self.n, math.nan)

    def _noise(self) -> Any:
        if self._bi >= _BLOCK:
            if self.n is None:
                self._block = self._gens[0].standard_normal(_BLOCK).tolist()
            else:
                # Each run's generator refills its own row of one reused buffer; a tick reads a
                # column (a strided view: cheaper than transposing the block).
                if self._block is None:
                    self._block = np.empty((self.n, _BLOCK))
                for i, g in enumerate(self._gens):
                    g.standard_normal(out=self._block[i])
            self._bi = 0
        x = self._block[self._bi] if self.n is None else self._block[:, self._bi]
        self._bi += 1
        return x

    def sample(self, t: float, z: Any) -> Any:
        """The reading at time ``t`` of true depth ``z``: a new conversion, or NaN if none is due."""
        if t + _EPS_T < self._next_k * self.period:
            return math.nan if self.n is None else _nan_like(self.n)
        # Catch up with conversions skipped by a long step: only the latest one is reported.
        self._next_k = math.floor((t + _EPS_T) / self.period) + 1
        ring = self._ring
        if len(ring) > 1:
            ring[self._ri] = z
            self._ri = (self._ri + 1) % len(ring)
            old = ring[self._ri]
            z = z if old is None else old  # before the delay line fills, report the oldest we have
        spec = self.spec
        y = z + spec.bias_m if spec.bias_m else z
        if spec.noise_m > 0.0:
            bi = self._bi
            if bi < _BLOCK and self.n is None:  # the per-tick path of a single run, without a call
                self._bi = bi + 1
                y = y + spec.noise_m * self._block[bi]
            else:
                y = y + spec.noise_m * self._noise()
        res = spec.resolution_m
        if res > 0.0:
            # Round half to even in both cases, so that a batch reproduces single runs bit for bit.
            y = (round(y / res) if self.n is None else np.rint(y / res)) * res
        if self._faults:
            y = self._apply_faults(t, y)
        self._last = y
        return y

    def _apply_faults(self, t: float, y: Any) -> Any:
        for f in self._faults:
            if f.t_s > t + _EPS_T:
                break
            if f.kind == "spike":
                if t < f.t_s + self.period - _EPS_T:
                    y = y + f.amplitude_m
            elif t < f.t_s + f.duration_s - _EPS_T:
                # nan: no valid reading; stuck: the last reading again, bit for bit.
                y = (math.nan if self.n is None else _nan_like(self.n)) if f.kind == "nan" else self._last
        return y


def _nan_like(n: int) -> np.ndarray:
    return np.full(n, math.nan)
