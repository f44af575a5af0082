"""The extended-L1 depth controller: observer → L1 adaptive + PID → thruster allocation.

``DepthController.step(inputs, dt) -> outputs`` is the whole control law of one tick on plain
values (floats, or numpy arrays of a batch of vehicles). It knows nothing of time, sockets,
threads or MAVLink; the autopilot loop, the simulator and log replay all call this same code.

τ = u_a + u_m + u_PID (eq. 13; CTL_TYPE selects the terms), u = K⁻¹ T⁺ J⁻¹ τ.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from autopilot.core.allocation import Allocation
from autopilot.core.l1 import L1Adaptive, L1Design
from autopilot.core.observer import AlphaBetaObserver
from autopilot.core.ops import SCALAR, Ops
from autopilot.core.pid import Pid
from autopilot.vocabulary.modes import ControllerType
from autopilot.vocabulary.params import defaults

_PID, _L1 = int(ControllerType.PID), int(ControllerType.L1)


@dataclass(slots=True)
class ControlInputs:
    """What the controller is given each tick (all that replay needs to reproduce a tick)."""

    depth: Any  # measured depth, m, positive down; NaN when the sensor gave no valid reading
    ref: Any  # reference depth r, m
    ref_rate: Any = 0.0  # ṙ, m/s
    roll: Any = 0.0  # rad
    pitch: Any = 0.0  # rad
    active: bool = True  # False while disarmed: thrusters at zero, estimators keep tracking


@dataclass(slots=True)
class ControlOutputs:
    """What the controller produced this tick, with its internals for telemetry and logs."""

    volts1: Any
    volts2: Any
    force_cmd: Any  # τ asked for, N (earth frame, positive down)
    force: Any  # τ the thrusters can deliver after voltage saturation, N
    saturated: Any  # −1 / 0 / +1: direction in which the thrusters saturate
    u_a: Any
    u_m: Any
    u_pid: Any
    theta_hat: Any
    sigma_hat: Any
    z_hat: Any  # predictor state
    w_hat: Any
    z_obs: Any  # observer output
    w_obs: Any
    # The rest of the state carried to the next tick (see DepthController.restore).
    pid_integral: Any = 0.0  # ∫e, m·s
    pid_d_filt: Any = 0.0  # filtered ė, m/s
    xfer_bump: Any = 0.0  # bumpless-transfer term still to fade out, N


class DepthController:
    """Extended L1 depth controller (L1 adaptive + PID), switchable between PID, L1 and extended.

    Parameter changes (:meth:`set_params`) and controller-type switches take effect on the next tick
    without a bump: the difference in commanded force is carried by a transfer term that decays with
    CTL_XFER_TC. The predictor is always fed what really reached the plant, so the estimates stay
    valid in every controller type and under saturation.
    """

    def __init__(self, params: Mapping[str, float] | None = None, ops: Ops = SCALAR) -> None:
        self.ops = ops
        self.params: dict[str, float] = dict(defaults())
        if params:
            self.params.update(params)
        self._dt = 1.0 / self.params["LOOP_RATE_HZ"]
        p = self.params
        self.l1 = L1Adaptive(L1Design.from_params(p), self._dt, ops)
        self.pid = Pid(p["PID_KP"], p["PID_KI"], p["PID_KD"], p["PID_IMAX"], p["PID_D_FC"], self._dt, ops)
        self.observer = AlphaBetaObserver(p["OBS_ALPHA"], p["OBS_BETA"], ops)
        self.alloc = Allocation.from_params(p)
        self.ctl_type = int(p["CTL_TYPE"])
        self._bump: Any = 0.0
        self._last_force: Any = 0.0
        self._retuned = False
        self._a_xfer = math.exp(-self._dt / p["CTL_XFER_TC"])

    # --- configuration -----------------------------------------------------------------------
    def set_params(self, params: Mapping[str, float]) -> None:
        """Adopt new parameter values (already validated); state is kept, the change is bumpless."""
        self.params.update(params)
        self._rebuild(self._dt)

    def _rebuild(self, dt: float) -> None:
        p = self.params
        self._dt = dt
        self.l1.retune(L1Design.from_params(p), dt)
        self.pid.retune(p["PID_KP"], p["PID_KI"], p["PID_KD"], p["PID_IMAX"], p["PID_D_FC"], dt)
        self.observer.alpha, self.observer.beta = p["OBS_ALPHA"], p["OBS_BETA"]
        self.alloc = Allocation.from_params(p)
        self._a_xfer = math.exp(-dt / p["CTL_XFER_TC"])
        self.ctl_type = int(p["CTL_TYPE"])
        self._retuned = True

    def reset(self, zero: Any = 0.0) -> None:
        """Back to the initial state: estimates, integrator and filters at zero (as in the paper)."""
        self.l1.reset(zero)
        self.pid.reset(zero)
        self.observer.reset(zero)
        self._bump = zero
        self._last_force = zero
        self._retuned = False

    # --- the control law ----------------------------------------------------------------------
    def step(self, inp: ControlInputs, dt: float | None = None) -> ControlOutputs:
        """One control tick (docs/controller-discrete.md, steps 1–8)."""
        if dt is not None and dt != self._dt:
            self._rebuild(dt)
        ops, h = self.ops, self._dt
        z, w = self.observer.update(inp.depth, h)
        r, r_dot = inp.ref, inp.ref_rate

        u_a = self.l1.update(z, w, r)
        u_m = self.l1.u_m(z, w)
        e = z - r
        u_pid = self.pid.output(e, w - r_dot)

        kind = self.ctl_type
        raw = (u_a + u_m if kind != _PID else 0.0) + (u_pid if kind != _L1 else 0.0)
        if self._retuned:
            # Bumpless transfer: whatever the new law asks beyond the last command fades out.
            self._bump = self._bump + (self._last_force - (raw + self._bump))
            self._retuned = False
        force_cmd = raw + self._bump
        self._bump = self._bump * self._a_xfer

        if not inp.active:
            force_cmd = force_cmd * 0.0
        v1, v2, force, sat = self.alloc.volts(force_cmd, inp.roll, inp.pitch, ops)
        if kind != _L1 and inp.active:
            self.pid.integrate(e, sat)
        elif kind == _L1:
            # The PID is off: drop its memory so switching it on later starts clean.
            self.pid.integral = self.pid.integral * 0.0
        if not inp.active:
            # Disarmed: no PID memory, no transfer residue; the estimator keeps learning the plant.
            self.pid.integral = self.pid.integral * 0.0
            self._bump = self._bump * 0.0
        self.l1.applied(force - u_m)
        self._last_force = force_cmd
        return ControlOutputs(v1, v2, force_cmd, force, sat, u_a, u_m, u_pid, self.l1.theta,
                              self.l1.sigma, self.l1.z_hat, self.l1.w_hat, z, w,
                              self.pid.integral, self.pid.d_filt, self._bump)

    def restore(self, state: Any, dt: float | None = None) -> None:
        """Resume just after a tick whose :class:`ControlOutputs` (or log record, by attribute) is ``state``.

        Everything the next :meth:`step` reads is in a tick's outputs: the observer (z_obs, w_obs),
        the predictor and estimates, u_a, what reached the plant (force − u_m), the PID's integral and
        derivative filter, the transfer term and the last command. So a logged tick can be re-run
        alone, or a batch of logged ticks at once on arrays (``ops=ARRAY``, one element per tick):
        that is how replay checks an hour of log (autopilot/replay.py). ``dt`` is the step h of that
        tick (the coefficients are rebuilt for it without a transfer). The estimators count as
        started: give a state only from a tick at which the observer had a valid reading.
        """
        if dt is not None and dt != self._dt:
            self._rebuild(dt)
        s = state
        self.observer.resume(s.z_obs, s.w_obs)
        self.l1.resume(s.z_hat, s.w_hat, s.theta_hat, s.sigma_hat, s.u_a, s.force - s.u_m,
                       self.ops.maximum(abs(s.z_obs), abs(s.w_obs)))
        self.pid.integral, self.pid.d_filt = s.pid_integral, s.pid_d_filt
        self._bump, self._last_force, self._retuned = s.xfer_bump, s.force_cmd, False

    @property
    def dt(self) -> float:
        return self._dt

    @property
    def started(self) -> bool:
        """The estimators have started (a valid depth was seen): from here on :meth:`restore` can stand
        for the state between two ticks."""
        return bool(self.observer.started and self.l1.started)
