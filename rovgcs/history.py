"""The recent past of the telemetry, for the live plots: fixed-size numpy ring buffers.

Appending is O(batch) and reading a time window returns contiguous copies, so a redraw costs the
same after an hour as after a minute. Points are thinned to the plot's width before plotting
(:func:`decimate`), keeping each bucket's extremes so that spikes stay visible.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from rovgcs.state import Sample

#: Columns kept for each sample; thrust columns follow as thrust1, thrust2, …
SCALAR_COLUMNS = ("t", "depth", "reference", "error", "theta_hat", "sigma_hat", "force")


@dataclass(frozen=True)
class Window:
    """Columns of the samples inside a time window (each a 1-D float array of the same length)."""

    columns: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __len__(self) -> int:
        return len(self.columns["t"])


class History:
    """Ring buffers of the last ``capacity`` samples."""

    def __init__(self, capacity: int = 60_000, thrusters: int = 2) -> None:
        self.capacity = capacity
        self.names = (*SCALAR_COLUMNS, *(f"thrust{i + 1}" for i in range(thrusters)))
        self._data = np.full((len(self.names), capacity), np.nan)
        self._n = 0  # samples stored (≤ capacity)
        self._head = 0  # index of the next write
        self.thrusters = thrusters

    def __len__(self) -> int:
        return self._n

    def clear(self) -> None:
        self._n = 0
        self._head = 0

    @property
    def last_time(self) -> float | None:
        if self._n == 0:
            return None
        return float(self._data[0, (self._head - 1) % self.capacity])

    def extend(self, samples: Iterable[Sample]) -> None:
        """Append samples; a sample older than the last one (vehicle reboot, replay seek) starts afresh."""
        rows: list[tuple[float, ...]] = []
        last = self.last_time
        for s in samples:
            if last is not None and s.t < last:
                self.clear()
                rows = []
            thrust = list(s.thrust[: self.thrusters]) + [np.nan] * (self.thrusters - len(s.thrust))
            rows.append((s.t, s.depth, s.reference, s.error, s.theta_hat, s.sigma_hat, s.force, *thrust))
            last = s.t
        if not rows:
            return
        block = np.asarray(rows, dtype=float).T[:, -self.capacity:]
        k = block.shape[1]
        first = min(k, self.capacity - self._head)
        self._data[:, self._head:self._head + first] = block[:, :first]
        self._data[:, : k - first] = block[:, first:]
        self._head = (self._head + k) % self.capacity
        self._n = min(self.capacity, self._n + k)

    def _ordered(self) -> np.ndarray:
        if self._n < self.capacity:
            return self._data[:, : self._n]
        return np.concatenate((self._data[:, self._head:], self._data[:, : self._head]), axis=1)

    def window(self, seconds: float) -> Window:
        """The samples of the last ``seconds`` of vehicle time (all of them if ``seconds`` ≤ 0)."""
        data = self._ordered()
        if seconds > 0 and data.shape[1]:
            t = data[0]
            start = int(np.searchsorted(t, t[-1] - seconds, side="left"))
            data = data[:, start:]
        return Window({name: data[i].copy() for i, name in enumerate(self.names)})


def decimate(t: np.ndarray, y: np.ndarray, buckets: int) -> tuple[np.ndarray, np.ndarray]:
    """At most 2·``buckets`` + 2 points of (t, y): the min and max of each bucket, in time order,
    and always the first and last points (so the time span is kept).

    NaN values (not yet received) are dropped first.
    """
    keep = np.isfinite(y) & np.isfinite(t)
    t, y = t[keep], y[keep]
    if buckets <= 0 or len(t) <= 2 * buckets:
        return t, y
    edges = np.linspace(0, len(t), buckets + 1).astype(int)
    out_t: list[float] = []
    out_y: list[float] = []
    for a, b in itertools.pairwise(edges):
        if b <= a:
            continue
        seg = y[a:b]
        i, j = int(np.argmin(seg)), int(np.argmax(seg))
        for k in sorted({i, j}):
            out_t.append(float(t[a + k]))
            out_y.append(float(seg[k]))
    if out_t[0] != t[0]:
        out_t.insert(0, float(t[0]))
        out_y.insert(0, float(y[0]))
    if out_t[-1] != t[-1]:
        out_t.append(float(t[-1]))
        out_y.append(float(y[-1]))
    return np.asarray(out_t), np.asarray(out_y)
