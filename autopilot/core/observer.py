"""Alpha-beta observer of depth and depth rate from the depth sensor (section IV.A, ref. [11])."""

from __future__ import annotations

from typing import Any

from autopilot.core.ops import SCALAR, Ops


class AlphaBetaObserver:
    """ẑ⁻ = ẑ + h ŵ;  ρ = y − ẑ⁻;  ẑ = ẑ⁻ + α ρ;  ŵ = ŵ + (β/h) ρ.

    A missing reading (NaN) skips the correction: the observer coasts on its rate estimate, and the
    caller's failsafe decides how long that is acceptable. A constant-rate ramp is followed with
    zero steady lag for any stable (α, β) (0 < α < 1, 0 < β < 4 − 2α).
    """

    def __init__(self, alpha: float, beta: float, ops: Ops = SCALAR) -> None:
        self.alpha = alpha
        self.beta = beta
        self.ops = ops
        self.z: Any = 0.0
        self.w: Any = 0.0
        self.started = False

    def reset(self, z: Any = 0.0) -> None:
        self.z = z
        self.w = z * 0.0
        self.started = False

    def resume(self, z: Any, w: Any) -> None:
        """Continue from these estimates (a started observer's)."""
        self.z, self.w, self.started = z, w, True

    def update(self, y: Any, dt: float) -> tuple[Any, Any]:
        ops = self.ops
        valid = ops.isfinite(y)
        if not self.started:
            if ops is SCALAR and not valid:
                return self.z, self.w
            self.z = ops.where(valid, y, self.z)
            self.started = True
            return self.z, self.w
        z_pred = self.z + dt * self.w
        rho = ops.where(valid, y - z_pred, 0.0) if ops is not SCALAR else (y - z_pred if valid else 0.0)
        self.z = z_pred + self.alpha * rho
        self.w = self.w + (self.beta / dt) * rho
        return self.z, self.w
