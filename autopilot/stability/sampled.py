"""The sampled ROV loop at LOOP_RATE_HZ: the algorithm of docs/controller-discrete.md as an LTI model.

The controller is linear once the hover linearization is made (θ̂ frozen at 0 so η_l = σ̂ and
G = hΓ, no saturation, no projection, J = 1, no controller-type switch in progress). Rather than
deriving its matrices by hand, :func:`sampled_controller` runs one tick of the documented
algorithm on *linear forms*: every quantity is a row vector of coefficients over
[previous state; y_k], so the arithmetic of steps 1–8 (sums and products by constants) directly
produces the rows of [A B] for the new state and [C D] for τ_k. The coefficients (Ad, Bd, p, pᵀBd,
e^{−ω_c h}, e^{−2π f_d h}) are taken from the controller core's own objects.

The plant is the nominal eq. (10) behind a zero-order hold, sampled at the same ticks; τ_k is
held from tick k to k+1 with no extra computation delay (the loop applies τ_k right after
reading y_k).
"""

from __future__ import annotations

from collections.abc import Mapping

import control as ct
import numpy as np

from autopilot.core.l1 import IMPLICIT, L1Design
from autopilot.core.pid import Pid
from autopilot.vocabulary.modes import ControllerType


def controller_states(params: Mapping[str, float]) -> list[str]:
    """Names of the controller's state, in order, for the terms CTL_TYPE selects."""
    kind = int(params["CTL_TYPE"])
    names = ["z_obs", "w_obs"]
    if kind != ControllerType.PID:
        names += ["z_hat", "w_hat", "sigma_hat", "u_a", "v_prev"]
    if kind != ControllerType.L1:
        names += ["d_filt"]
        if params["PID_KI"] > 0.0:
            # With Ki = 0 the integrator cannot reach the loop; keeping it would add a fake pole at z = 1.
            names += ["integral"]
    return names


def sampled_controller(params: Mapping[str, float]) -> ct.StateSpace:
    """Discrete state space y_k → τ_k of one tick of the sampled algorithm (steps 1–8), dt = h.

    The state after tick k is x_k = (observer ẑ, ŵ; predictor η̂; σ̂; u_a; v_k; derivative filter;
    integrator I_{k+1}); x_k = A x_{k−1} + B y_k and τ_k = C x_{k−1} + D y_k.
    """
    h = 1.0 / params["LOOP_RATE_HZ"]
    kind = int(params["CTL_TYPE"])
    names = controller_states(params)
    nx = len(names)
    idx = {name: i for i, name in enumerate(names)}
    eye = np.eye(nx + 1)
    prev = {name: eye[i] for name, i in idx.items()}  # the previous state, as linear forms
    y = eye[nx]  # the measurement y_k
    new: dict[str, np.ndarray] = {}

    # 1. Alpha-beta observer (section IV.A).
    alpha, beta = params["OBS_ALPHA"], params["OBS_BETA"]
    z_pred = prev["z_obs"] + h * prev["w_obs"]
    rho = y - z_pred
    z = z_pred + alpha * rho
    w = prev["w_obs"] + (beta / h) * rho
    new["z_obs"], new["w_obs"] = z, w
    tau = np.zeros(nx + 1)

    if kind != ControllerType.PID:
        design = L1Design.from_params(params)
        disc = design.discretize(h)
        ad = np.array(disc.ad).reshape(2, 2)
        bd = np.array(disc.bd)
        p = np.array(disc.p)
        eta = np.vstack([z, w])
        # 3. Predictor free propagation with last tick's input.
        q = ad @ np.vstack([prev["z_hat"], prev["w_hat"]]) + np.outer(bd, prev["v_prev"])
        # 4. Adaptation of η_l = σ̂ (θ̂ frozen, n = 0 so G = hΓ and Δσ = Δ).
        g = h * design.gamma
        sigma0 = prev["sigma_hat"]
        if design.method == IMPLICIT:
            sigma = (sigma0 - g * (p @ (q - eta))) / (1.0 + g * disc.pbd)
            used = sigma
        else:
            sigma = sigma0 - g * (p @ (q + np.outer(bd, sigma0) - eta))
            used = sigma0
        eta_hat = q + np.outer(bd, used)
        new["z_hat"], new["w_hat"], new["sigma_hat"] = eta_hat[0], eta_hat[1], sigma
        # 5. u_a = −C(s) η_l (r = 0), discretized with a = e^{−ω_c h}.
        a = disc.a_filter
        u_a = a * prev["u_a"] + (1.0 - a) * (-sigma)
        new["u_a"] = u_a
        # 6. u_m = −k_mᵀ η.
        k1, k2 = design.k_m
        u_m = -(k1 * z + k2 * w)
        tau = tau + u_a + u_m

    if kind != ControllerType.L1:
        # 7. PID on e = ẑ, ė = ŵ (r = ṙ = 0); the derivative pole as the core's Pid computes it.
        a_d = Pid(params["PID_KP"], params["PID_KI"], params["PID_KD"], params["PID_IMAX"],
                  params["PID_D_FC"], h).a_d
        d = a_d * prev["d_filt"] + (1.0 - a_d) * w
        u_pid = -params["PID_KP"] * z - params["PID_KD"] * d
        new["d_filt"] = d
        if "integral" in prev:
            u_pid = u_pid - params["PID_KI"] * prev["integral"]
            new["integral"] = prev["integral"] + h * z
        tau = tau + u_pid

    if kind != ControllerType.PID:
        # 8. The predictor's input: what reached the plant beyond the state feedback.
        new["v_prev"] = tau - u_m

    ab = np.vstack([new[name] for name in names])
    return ct.ss(ab[:, :nx], ab[:, nx:], tau[None, :nx], tau[None, nx:], h,
                 inputs=["y"], outputs=["tau"], states=names, name="controller")


def zoh_plant(params: Mapping[str, float]) -> ct.StateSpace:
    """Nominal plant M z̈ + D ż = τ (eq. 10 at hover) behind a zero-order hold, output y = z."""
    m, d = params["MDL_MZ"], params["MDL_DZ"]
    plant = ct.ss([[0.0, 1.0], [0.0, -d / m]], [[0.0], [1.0 / m]], [[1.0, 0.0]], [[0.0]])
    h = 1.0 / params["LOOP_RATE_HZ"]
    return ct.ss(ct.sample_system(plant, h, "zoh"), inputs=["tau_in"], outputs=["y"], name="plant")


def rov_loop_discrete(params: Mapping[str, float]) -> ct.StateSpace:
    """L(z) = −K(z) P(z): the sampled loop broken at the thrust τ (same convention as the continuous one)."""
    # A plain series connection plant → controller; ct.series is much cheaper than interconnect here.
    return ct.ss(-1.0 * ct.series(zoh_plant(params), sampled_controller(params)), name="L")
