"""The loop of the illustrative example of section III.A, from the same block builder as the ROV.

    plant       ẋ = −x + u                      (eq. 1, θ = 0: a disturbance does not enter L)
    predictor   x̂̇ = −x̂ + θ̂ + u                (eq. 2)
    adaptation  θ̂̇ = −Γ (x̂ − x)                 (eq. 3, integral law: ERRATA 1)
    control     u = −C(s) θ̂ + u_PID             (eq. 4, r = 0), C(s) = ω_c/(s + ω_c)

Broken at the plant input this is eq. (5), and eq. (6) without the PID. The gains are the core's
:class:`autopilot.core.linear_example.LinearExampleGains`, the same object its time-domain
simulation runs on.
"""

from __future__ import annotations

import control as ct
import numpy as np

from autopilot.core.linear_example import LinearExampleGains
from autopilot.stability.blocks import LoopStructure, broken_loop


def example_structure(gains: LinearExampleGains) -> LoopStructure:
    """The blocks of Fig. 2; the PID is present when any of its gains is nonzero (extended)."""
    one = np.array([1.0])
    minus_one = np.array([[-1.0]])
    wc = gains.omega_c
    return LoopStructure(
        plant_a=minus_one,
        plant_b=one,
        predictor_a=minus_one,
        predictor_b=one,
        adapt_p=one,
        gamma=gains.gamma,
        lowpass=((wc,), (1.0, wc)),
        k_m=np.zeros(1),
        kp=gains.kp,
        ki=gains.ki,
        kd=gains.kd,
        d_filter_wc=None,  # eq. (4) has a pure derivative; it acts on ẋ, an output of the plant
        l1=True,
        pid=gains.extended,
    )


def example_loop(gains: LinearExampleGains) -> ct.StateSpace:
    """L(s) of section III.B: G_extended of eq. (5), or G_nominal of eq. (6) without the PID."""
    return broken_loop(example_structure(gains))
