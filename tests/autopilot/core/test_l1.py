"""Behaviour of the L1 adaptive part that a control engineer would check."""

import math

import numpy as np
import pytest

from autopilot.core.l1 import EULER, IMPLICIT, L1Adaptive, L1Design, euler_stability_number, projection
from autopilot.core.ops import ARRAY
from autopilot.vocabulary.params import defaults, euler_gamma_limit


def design(**over):
    p = defaults()
    p.update(over)
    return L1Design.from_params(p), 1.0 / p["LOOP_RATE_HZ"]


def plant_step(z, w, force, m, d, dt):
    """Reference plant M ẇ + D w = force, solved in closed form over the sample (force held)."""
    a = d / m
    decay = math.exp(-a * dt)
    w_inf = force / d
    z_new = z + w_inf * dt + (w - w_inf) * (1.0 - decay) / a
    return z_new, w_inf + (w - w_inf) * decay


def test_desired_dynamics_and_k_g():
    des, _ = design(L1_WN=0.5, L1_ZETA=0.8)
    eig = np.linalg.eigvals(des.a_m)
    assert np.all(eig.real < 0)
    assert np.allclose(sorted(abs(eig)), [0.5, 0.5])
    # k_g makes the DC gain from r to z unity: −c A_m⁻¹ b k_g = 1.
    assert -np.array([1.0, 0.0]) @ np.linalg.solve(des.a_m, des.b) * des.k_g == pytest.approx(1.0)
    p = des.p_matrix
    assert np.allclose(des.a_m.T @ p + p @ des.a_m, -np.eye(2))


def test_predictor_tracks_plant_when_estimates_are_the_truth():
    # Plant = nominal model with a constant σ, loop closed by u_a + u_m plus an excitation; start the
    # estimator at σ̂ = σ: the sampled predictor reproduces the plant exactly.
    des, dt = design(L1_GAMMA=1e4)
    sigma = -1.2
    l1 = L1Adaptive(des, dt)
    z = w = 0.0
    l1.start(z, w)
    l1.sigma = sigma
    worst = 0.0
    for k in range(2000):
        u_a = l1.update(z, w, 0.3)
        v = u_a + 0.5 * math.sin(0.01 * k)  # excitation through the u_PID channel
        u_m = l1.u_m(z, w)
        l1.applied(v)
        worst = max(worst, abs(l1.z_hat - z), abs(l1.w_hat - w))
        z, w = plant_step(z, w, v + u_m + sigma, des.mass, des.damping, dt)
    assert worst < 1e-9
    assert l1.sigma == pytest.approx(sigma, abs=1e-9)


def run_disturbed(method, gamma, sigma=2.5, seconds=60.0):
    # Own desired dynamics (not the shipped preset): this is about the adaptation, not the tuning.
    des, dt = design(L1_GAMMA=gamma, L1_ADAPT_METH=method, L1_THETA_MAX=0.0, L1_SIGMA_MAX=1e4, L1_WN=0.5)
    l1 = L1Adaptive(des, dt)
    z = w = 0.0
    for _ in range(int(seconds / dt)):
        u_a = l1.update(z, w, 0.0)
        u_m = l1.u_m(z, w)
        l1.applied(u_a)
        z, w = plant_step(z, w, u_a + u_m + sigma, des.mass, des.damping, dt)
        if not abs(z) < 1e3:
            break
    return l1, z


def test_sigma_converges_to_constant_disturbance():
    l1, z = run_disturbed(IMPLICIT, 1e4)
    assert l1.sigma == pytest.approx(2.5, rel=1e-3)
    assert abs(z) < 1e-3  # and the control law cancels it: the depth returns to the reference


def test_explicit_law_diverges_beyond_its_limit_where_implicit_does_not():
    p = defaults()
    gamma = 3.0 * euler_gamma_limit({**p, "DEPTH_MAX": 0.0, "L1_WN": 0.5})
    _, z_euler = run_disturbed(EULER, gamma)
    l1, z_implicit = run_disturbed(IMPLICIT, gamma)
    assert not abs(z_euler) < 1.0
    assert abs(z_implicit) < 1e-3 and l1.sigma == pytest.approx(2.5, rel=1e-3)


def test_large_gamma_does_not_diverge_at_default_rate():
    des, dt = design(L1_GAMMA=1e5)
    assert des.method == IMPLICIT
    l1 = L1Adaptive(des, dt)
    z = w = 0.0
    rng = np.random.default_rng(0)
    for _ in range(5000):
        y = z + rng.normal(0, 0.002)
        u_a = l1.update(y, w, 0.5)
        u_m = l1.u_m(y, w)
        l1.applied(u_a)
        z, w = plant_step(z, w, u_a + u_m - 1.2, des.mass, des.damping, dt)
    assert math.isfinite(l1.sigma) and abs(l1.sigma) < des.sigma_max
    assert z == pytest.approx(0.5, abs=0.02)


def test_euler_limit_is_where_the_explicit_law_goes_unstable():
    p = defaults()
    limit = euler_gamma_limit(p)
    dt = 1.0 / p["LOOP_RATE_HZ"]
    below = L1Design.from_params({**p, "L1_GAMMA": 0.9 * limit})
    above = L1Design.from_params({**p, "L1_GAMMA": 1.1 * limit})
    assert euler_stability_number(below, dt, p["DEPTH_MAX"]) < 1.0
    assert euler_stability_number(above, dt, p["DEPTH_MAX"]) > 1.0
    # The paper's Γ = 10⁴ is beyond the explicit law at 100 Hz; this is why IMPLICIT is the default.
    assert limit < 1e4


def test_estimates_never_leave_projection_bounds_under_adversarial_input():
    des, dt = design(L1_GAMMA=1e6, L1_THETA_MAX=3.0, L1_SIGMA_MAX=2.0)
    l1 = L1Adaptive(des, dt)
    rng = np.random.default_rng(42)
    for _ in range(5000):
        z, w, r = rng.uniform(-50, 50, 3)
        l1.update(z, w, r)
        l1.applied(rng.uniform(-1e3, 1e3))
        assert abs(l1.theta) <= 3.0 and abs(l1.sigma) <= 2.0


def test_projection_never_pushes_outward_at_the_bound():
    assert projection(2.0, 1.0, 2.0, 0.1) <= 0.0 + 1e-12  # at the bound an outward update is cancelled
    assert projection(2.0, -1.0, 2.0, 0.1) == -1.0  # inward updates pass
    assert projection(0.0, 5.0, 2.0, 0.1) == 5.0  # inside: untouched
    a = projection(np.array([2.0, 2.0, 0.0]), np.array([1.0, -1.0, 5.0]), 2.0, 0.1, ARRAY)
    assert np.allclose(a, [0.0, -1.0, 5.0])


def test_low_pass_filter_has_unit_dc_gain_and_minus_3db_at_wc():
    wc = 2.0
    des, dt = design(L1_WC=wc, L1_GAMMA=1.0)
    a = des.discretize(dt).a_filter
    # Discrete C(z) = (1 − a) z / (z − a) (output includes this tick's input).
    def gain(omega):
        zz = np.exp(1j * omega * dt)
        return abs((1 - a) * zz / (zz - a))
    assert gain(0.0) == pytest.approx(1.0)
    assert 20 * math.log10(gain(wc)) == pytest.approx(-3.01, abs=0.05)
