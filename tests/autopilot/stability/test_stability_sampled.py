"""The sampled LTI model is the controller that flies, and tends to the continuous loop as the rate grows."""

import numpy as np
import pytest

from autopilot.core.controller import ControlInputs, DepthController
from autopilot.stability.preview import margins_for_params
from autopilot.stability.sampled import sampled_controller
from autopilot.vocabulary.params import defaults


def lti_response(k, y):
    x = np.zeros(k.nstates)
    out = []
    for v in y:
        out.append(float(k.C[0] @ x + k.D[0, 0] * v))
        x = k.A @ x + k.B[:, 0] * v
    return np.array(out)


@pytest.mark.parametrize("ctl_type", [0, 1, 2])
@pytest.mark.parametrize("method, gamma", [(1, 1e4), (1, 1e6), (0, 200.0)], ids=["implicit", "implicit-1e6", "euler"])
@pytest.mark.parametrize("rate", [100, 40])
def test_depth_controller_matches_the_lti_model(ctl_type, method, gamma, rate):
    # A micrometre-sized random depth signal keeps the real controller in its linear range (no
    # saturation, projection inactive, θ̂‖η‖ second order); its commanded force must be the model's.
    p = defaults() | {"CTL_TYPE": ctl_type, "L1_ADAPT_METH": method, "L1_GAMMA": gamma, "LOOP_RATE_HZ": rate}
    y = 1e-6 * np.random.default_rng(3).standard_normal(600)
    y[0] = 0.0  # the first tick starts observer and predictor on the measurement: start at the trim
    ctl = DepthController(p)
    tau = np.array([ctl.step(ControlInputs(depth=float(v), ref=0.0)).force_cmd for v in y])
    model = lti_response(sampled_controller(p), y)
    assert np.max(np.abs(tau)) > 1e-6  # the signal did excite the loop
    np.testing.assert_allclose(tau, model, rtol=0, atol=1e-8 * np.max(np.abs(tau)))


@pytest.mark.parametrize("ctl_type", [1, 2])
def test_sampled_margins_tend_to_continuous_as_rate_grows(ctl_type):
    p = defaults() | {"CTL_TYPE": ctl_type}
    rates = [1e3, 1e4, 1e5]
    results = [margins_for_params(p | {"LOOP_RATE_HZ": r}) for r in rates]
    cont = results[0].continuous
    gm_err = [abs(r.discrete.gm_db - cont.gm_db) for r in results]
    pm_err = [abs(r.discrete.pm_deg - cont.pm_deg) for r in results]
    assert gm_err == sorted(gm_err, reverse=True) and pm_err == sorted(pm_err, reverse=True)
    assert gm_err[-1] < 0.3 and pm_err[-1] < 0.1
    np.testing.assert_allclose(results[-1].discrete.w_gc, cont.w_gc, rtol=1e-3)
    np.testing.assert_allclose(results[-1].discrete.w_pc, cont.w_pc, rtol=1e-3)


def test_pid_only_sampled_gain_margin_grows_without_bound_with_rate():
    # The continuous PID loop never reaches −180° (GM = inf); sampling delay is what creates a GM.
    p = defaults() | {"CTL_TYPE": 0}
    gms = [margins_for_params(p | {"LOOP_RATE_HZ": r}).discrete.gm_db for r in (100, 1e3, 1e4)]
    assert margins_for_params(p).continuous.gm_db == float("inf")
    assert gms == sorted(gms) and gms[-1] > 50.0
