"""Pre-arm checks, and the phase-margin check computed off the loop.

Arming is refused, with every reason told to the operator, when

* the depth sensor is not trusted (:class:`~autopilot.vehicle.sensor_health.DepthSensorHealth`),
* the parameters in force are inconsistent (:func:`autopilot.vocabulary.params.validate_set`, with
  LOOP_RATE_HZ = the rate the loop really runs at),
* the sampled loop's phase margin at hover is below ARM_MARGIN_PM (section III analysis of the
  parameters in force, :mod:`autopilot.stability`), or the closed loop is unstable,
* the vehicle is deeper than DEPTH_MAX, or AUTO is selected without a mission to fly.

The margin takes tens of milliseconds to compute — several ticks — and its libraries seconds to
import, so :class:`MarginCheck` runs it on a worker thread whenever the parameter version changes;
the pre-arm check reads the last result ("stability check still running" until there is one).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from autopilot.vocabulary.modes import Mode
from autopilot.vocabulary.params import validate_set


@dataclass(frozen=True)
class MarginResult:
    version: int
    pm_deg: float
    stable: bool
    error: str = ""


MarginFn = Callable[[Mapping[str, float]], tuple[float, bool]]


def sampled_phase_margin(params: Mapping[str, float]) -> tuple[float, bool]:
    """(phase margin in degrees, closed loop stable) of the sampled ROV loop at hover: the loop the
    vehicle flies, at LOOP_RATE_HZ (:func:`autopilot.stability.preview.margins_for_params`)."""
    from autopilot.stability.preview import margins_for_params

    m = margins_for_params(params).discrete
    return float(m.pm_deg), bool(m.stable)


class MarginCheck:
    """Computes the margin of each parameter version on a daemon thread; never blocks the caller."""

    def __init__(self, margin_fn: MarginFn = sampled_phase_margin, threaded: bool = True) -> None:
        self._fn = margin_fn
        self._threaded = threaded
        self._lock = threading.Lock()
        self._wanted: tuple[int, dict[str, float]] | None = None
        self._result: MarginResult | None = None
        self._wake = threading.Event()
        self._thread: threading.Thread | None = None
        if threaded:
            # The numerics (python-control, scipy.signal: about 2 s to import) load on the worker,
            # so the vehicle is on the link at once; arming waits for the first result.
            self._thread = threading.Thread(target=self._run, name="margin-check", daemon=True)
            self._thread.start()

    def request(self, version: int, params: Mapping[str, float]) -> None:
        with self._lock:
            self._wanted = (version, dict(params))
        if self._threaded:
            self._wake.set()
        else:
            self._compute_pending()

    def result(self, version: int) -> MarginResult | None:
        """The result for ``version``, or None while it is being computed."""
        r = self._result
        return r if r is not None and r.version == version else None

    def _run(self) -> None:
        while True:
            self._wake.wait()
            self._wake.clear()
            self._compute_pending()

    def _compute_pending(self) -> None:
        with self._lock:
            job, self._wanted = self._wanted, None
        if job is None:
            return
        version, params = job
        try:
            pm, stable = self._fn(params)
            self._result = MarginResult(version, pm, stable)
        except Exception as exc:
            self._result = MarginResult(version, math.nan, False, f"{type(exc).__name__}: {exc}")


def prearm_failures(*, params: Mapping[str, float], sensor_reason: str, depth: float | None,
                    mode: Mode, has_plan: bool, margin: MarginResult | None) -> list[str]:
    """Every reason not to arm now (empty = ready)."""
    reasons: list[str] = []
    if sensor_reason:
        reasons.append(sensor_reason)
    reasons.extend(str(err) for err in validate_set(params))
    if margin is None:
        reasons.append("stability check still running, retry in a moment")
    elif margin.error:
        reasons.append(f"stability check failed: {margin.error}")
    elif not margin.stable:
        reasons.append("closed loop unstable with these gains")
    elif math.isnan(margin.pm_deg) or margin.pm_deg < params["ARM_MARGIN_PM"]:
        reasons.append(f"phase margin {margin.pm_deg:.1f} deg below ARM_MARGIN_PM {params['ARM_MARGIN_PM']:g}")
    if depth is not None and depth > params["DEPTH_MAX"]:
        reasons.append(f"depth {depth:.2f} m beyond DEPTH_MAX {params['DEPTH_MAX']:g} m")
    if mode is Mode.AUTO and not has_plan:
        reasons.append("AUTO selected but no mission loaded")
    return reasons
