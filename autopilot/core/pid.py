"""The PID extension of the L1 controller (section II, eq. 4): u_PID = −Kp e − Ki ∫e − Kd ė."""

from __future__ import annotations

import math
from typing import Any

from autopilot.core.ops import SCALAR, Ops


class Pid:
    """PID on e = z − r with a first-order filtered derivative and conditional-integration anti-windup.

    The derivative acts on ė = ż − ṙ from the observer and the trajectory's rate rather than on a
    differenced error, so a ramp reference adds no derivative kick. The integral term's force is
    limited to ±imax, and integration stops while the actuators saturate in the direction the
    integrator would push further (the classic clamping scheme).
    """

    def __init__(self, kp: float, ki: float, kd: float, imax: float, d_cutoff_hz: float, dt: float,
                 ops: Ops = SCALAR) -> None:
        self.ops = ops
        self.integral: Any = 0.0
        self.d_filt: Any = 0.0
        self.retune(kp, ki, kd, imax, d_cutoff_hz, dt)

    def retune(self, kp: float, ki: float, kd: float, imax: float, d_cutoff_hz: float, dt: float) -> None:
        self.kp, self.ki, self.kd, self.imax, self.dt = kp, ki, kd, imax, dt
        self.a_d = math.exp(-2.0 * math.pi * d_cutoff_hz * dt)
        # Keep the integral's force within the (possibly new) limit.
        self._i_lim = imax / ki if ki > 0.0 else 0.0
        self.integral = self.ops.clip(self.integral, -self._i_lim, self._i_lim)

    def reset(self, zero: Any = 0.0) -> None:
        self.integral = zero
        self.d_filt = zero

    def output(self, e: Any, e_dot: Any) -> Any:
        """u_PID for this tick (updates the derivative filter, not the integrator)."""
        self.d_filt = self.a_d * self.d_filt + (1.0 - self.a_d) * e_dot
        return -self.kp * e - self.ki * self.integral - self.kd * self.d_filt

    def integrate(self, e: Any, saturation: Any) -> None:
        """Advance ∫e unless that pushes further into saturation (saturation = +1 high, −1 low, 0 none).

        The integral force is −Ki ∫e, so integrating e > 0 pushes the force down (−1 direction).
        """
        ops = self.ops
        if ops is SCALAR:
            push = -1.0 if e > 0.0 else 1.0 if e < 0.0 else 0.0
            if saturation == 0.0 or push != saturation:
                i = self.integral + e * self.dt
                lim = self._i_lim
                self.integral = -lim if i < -lim else lim if i > lim else i
            return
        push = ops.sign(-e)
        frozen = (saturation != 0) & (push == saturation)
        # A frozen integral is kept as it is (not + 0.0, which turns −0.0 into +0.0): bit for bit the scalar path.
        self.integral = ops.where(frozen, self.integral,
                                  ops.clip(self.integral + e * self.dt, -self._i_lim, self._i_lim))
