"""The slow drift of θ̂, σ̂ in a long depth hold (docs/controller-discrete.md, "Drift of θ̂, σ̂ in a long hold").

In a still-water hold the regressor n = ‖η‖∞ is nearly constant, so only the total estimated force
θ̂n + σ̂ is identifiable; the sensor noise carried by the observer's ẑ into n (correlated with the
same tick's adaptation step) walks θ̂ up and σ̂ down along the direction (1, −n̄) that leaves the total
unchanged. What a user cares about: the drift comes from the sensor noise, the total force the
controller estimates does not move, and a controller that has drifted to its projection bound flies a
depth change like a fresh one.
"""

from __future__ import annotations

import numpy as np

from autopilot.core.controller import ControlInputs, DepthController
from autopilot.core.ops import ARRAY
from autopilot.core.trajectory import Trajectory
from sim import scenario
from sim.runner import make_world

HOLD = 0.5  # m


def _scenario(duration: float, change_to: float | None = None, sensor: str = "") -> scenario.Scenario:
    change = (f"[[trajectory.waypoint]]\ndepth_m = {change_to}\nrate_m_s = 0.5\nhold_s = 30.0\n"
              if change_to is not None else "")
    return scenario.parse(f"""
duration_s = {duration}
controller = "extended"
[trajectory]
start_depth_m = 0.0
[[trajectory.waypoint]]
depth_m = {HOLD}
rate_m_s = 0.5
hold_s = {duration}
{change}
{sensor}
""", "drift.toml")


def _fly(sc: scenario.Scenario, seeds: list[int], t_put: float | None = None,
         put_theta: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The scenario on a batch (one column per seed); at ``t_put`` θ̂ is set to ``put_theta`` and σ̂
    moved along −n̄ so that θ̂·n̄ + σ̂ is unchanged (n̄ = the hold depth): where the drift leads. The rest of
    the controller's state (observer, predictor, u_a, PID) depends on θ̂, σ̂ only through θ̂n + σ̂, so this
    is the state hours of drift would leave."""
    n = len(seeds)
    ctl = DepthController(sc.controller_params(), ops=ARRAY)
    ctl.reset(np.zeros(n))
    h = ctl.dt
    n_ticks = round(sc.duration_s / h)
    traj = Trajectory(sc.waypoints, sc.start_depth_m)
    world = make_world(sc, ops=ARRAY, n=n)
    world.reset(seeds)
    inp = ControlInputs(np.zeros(n), 0.0)
    rec = {k: np.empty((n_ticks, n)) for k in ("z", "force", "theta", "sigma", "total")}
    for k in range(n_ticks):
        t = k * h
        if t_put is not None and put_theta is not None and abs(t - t_put) < h / 2:
            d = np.where(np.isnan(put_theta), 0.0, put_theta - ctl.l1.theta)  # NaN: left as it is
            ctl.l1.theta, ctl.l1.sigma = ctl.l1.theta + d, ctl.l1.sigma - HOLD * d
        inp.depth = world.measure()
        inp.ref, inp.ref_rate = traj.sample(t)
        out = ctl.step(inp)
        rec["z"][k], rec["force"][k] = world.plant.z, out.force
        rec["theta"][k], rec["sigma"][k] = out.theta_hat, out.sigma_hat
        rec["total"][k] = out.theta_hat * np.maximum(abs(out.z_obs), abs(out.w_obs)) + out.sigma_hat
        world.step((out.volts1, out.volts2), h)
    rec["t"] = np.arange(n_ticks) * h
    return rec


def test_sensor_noise_drives_the_drift_and_the_estimated_force_stays_put():
    seeds = list(range(20, 28))
    noisy = _fly(_scenario(120.0), seeds)
    still = _fly(_scenario(60.0, sensor="[sensor]\nnoise_m = 0.0\nresolution_m = 0.0"), seeds[:1])
    hold = noisy["t"] >= 30.0
    t = noisy["t"][hold]
    slope_theta = np.polyfit(t, noisy["theta"][hold], 1)[0] * 3600.0  # per hour, one per seed
    slope_sigma = np.polyfit(t, noisy["sigma"][hold], 1)[0] * 3600.0
    # The shipped sensor (1.5 mm noise) walks θ̂ up by about 3 per hour in every run (2.4–3.9 over
    # these 90 s), and σ̂ down by n̄ = 0.5 times as much.
    assert np.all(slope_theta > 1.0), slope_theta
    np.testing.assert_allclose(slope_sigma.mean(), -HOLD * slope_theta.mean(), rtol=0.05)
    # Without noise the same hold leaves the estimates where they settled: the noise is the cause.
    s_hold = still["t"] >= 30.0
    still_slope = np.polyfit(still["t"][s_hold], still["theta"][s_hold, 0], 1)[0] * 3600.0
    assert abs(still_slope) < 0.05 * slope_theta.mean(), (still_slope, slope_theta.mean())
    # The total force θ̂‖η‖∞ + σ̂ (what the control law uses) is the same at the start and the end of
    # the hold, and the same as the noise-free run's (the buoyancy the vehicle really has).
    first, last = t < 60.0, t >= 90.0
    total = noisy["total"][hold]
    np.testing.assert_allclose(total[first].mean(axis=0), total[last].mean(axis=0), atol=0.01)
    np.testing.assert_allclose(total[last].mean(axis=0), still["total"][-1, 0], atol=0.01)


def test_a_controller_drifted_to_its_bound_flies_a_depth_change_like_a_fresh_one():
    # Column 0 fresh; 1: θ̂ at 19 (about 5 h of drift at 0.5 m); 2: θ̂ on its bound L1_THETA_MAX = 20.
    # All columns see the same sensor noise, so any difference is the estimates' doing.
    sc = _scenario(80.0, change_to=1.0)
    rec = _fly(sc, [7, 7, 7], t_put=30.0, put_theta=np.array([np.nan, 19.0, 20.0]))
    after = rec["t"] >= 30.0
    z, force = rec["z"][after], rec["force"][after]
    assert np.abs(z[:, 1:] - z[:, :1]).max() < 0.001  # m: under a millimetre through the 0.5 → 1.0 m step
    assert np.abs(force[:, 1:] - force[:, :1]).max() < 0.3  # N, against a peak of about 9 N
    overshoot = z.max(axis=0) - 1.0
    np.testing.assert_allclose(overshoot[1:], overshoot[0], atol=0.0005)
    # The projection keeps θ̂ inside its bound, and the step does not undo the drift.
    assert rec["theta"][after].max() <= 20.0
    assert rec["theta"][-1, 1:].min() > 15.0
