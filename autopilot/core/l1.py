"""The L1 adaptive part of the depth controller: state predictor, adaptation with projection, C(s).

Continuous-time design (section IV.C, eq. 10–13) for η = (z, ż):

    η̇  = A_m η + b (u_a + u_PID + θ ‖η‖∞ + σ),       A_m = A − b k_mᵀ,  b = [0, 1/M_z]ᵀ   (11)
    η̂̇ = A_m η̂ + b (u_a + u_PID + θ̂ ‖η‖∞ + σ̂)                                  (predictor)
    θ̂̇ = Γ Proj(θ̂, −η̃ᵀ P b ‖η‖∞),   σ̂̇ = Γ Proj(σ̂, −η̃ᵀ P b),   η̃ = η̂ − η        (adaptation)
    u_a = −C(s) (θ̂ ‖η‖∞ + σ̂ − k_g r),  k_g = −1 / (c A_m⁻¹ b),  u_m = −k_mᵀ η         (13)

Sampled implementation (docs/controller-discrete.md). The gradient law is stiff: its fast mode has
a rate of about √(Γ bᵀPb), i.e. hundreds of rad/s for Γ = 10⁴…10⁵, far beyond a 100 Hz loop. Two
discretizations of the adaptation are provided:

* ``IMPLICIT`` (default): backward Euler of the coupled predictor/adaptation step, the predictor
  propagated exactly (ZOH). Unconditionally stable for any Γ·dt; as Γ·dt → ∞ it becomes the
  deadbeat piecewise-constant law of L1 theory (the predictor lands on the measurement each tick).
* ``EULER``: the explicit gradient step. Stable only while Γ·dt²·bᵀPb·(1 + ‖η‖²) stays below
  about 4 (see :func:`euler_stability_number`); kept for comparison and for small Γ.

Everything here is plain arithmetic on floats or numpy arrays (see :mod:`autopilot.core.ops`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from autopilot.core.ops import SCALAR, Ops

EULER = 0
IMPLICIT = 1


@dataclass(frozen=True)
class L1Design:
    """Constant matrices and discretization coefficients of the L1 part (Remark 1: nominal M_z, D_z)."""

    mass: float
    damping: float
    k_m: tuple[float, float]
    k_g: float
    a_m: np.ndarray
    b: np.ndarray
    p_matrix: np.ndarray
    gamma: float
    omega_c: float
    theta_max: float
    sigma_max: float
    eps: float
    method: int

    @classmethod
    def from_params(cls, params: Mapping[str, float]) -> L1Design:
        m, d = params["MDL_MZ"], params["MDL_DZ"]
        wn, zeta = params["L1_WN"], params["L1_ZETA"]
        k1 = m * wn * wn
        k2 = 2.0 * zeta * wn * m - d
        a_m = np.array([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]])
        b = np.array([0.0, 1.0 / m])
        import scipy.linalg  # (here, not at the top: a third of a replay command's start-up, see replay.main)

        # A_mᵀ P + P A_m = −Q: scipy solves A X + X Aᴴ = Q, so pass A_mᵀ and −Q.
        p_matrix = scipy.linalg.solve_continuous_lyapunov(a_m.T, -params["L1_Q"] * np.eye(2))
        c = np.array([1.0, 0.0])
        k_g = float(-1.0 / (c @ np.linalg.solve(a_m, b)))
        return cls(m, d, (k1, k2), k_g, a_m, b, p_matrix, params["L1_GAMMA"], params["L1_WC"],
                   params["L1_THETA_MAX"], params["L1_SIGMA_MAX"], params["L1_PROJ_EPS"],
                   int(params["L1_ADAPT_METH"]))

    @property
    def p(self) -> np.ndarray:
        """P b: the direction of the predictor error that drives the adaptation."""
        return self.p_matrix @ self.b

    @functools.cached_property
    def inner_theta(self) -> float:
        """|θ̂| below which the projection operator is the identity (f(θ̂) ≤ 0)."""
        return self.theta_max / math.sqrt(1.0 + self.eps)

    @functools.cached_property
    def inner_sigma(self) -> float:
        return self.sigma_max / math.sqrt(1.0 + self.eps)

    @property
    def bpb(self) -> float:
        return float(self.b @ self.p_matrix @ self.b)

    def discretize(self, dt: float) -> Discrete:
        """Sampled-data predictor and C(s) coefficients at sample time ``dt``.

        The plant receives u_m = −k_mᵀη held over the sample (ZOH), so the predictor is the exact
        ZOH discretization of the *plant* A, b with the same held feedback on its own state:
        η̂⁺ = (Φ − Γ_b k_mᵀ) η̂ + Γ_b v, Φ = e^{A dt}, Γ_b = ∫₀^dt e^{A s} ds b. With the estimates equal
        to the truth it then reproduces the sampled plant exactly; its poles are the sampled-data
        image of A_m (→ e^{A_m dt} as dt → 0).
        """
        n = 2
        a = self.a_m + np.outer(self.b, self.k_m)  # the nominal plant A = A_m + b k_mᵀ
        big = np.zeros((n + 1, n + 1))
        big[:n, :n] = a * dt
        big[:n, n] = self.b * dt
        import scipy.linalg

        e = scipy.linalg.expm(big)
        phi, bd = e[:n, :n], e[:n, n]
        ad = phi - np.outer(bd, self.k_m)
        return Discrete(dt=dt, ad=tuple(map(float, ad.ravel())), bd=(float(bd[0]), float(bd[1])),
                        p=(float(self.p[0]), float(self.p[1])), pbd=float(self.p @ bd),
                        a_filter=math.exp(-self.omega_c * dt))


@dataclass(frozen=True)
class Discrete:
    """Per-sample-time coefficients, as plain floats for the per-tick arithmetic."""

    dt: float
    ad: tuple[float, ...]  # row-major 2×2 Φ − Γ_b k_mᵀ (sampled-data A_m)
    bd: tuple[float, float]  # Γ_b = ∫ e^{A s} ds b
    p: tuple[float, float]  # P b
    pbd: float  # (P b)ᵀ Bd
    a_filter: float  # e^{−ω_c dt}, pole of the discretized C(s)


def euler_stability_number(design: L1Design, dt: float, norm_eta: float = 0.0) -> float:
    """Spectral radius of the explicit (Euler) predictor-error/adaptation iteration.

    Below 1 the EULER method is stable at this Γ, dt and ‖η‖∞; IMPLICIT is stable for any value.
    """
    disc = design.discretize(dt)
    ad = np.array(disc.ad).reshape(2, 2)
    bd = np.array(disc.bd)
    p = np.array(disc.p)
    g = dt * design.gamma * (1.0 + norm_eta * norm_eta)
    # error x = η̃, δ = η_l − σ:  x⁺ = Ad x + Bd δ ;  δ⁺ = δ − g pᵀ x⁺
    m = np.zeros((3, 3))
    m[:2, :2] = ad
    m[:2, 2] = bd
    m[2, :2] = -g * (p @ ad)
    m[2, 2] = 1.0 - g * float(p @ bd)
    return float(max(abs(np.linalg.eigvals(m))))


def projection(theta: Any, y: Any, bound: float, eps: float, ops: Ops = SCALAR) -> Any:
    """L1 projection operator Proj(θ, y) for a scalar parameter with |θ| ≤ bound.

    With the convex f(θ) = ((1+ε)θ² − θ_max²) / (ε θ_max²): Proj = y (1 − f) when f > 0 and
    y·f'(θ) > 0, else y. The update is scaled to zero as θ reaches θ_max, never pushing outward.
    """
    if bound <= 0.0:
        return y * 0.0
    f = ((1.0 + eps) * theta * theta - bound * bound) / (eps * bound * bound)
    outward = (f > 0.0) & (y * theta > 0.0) if ops is not SCALAR else (f > 0.0 and y * theta > 0.0)
    return ops.where(outward, y * (1.0 - ops.minimum(f, 1.0)), y)


class L1Adaptive:
    """State predictor + adaptation + low-pass control law, one sample at a time.

    State: predictor η̂ = (z_hat, w_hat), estimates θ̂ (theta) and σ̂ (sigma), filter output u_a and the
    predictor's input of the last tick (v_prev). Everything starts at zero, as in the paper.
    """

    def __init__(self, design: L1Design, dt: float, ops: Ops = SCALAR) -> None:
        self.ops = ops
        self.design = design
        self.disc = design.discretize(dt)
        self.reset()

    def retune(self, design: L1Design, dt: float) -> None:
        """New gains or rate, same state: the change is bumpless in the estimates."""
        self.design = design
        self.disc = design.discretize(dt)

    def reset(self, zero: Any = 0.0) -> None:
        self.z_hat = zero
        self.w_hat = zero
        self.theta = zero
        self.sigma = zero
        self.u_a = zero
        self.v_prev = zero
        self.eta_l = zero
        self.initialized = False
        self._fresh = False

    def start(self, z: Any, w: Any) -> None:
        """Start the predictor on the measured state (η̃(0) = 0)."""
        self.z_hat = z
        self.w_hat = w
        self.initialized = True
        self._fresh = True

    def resume(self, z_hat: Any, w_hat: Any, theta: Any, sigma: Any, u_a: Any, v_prev: Any, n: Any) -> None:
        """Continue after a tick that left these values (``n`` = its ‖η‖∞): the predictor has started."""
        self.z_hat, self.w_hat, self.theta, self.sigma, self.u_a, self.v_prev = z_hat, w_hat, theta, sigma, u_a, v_prev
        self.eta_l = theta * n + sigma  # as update left it
        self.initialized, self._fresh = True, False

    @property
    def started(self) -> bool:
        """The predictor has been placed on a measurement and has stepped since."""
        return self.initialized and not self._fresh

    def update(self, z: Any, w: Any, r: Any) -> Any:
        """One tick: adapt on the measured state η = (z, w), then return u_a for reference r (eq. 13)."""
        d, des = self.disc, self.design
        n = self.ops.maximum(abs(z), abs(w))
        if not self.initialized:
            self.start(z, w)
        if self._fresh:
            # The predictor was just placed on the measurement: nothing to propagate or adapt yet.
            self._fresh = False
            self.eta_l = self.theta * n + self.sigma
        else:
            self.eta_l = self._adapt(z, w, n)
        eta_l = self.eta_l
        a = d.a_filter
        self.u_a = a * self.u_a + (1.0 - a) * (des.k_g * r - eta_l)
        return self.u_a

    def _adapt(self, z: Any, w: Any, n: Any) -> Any:
        """Propagate the predictor over the last interval and update θ̂, σ̂ (steps 3–4)."""
        d, des, ops = self.disc, self.design, self.ops
        a11, a12, a21, a22 = d.ad
        b1, b2 = d.bd
        p1, p2 = d.p
        v = self.v_prev
        q1 = a11 * self.z_hat + a12 * self.w_hat + b1 * v
        q2 = a21 * self.z_hat + a22 * self.w_hat + b2 * v
        n2 = 1.0 + n * n
        g = d.dt * des.gamma * n2
        eta_l0 = self.theta * n + self.sigma
        if des.method == IMPLICIT:
            eta_l = (eta_l0 - g * (p1 * (q1 - z) + p2 * (q2 - w))) / (1.0 + g * d.pbd)
        else:
            eta_l = eta_l0 - g * (p1 * (q1 + b1 * eta_l0 - z) + p2 * (q2 + b2 * eta_l0 - w))
        delta = eta_l - eta_l0
        th_max, sg_max = des.theta_max, des.sigma_max
        d_theta, d_sigma = delta * n / n2, delta / n2
        if ops is SCALAR and abs(self.theta) < des.inner_theta and abs(self.sigma) < des.inner_sigma:
            # Inside the projection's boundary layer Proj(θ, y) = y: skip the operator (hot path).
            theta, sigma = self.theta + d_theta, self.sigma + d_sigma
            self.theta = -th_max if theta < -th_max else th_max if theta > th_max else theta
            self.sigma = -sg_max if sigma < -sg_max else sg_max if sigma > sg_max else sigma
        else:
            self.theta = ops.clip(self.theta + projection(self.theta, d_theta, th_max, des.eps, ops),
                                  -th_max, th_max)
            self.sigma = ops.clip(self.sigma + projection(self.sigma, d_sigma, sg_max, des.eps, ops),
                                  -sg_max, sg_max)
        eta_l = self.theta * n + self.sigma
        used = eta_l if des.method == IMPLICIT else eta_l0
        self.z_hat = q1 + b1 * used
        self.w_hat = q2 + b2 * used
        return eta_l

    def u_m(self, z: Any, w: Any) -> Any:
        """u_m = −k_mᵀ η (eq. 13)."""
        k1, k2 = self.design.k_m
        return -(k1 * z + k2 * w)

    def applied(self, v: Any) -> None:
        """Tell the predictor what really reached the plant this tick (τ_applied − u_m)."""
        self.v_prev = v
