"""AC-ROV heave dynamics with its two vertical thrusters (eq. 7–8), on floats or arrays of runs.

Body-frame heave (eq. 7), depth positive down, J = cos φ cos ϑ:

    ż   = J w
    M_z ẇ = τ_z + J (W − B) − D_z w_r − D_q w_r |w_r| + w_dz,      w_r = w − J w_c
    τ_z = T K u = T1 f1 + T2 f2                                      (eq. 8)

with the water's vertical velocity w_c (a steady current), the external force w_dz (impacts) and
each thruster's force f_i following its dead-banded, saturated command with a first-order lag:

    τ_t ḟ_i = K dz(sat(u_i)) − f_i,      dz(v) = sign(v) max(|v| − v_db, 0)

The surface is a boundary: the vehicle cannot rise above z = 0 (it floats there, its upward speed
is taken away), which is how a positively buoyant vehicle rests at the start of a dive.

Integration over one step h with the command held: the thruster lag is solved exactly (so the
force at t, t + h/2 and t + h is known in closed form) and (z, w) take one classical RK4 step with
those forces. At the 100 Hz loop rate the RK4 error is far below the sensor's resolution (see
tests/sim/test_plant.py). All per-step arithmetic is plain operators plus the few functions of
:mod:`autopilot.core.ops`, so one :class:`Plant` is a single vehicle (floats, ``SCALAR``) or a
batch of N vehicles with different parameters (numpy arrays, ``ARRAY``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from autopilot.core.ops import ARRAY, SCALAR, Ops
from sim.vehicle import AC_ROV, Vehicle


class Plant:
    """Heave state (z, w) and thruster forces (f1, f2) of one vehicle or of a batch.

    Inputs besides the volts are attributes the caller sets when they change (they are held until
    changed): ``j`` = cos φ cos ϑ, ``f_ext`` external force N (body z, positive down),
    ``current`` vertical water velocity m/s (positive down), ``buoyancy_delta`` change of B − W in N
    (negative = the vehicle got heavier).

    ``mass_scale``, ``damping_scale`` and ``buoyancy_scale`` multiply M_z, both damping terms and
    B − W; with ``ops=ARRAY`` they are arrays of length ``n`` (one vehicle per element).
    """

    __slots__ = ("_cache_dt", "_ea", "_eh", "_h6", "_hh", "_lagged", "_unit_t", "buoy", "buoyancy_delta", "current",
                 "d_lin", "d_quad", "db", "dl_m", "dq_m", "f1", "f2", "f_ext", "heave", "inv_m", "j", "k", "n",
                 "neg_buoy_m", "ops", "t1", "t2", "tau", "vehicle", "vmax", "w", "z")

    def __init__(self, vehicle: Vehicle = AC_ROV, ops: Ops = SCALAR, n: int | None = None,
                 mass_scale: Any = 1.0, damping_scale: Any = 1.0, buoyancy_scale: Any = 1.0) -> None:
        if (ops is ARRAY) != (n is not None):
            raise ValueError("give n (number of runs) exactly when ops is ARRAY")
        vehicle.check()
        self.vehicle = vehicle
        self.ops = ops
        self.n = n
        self.inv_m = 1.0 / (vehicle.m_z * self._as(mass_scale))
        ds = self._as(damping_scale)
        self.d_lin = vehicle.damping_lin * ds
        self.d_quad = vehicle.damping_quad * ds
        # Damping per unit mass, used by the per-step arithmetic.
        self.dl_m = self.d_lin * self.inv_m
        self.dq_m = self.d_quad * self.inv_m
        self.buoy = vehicle.buoyancy_n * self._as(buoyancy_scale)
        self.neg_buoy_m = -self.buoy * self.inv_m  # J (W − B) / M_z at J = 1
        self.k, self.t1, self.t2 = vehicle.thruster_k, vehicle.thruster_t1, vehicle.thruster_t2
        self.vmax, self.db, self.tau = vehicle.thruster_vmax, vehicle.thruster_deadband_v, vehicle.thruster_tau_s
        self._unit_t = self.t1 == 1.0 and self.t2 == 1.0
        self._lagged = self.tau > 0.0
        self._cache_dt = -1.0
        self._ea = self._eh = self._hh = self._h6 = 0.0
        self.reset()

    def _as(self, value: Any) -> Any:
        if self.n is None:
            return float(value)
        arr = np.broadcast_to(np.asarray(value, dtype=float), (self.n,)).copy()
        return arr

    def zeros(self) -> Any:
        return 0.0 if self.n is None else np.zeros(self.n)

    def reset(self, z: float = 0.0, w: float = 0.0) -> None:
        """Still water, thrusters off, vehicle at depth ``z`` (default: floating at the surface)."""
        if z < 0.0:
            raise ValueError(f"initial depth must be ≥ 0 (positive down), got {z!r}")
        zero = self.zeros()
        self.z, self.w = zero + z, zero + w
        self.f1, self.f2 = zero + 0.0, zero + 0.0
        self.heave = zero + 0.0  # T1 f1 + T2 f2
        self.j, self.f_ext, self.current, self.buoyancy_delta = 1.0, 0.0, 0.0, 0.0

    def _thrust_target(self, v: Any) -> Any:
        """Steady force of one thruster at command ``v``: K dz(sat(v)) = K (sat(v) − clip(v, ±v_db))."""
        vmax, db = self.vmax, self.db
        if self.ops is SCALAR:
            if v > db:
                return self.k * ((v if v < vmax else vmax) - db)
            if v < -db:
                return self.k * ((v if v > -vmax else -vmax) + db)
            return 0.0
        mn, mx = self.ops.minimum, self.ops.maximum
        return self.k * (mn(mx(v, -vmax), vmax) - mn(mx(v, -db), db))

    def step(self, v1: Any, v2: Any, dt: float) -> None:
        """Advance ``dt`` seconds with the thruster commands ``v1``, ``v2`` (volts) held."""
        if dt != self._cache_dt:
            if not dt > 0.0:
                raise ValueError(f"dt must be > 0, got {dt!r}")
            self._cache_dt = dt
            self._ea = math.exp(-dt / self.tau) if self.tau > 0.0 else 0.0
            self._eh = math.exp(-0.5 * dt / self.tau) if self.tau > 0.0 else 0.0
            self._hh, self._h6 = 0.5 * dt, dt / 6.0
        ea, eh = self._ea, self._eh
        scalar = self.n is None
        g1 = self._thrust_target(v1)
        g2 = g1 if scalar and v2 == v1 else self._thrust_target(v2)
        # Exact first-order lag: f(s) = g + (f0 − g) e^{−s/τ}, at s = 0, h/2, h; the heave force
        # τ_z = T1 f1 + T2 f2 follows the same law (both thrusters share τ_t).
        tau_g = g1 + g2 if self._unit_t else self.t1 * g1 + self.t2 * g2
        tau_0 = self.heave if self._lagged else tau_g  # τ_t = 0: the force follows at once
        d_tau = tau_0 - tau_g
        tau_h = tau_g + d_tau * eh
        tau_1 = tau_g + d_tau * ea
        self.f1 = g1 + (self.f1 - g1) * ea
        self.f2 = g2 + (self.f2 - g2) * ea
        self.heave = tau_1

        # Accelerations: k(w, τ) = (τ + f_ext − J (B − W) − D_z w_r − D_q w_r |w_r|) / M_z, w_r = w − J w_c.
        j, inv_m, dl, dq = self.j, self.inv_m, self.dl_m, self.dq_m
        wc = j * self.current
        c = self.neg_buoy_m if j == 1.0 else j * self.neg_buoy_m
        other = self.f_ext - j * self.buoyancy_delta  # scenario-level: the same for every run
        if other:
            c = c + other * inv_m
        c0 = c + tau_0 * inv_m
        ch = c + tau_h * inv_m
        c1 = c + tau_1 * inv_m
        z0, w0 = self.z, self.w
        h = dt
        hh = self._hh
        wr = w0 - wc if wc else w0
        k1 = c0 - (dl + dq * abs(wr)) * wr
        w2 = w0 + hh * k1
        wr = w2 - wc if wc else w2
        k2 = ch - (dl + dq * abs(wr)) * wr
        w3 = w0 + hh * k2
        wr = w3 - wc if wc else w3
        k3 = ch - (dl + dq * abs(wr)) * wr
        w4 = w0 + h * k3
        wr = w4 - wc if wc else w4
        k4 = c1 - (dl + dq * abs(wr)) * wr
        h6 = self._h6
        w = w0 + h6 * (k1 + 2.0 * (k2 + k3) + k4)
        z = z0 + (h6 * j if j != 1.0 else h6) * (w0 + 2.0 * (w2 + w3) + w4)
        if scalar and z >= 0.0:  # the usual case, without a call
            self.z, self.w = z, w
        else:
            self._surface(z, w)

    def _surface(self, z: Any, w: Any) -> None:
        """The vehicle cannot leave the water: z ≥ 0, and at the surface no upward speed."""
        ops = self.ops
        if ops is SCALAR:
            if z < 0.0:
                z = 0.0
                if w < 0.0:
                    w = 0.0
        else:
            above = z < 0.0
            z = ops.maximum(z, 0.0)
            w = ops.where(above & (w < 0.0), 0.0, w)
        self.z, self.w = z, w

    def displace(self, dz: Any) -> None:
        """Move the vehicle by ``dz`` metres at once (an impact that pushes it), speed kept."""
        self.z = self.z + dz
        self._surface(self.z, self.w)

    @property
    def thrust(self) -> Any:
        """Total heave force of the thrusters τ_z = T1 f1 + T2 f2, N (positive down)."""
        return self.heave

    @property
    def depth_rate(self) -> Any:
        """ż = J w, m/s."""
        return self.j * self.w
