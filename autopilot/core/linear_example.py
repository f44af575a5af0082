"""The illustrative example of section III.A (eq. 1–4): a first-order plant under (extended) L1.

    plant      ẋ = −x + θ + u                                   (1)
    predictor  x̂̇ = −x̂ + θ̂ + u                                  (2)
    adaptation θ̂̇ = −Γ (x̂ − x)        (integral law, ERRATA note 1) (3)
    control    u = −C(s)(θ̂ − r) + u_PID,  C(s) = ω_c/(s + ω_c)     (4)
    u_PID = −Kp e − Ki ∫e − Kd ė,  e = x − r

The stability analysis builds its block diagram from these same pieces; this class runs them in
time, with the predictor/adaptation pair stepped by backward Euler so that Γ = 10⁵ is stable.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass


@dataclass
class LinearExampleGains:
    gamma: float = 1.0e5
    omega_c: float = 1.0
    kp: float = 0.0
    ki: float = 0.0
    kd: float = 0.0

    @property
    def extended(self) -> bool:
        return bool(self.kp or self.ki or self.kd)


class LinearExampleController:
    """Eq. (2)–(4) sampled at ``dt``; ``step(x, r, r_dot)`` returns u."""

    def __init__(self, gains: LinearExampleGains, dt: float) -> None:
        self.g = gains
        self.dt = dt
        self.a = math.exp(-gains.omega_c * dt)
        self.x_hat = 0.0
        self.theta_hat = 0.0
        self.u_f = 0.0  # output of C(s)
        self.integral = 0.0
        self.u_prev = 0.0
        self.x_prev: float | None = None

    def step(self, x: float, r: float, r_dot: float) -> float:
        h, g = self.dt, self.g
        # Joint backward Euler of (2)–(3) over the last interval, x held at its new value.
        hg = h * g.gamma
        x_hat = (self.x_hat + h * (self.theta_hat + self.u_prev) + h * hg * x) / (1.0 + h + h * hg)
        self.theta_hat = self.theta_hat - hg * (x_hat - x)
        self.x_hat = x_hat
        self.u_f = self.a * self.u_f + (1.0 - self.a) * (r - self.theta_hat)
        e = x - r
        x_dot = 0.0 if self.x_prev is None else (x - self.x_prev) / h
        self.x_prev = x
        u_pid = -g.kp * e - g.ki * self.integral - g.kd * (x_dot - r_dot)
        self.integral += e * h
        u = self.u_f + u_pid
        self.u_prev = u
        return u


def simulate(gains: LinearExampleGains, reference: Callable[[float], tuple[float, float]], duration: float,
             dt: float = 1e-3,
             theta: float = 0.0) -> tuple[list[float], list[float], list[float]]:
    """Run plant (1) in closed loop; ``reference(t) -> (r, ṙ)``. Returns (t, x, r) lists."""
    ctl = LinearExampleController(gains, dt)
    x, t = 0.0, 0.0
    ts, xs, rs = [], [], []
    e_h = math.exp(-dt)
    for _ in range(round(duration / dt)):
        r, r_dot = reference(t)
        u = ctl.step(x, r, r_dot)
        x = e_h * x + (1.0 - e_h) * (theta + u)  # exact for u held over the sample
        t += dt
        ts.append(t)
        xs.append(x)
        rs.append(r)
    return ts, xs, rs
