"""Telemetry conventions of this vehicle that the ground station decodes.

Standard messages carry what they carry in ArduSub (depth in LOCAL_POSITION_NED.z, −depth in
VFR_HUD.alt); what has no standard message is named here once.
"""

from __future__ import annotations

#: NAMED_VALUE_FLOAT names of the controller's internals, and the ControlOutputs field each carries.
NAMED_VALUES: tuple[tuple[str, str], ...] = (
    ("THETA_HAT", "theta_hat"),  # θ̂, N (per unit of ‖η‖∞)
    ("SIGMA_HAT", "sigma_hat"),  # σ̂, N
    ("U_A", "u_a"),  # L1 adaptive term, N
    ("U_M", "u_m"),  # state feedback −k_mᵀη, N
    ("U_PID", "u_pid"),  # PID extension, N
    ("FORCE", "force"),  # heave force the thrusters deliver, N
)

#: SERVO_OUTPUT_RAW of a thruster: PWM at zero volts, and the swing at ±THR_VMAX.
PWM_STOP = 1500
PWM_SWING = 400
