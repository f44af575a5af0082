"""Run metrics (issue 3), computed from recorded signals of one run (1-D) or of a batch (2-D, T × N).

All errors use the *true* depth of the plant, e = z − r (the sensor's noise is not the
controller's error). Keys of :data:`METRIC_KEYS`, SI units:

* ``settling_time_s``: first time after which the depth stays within 5 % of the first hold depth
  until that hold ends, measured from the start (NaN if it never settles);
* ``overshoot_m``: largest excursion beyond the first hold depth, in the direction of approach,
  during that hold;
* ``rms_error_m``, ``max_error_m``: over the whole run;
* ``rms_error_ramps_m``: while the reference moves (ṙ ≠ 0);
* ``lag_s``: the time shift τ for which z(t + τ) best matches r(t) on the ramps (least squares);
* ``holding_thrust_n``: total thruster force, mean over the holds below the surface;
* ``recoveries``: per punctual disturbance: ``t_s``, ``peak_deviation_m`` (largest |e| before the
  next disturbance), ``recovery_s`` (from t_s until |e| ≤ 2 cm and stays so for 1 s; 0 if it never
  left the band, NaN if it did not come back before the next disturbance or the end);
* ``sim_s``, ``wall_s``: simulated and wall-clock duration (set by the runner).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from autopilot.core.trajectory import Trajectory

METRIC_KEYS = ("settling_time_s", "overshoot_m", "rms_error_m", "rms_error_ramps_m", "max_error_m", "lag_s",
               "holding_thrust_n", "recoveries", "sim_s", "wall_s")
#: The scalar metrics (the ones a batch summarises with percentiles).
SCALAR_KEYS = ("settling_time_s", "overshoot_m", "rms_error_m", "rms_error_ramps_m", "max_error_m", "lag_s",
               "holding_thrust_n", "recovery_mean_s", "recovery_max_s", "peak_deviation_max_m")

SETTLE_BAND = 0.05  # fraction of the first hold depth
RECOVERY_BAND_M = 0.02
RECOVERY_STAY_S = 1.0
LAG_RANGE_S = (-10.0, 30.0)


def first_hold(traj: Trajectory) -> tuple[float, float, float] | None:
    """(t_start, t_end, depth) of the first hold below the surface, or None."""
    for s in traj.segments:
        if s.rate == 0.0 and s.r0 > 0.0:
            return s.t0, s.t1, s.r0
    return None


def compute(t: np.ndarray, r: np.ndarray, r_dot: np.ndarray, z: np.ndarray, thrust: np.ndarray,
            traj: Trajectory, events: Sequence[float] = ()) -> dict[str, Any]:
    """Metrics of one run (z, thrust 1-D) or of N runs (z, thrust of shape (len(t), N)).

    With 2-D input every scalar metric is an array of N values and ``recoveries`` a list of dicts of
    arrays. ``t``, ``r`` and ``r_dot`` are shared (1-D).
    """
    batch = z.ndim == 2
    rr = r[:, None] if batch else r
    e = z - rr
    out: dict[str, Any] = {}
    out["settling_time_s"], out["overshoot_m"] = _settling(t, z, traj)
    out["rms_error_m"] = np.sqrt(np.mean(e * e, axis=0))
    ramps = r_dot != 0.0
    out["rms_error_ramps_m"] = (np.sqrt(np.mean(e[ramps] ** 2, axis=0)) if ramps.any()
                                else _nan(z))
    out["max_error_m"] = np.max(np.abs(e), axis=0)
    out["lag_s"] = _lag(t, r, z, ramps)
    holds = (r_dot == 0.0) & (r > 0.0)
    out["holding_thrust_n"] = np.mean(thrust[holds], axis=0) if holds.any() else _nan(z)
    out["recoveries"] = _recoveries(t, e, events)
    if not batch:
        for k, v in list(out.items()):
            if k != "recoveries":
                out[k] = float(v)
        out["recoveries"] = [{k: float(v) for k, v in rec.items()} for rec in out["recoveries"]]
    return out


def summary(m: dict[str, Any]) -> dict[str, Any]:
    """Scalar metrics plus the recovery aggregates (mean and max recovery, largest peak)."""
    out = {k: m[k] for k in SCALAR_KEYS[:7]}
    recs = m["recoveries"]
    if recs:
        rec = np.array([x["recovery_s"] for x in recs], dtype=float)
        peak = np.array([x["peak_deviation_m"] for x in recs], dtype=float)
        # A run that did not recover from a disturbance counts as infinitely slow.
        rec_inf = np.where(np.isnan(rec), np.inf, rec)
        out["recovery_mean_s"] = np.mean(rec_inf, axis=0)
        out["recovery_max_s"] = np.max(rec_inf, axis=0)
        out["peak_deviation_max_m"] = np.max(peak, axis=0)
    else:
        for k in SCALAR_KEYS[7:]:
            out[k] = math.nan * np.ones_like(np.asarray(m["rms_error_m"]))
    return out


def _nan(z: np.ndarray) -> Any:
    return np.full(z.shape[1], math.nan) if z.ndim == 2 else math.nan


def _settling(t: np.ndarray, z: np.ndarray, traj: Trajectory) -> tuple[Any, Any]:
    hold = first_hold(traj)
    if hold is None:
        return _nan(z), _nan(z)
    t0, t1, depth = hold
    win = t < t1
    zw = z[win]
    outside = np.abs(zw - depth) > SETTLE_BAND * depth
    n = zw.shape[0]
    # Index of the last sample outside the band (−1 if none).
    rev = outside[::-1]
    any_out = rev.any(axis=0)
    last_out = np.where(any_out, n - 1 - np.argmax(rev, axis=0), -1)
    tw = t[win]
    settled = np.where(last_out + 1 < n, tw[np.minimum(last_out + 1, n - 1)], math.nan)
    settled = np.where(last_out < 0, tw[0], settled)
    direction = 1.0 if depth >= traj.start_depth else -1.0
    in_hold = tw >= t0
    overshoot = (np.maximum(np.max(direction * (zw[in_hold] - depth), axis=0), 0.0) if in_hold.any()
                 else _nan(z))
    return settled, overshoot


def _lag(t: np.ndarray, r: np.ndarray, z: np.ndarray, ramps: np.ndarray) -> Any:
    """Least-squares time shift of z against r on the ramp samples: coarse grid, then fine."""
    idx = np.nonzero(ramps)[0]
    if idx.size == 0 or t.size < 2:
        return _nan(z)
    h = float(t[1] - t[0])
    n = t.size

    def cost(shifts: np.ndarray) -> np.ndarray:
        # cost[s, ...] = mean over ramp samples (with i + s in range) of (z[i + s] − r[i])².
        rows = []
        for s in shifts:
            j = idx + s
            ok = (j >= 0) & (j < n)
            if not ok.any():
                rows.append(np.full(z.shape[1:], np.inf))
                continue
            d = z[j[ok]] - (r[idx[ok]][:, None] if z.ndim == 2 else r[idx[ok]])
            rows.append(np.mean(d * d, axis=0))
        return np.array(rows)

    lo, hi = round(LAG_RANGE_S[0] / h), round(LAG_RANGE_S[1] / h)
    coarse_step = max(1, round(0.5 / h))
    coarse = np.arange(lo, hi + 1, coarse_step)
    best = coarse[np.argmin(cost(coarse), axis=0)]
    if z.ndim == 1:
        fine = np.arange(best - coarse_step, best + coarse_step + 1)
        return float(fine[np.argmin(cost(fine))] * h)
    # Batch: refine on the union of neighbourhoods, then pick per run within its own neighbourhood.
    offsets = np.arange(-coarse_step, coarse_step + 1)
    fine = np.unique((best[None, :] + offsets[:, None]).ravel())
    c = cost(fine)  # (len(fine), N)
    mask = np.abs(fine[:, None] - best[None, :]) <= coarse_step
    c = np.where(mask, c, np.inf)
    return fine[np.argmin(c, axis=0)] * h


def _recoveries(t: np.ndarray, e: np.ndarray, events: Sequence[float]) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    if t.size < 2:
        return out
    h = float(t[1] - t[0])
    stay = max(1, round(RECOVERY_STAY_S / h))
    ev = sorted(events)
    for k, te in enumerate(ev):
        i0 = int(np.searchsorted(t, te))
        i1 = int(np.searchsorted(t, ev[k + 1])) if k + 1 < len(ev) else t.size
        if i0 >= i1:
            continue
        a = np.abs(e[i0:i1])
        peak = np.max(a, axis=0)
        i_peak = np.argmax(a, axis=0)
        bad = (a > RECOVERY_BAND_M).astype(np.int32)
        cs = np.concatenate([np.zeros((1, *a.shape[1:]), dtype=np.int64), np.cumsum(bad, axis=0)])
        w = a.shape[0]
        ends = np.minimum(np.arange(w) + stay, w)
        stays_in = (cs[ends] - cs[:w]) == 0  # (w, ...) : in the band for the next `stay` samples
        pos = np.arange(w).reshape((w,) + (1,) * (a.ndim - 1))
        cand = stays_in & (pos >= i_peak)
        found = cand.any(axis=0)
        first = np.argmax(cand, axis=0)
        rec = np.where(found, t[np.minimum(i0 + first, t.size - 1)] - te, math.nan)
        rec = np.where(peak <= RECOVERY_BAND_M, 0.0, rec)
        out.append({"t_s": np.asarray(te) * np.ones_like(peak), "peak_deviation_m": peak, "recovery_s": rec})
    return out
