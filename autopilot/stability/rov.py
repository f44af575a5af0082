"""The ROV depth loop linearized at hover, in continuous time (section III method on eq. 10–13).

Hover linearization (docs/controller-discrete.md, last paragraph): the plant is the nominal model
M ż̈ + D ż = τ (the buoyancy W − B is a constant balanced by σ̂ and drops out of the perturbation
dynamics), θ̂ is frozen at 0 so η_l = σ̂, there is no saturation and no projection, J = 1 (level),
and the loop is broken at τ. The state η = (z, ż) is taken as measured: the alpha-beta observer
has no continuous-time counterpart independent of the loop rate, so it appears only in the
sampled model (:mod:`autopilot.stability.sampled`), which tends to this one as the rate grows.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import control as ct
import numpy as np

from autopilot.core.l1 import L1Design
from autopilot.stability.blocks import LoopStructure, broken_loop
from autopilot.vocabulary.modes import ControllerType


def rov_structure(params: Mapping[str, float]) -> LoopStructure:
    """The blocks of the ROV loop for a parameter set (Remark 1: nominal MDL_MZ, MDL_DZ).

    Coefficients come from :class:`autopilot.core.l1.L1Design`, the object the flying controller
    uses, so the analysis cannot drift from the code.
    """
    design = L1Design.from_params(params)
    kind = int(params["CTL_TYPE"])
    # A = A_m + b k_mᵀ = [[0, 1], [0, −D/M]]: the nominal plant of eq. (10).
    plant_a = design.a_m + np.outer(design.b, np.asarray(design.k_m))
    wc = design.omega_c
    return LoopStructure(
        plant_a=plant_a,
        plant_b=design.b,
        predictor_a=design.a_m,
        predictor_b=design.b,
        adapt_p=design.p,
        gamma=design.gamma,
        lowpass=((wc,), (1.0, wc)),
        k_m=np.asarray(design.k_m, dtype=float),
        kp=params["PID_KP"],
        ki=params["PID_KI"],
        kd=params["PID_KD"],
        d_filter_wc=2.0 * math.pi * params["PID_D_FC"],
        l1=kind != ControllerType.PID,
        pid=kind != ControllerType.L1,
    )


def rov_loop_continuous(params: Mapping[str, float]) -> ct.StateSpace:
    """L(s) of the ROV depth loop at hover, broken at the thrust τ."""
    return broken_loop(rov_structure(params))
