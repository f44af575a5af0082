"""The composite depth controller: PID, observer, allocation, bumpless switching, purity."""

import ast
import math
import pathlib

import numpy as np
import pytest

from autopilot.core.allocation import Allocation
from autopilot.core.controller import ControlInputs, DepthController
from autopilot.core.linear_example import LinearExampleGains, simulate
from autopilot.core.observer import AlphaBetaObserver
from autopilot.core.ops import ARRAY
from autopilot.core.pid import Pid
from autopilot.core.trajectory import Trajectory
from autopilot.vocabulary.mission import Waypoint


def fly(ctl: DepthController, seconds: float, ref=0.5, buoyancy=-1.2, mass=4.0, damp=3.0, quad=10.0):
    z = w = 0.0
    dt = ctl.dt
    out = None
    for _ in range(int(seconds / dt)):
        out = ctl.step(ControlInputs(z, ref, 0.0))
        for _ in range(5):
            h = dt / 5
            w += h * (out.force + buoyancy - damp * w - quad * w * abs(w)) / mass
            z += h * w
    return z, out


@pytest.mark.parametrize("kind", [0, 1, 2])
def test_every_controller_type_holds_depth_against_buoyancy(kind):
    z, out = fly(DepthController({"CTL_TYPE": kind}), 90.0)
    assert z == pytest.approx(0.5, abs=0.01)
    assert out.force == pytest.approx(1.2, abs=0.1)  # holding thrust = net buoyancy


def test_switching_controller_type_is_bumpless():
    ctl = DepthController({"CTL_TYPE": 1})
    z, out = fly(ctl, 60.0)
    before = out.force_cmd
    for kind in (2, 0, 1):
        ctl.set_params({"CTL_TYPE": kind})
        after = ctl.step(ControlInputs(z, 0.5, 0.0)).force_cmd
        assert after == pytest.approx(before, abs=0.02)
        before = after


def test_gain_change_is_bumpless():
    ctl = DepthController({"CTL_TYPE": 2})
    z, out = fly(ctl, 60.0)
    ctl.set_params({"PID_KP": 80.0, "PID_KD": 40.0})
    after = ctl.step(ControlInputs(z + 0.05, 0.5, 0.0))  # a 5 cm error would kick Kp by 4 N without transfer
    assert after.force_cmd == pytest.approx(out.force_cmd, abs=0.2)


def test_anti_windup_stops_integrator_growth_in_saturation():
    pid = Pid(kp=1.0, ki=1.0, kd=0.0, imax=100.0, d_cutoff_hz=5.0, dt=0.01)
    for _ in range(100):
        pid.output(-1.0, 0.0)
        pid.integrate(-1.0, saturation=1.0)  # error asks for more downward force; already saturated high
    assert pid.integral == 0.0
    pid.integrate(-1.0, saturation=0.0)
    assert pid.integral == pytest.approx(-0.01)
    pid.integrate(1.0, saturation=1.0)  # unwinding out of saturation is allowed
    assert pid.integral == pytest.approx(0.0)


def test_controller_saturated_for_long_does_not_wind_up():
    ctl = DepthController({"CTL_TYPE": 0, "THR_VMAX": 0.5, "PID_IMAX": 50.0})
    for _ in range(3000):
        out = ctl.step(ControlInputs(0.0, 3.0, 0.0))  # 3 m away, thrusters far too weak
    assert out.saturated == 1.0
    assert abs(ctl.pid.integral) < 1e-9


def test_integral_force_respects_limit():
    pid = Pid(kp=0.0, ki=2.0, kd=0.0, imax=1.5, d_cutoff_hz=5.0, dt=0.01)
    for _ in range(10000):
        pid.integrate(5.0, 0.0)
    assert abs(pid.ki * pid.integral) == pytest.approx(1.5)


def test_observer_follows_a_ramp_with_bounded_lag():
    obs = AlphaBetaObserver(alpha=0.2, beta=0.02)
    dt, rate = 0.01, 0.02
    rng = np.random.default_rng(1)
    errs, rates = [], []
    for k in range(6000):
        z = rate * k * dt
        ze, we = obs.update(z + rng.normal(0, 0.001), dt)
        if k > 1000:
            errs.append(ze - z)
            rates.append(we)
    assert abs(np.mean(errs)) < 1e-3  # no steady lag on a ramp
    assert np.max(np.abs(errs)) < 5e-3
    assert np.mean(rates) == pytest.approx(rate, rel=0.05)


def test_observer_coasts_through_missing_readings():
    obs = AlphaBetaObserver(0.2, 0.02)
    for k in range(2000):
        obs.update(0.01 * k * 0.01, 0.01)
    z_before = obs.z
    z, _ = obs.update(float("nan"), 0.01)
    assert math.isfinite(z) and z == pytest.approx(z_before + 0.01 * 0.01, abs=2e-4)


def test_allocation_inverts_t_k():
    alloc = Allocation(k=0.5, t1=0.9, t2=0.7, vmax=12.0)
    for tau in (-3.0, -0.2, 0.0, 1.2, 4.0):
        v1, v2, achieved, sat = alloc.volts(tau)
        assert alloc.force_of(v1, v2) == pytest.approx(tau)
        assert achieved == pytest.approx(tau) and sat == 0.0
    v1, v2, achieved, sat = alloc.volts(100.0)
    assert max(abs(v1), abs(v2)) == pytest.approx(12.0) and achieved < 100.0 and sat == 1.0


def test_allocation_compensates_tilt():
    alloc = Allocation(k=0.5, t1=1.0, t2=1.0, vmax=12.0)
    _, _, achieved, _ = alloc.volts(2.0, roll=0.2, pitch=0.1)
    assert achieved == pytest.approx(2.0)
    v_level = alloc.volts(2.0)[0]
    v_tilt = alloc.volts(2.0, roll=0.2, pitch=0.1)[0]
    assert v_tilt == pytest.approx(v_level / (math.cos(0.2) * math.cos(0.1)))


def test_linear_example_extended_tracks_ramp_better_than_l1():
    ramp = lambda t: (0.1 * t, 0.1)  # noqa: E731
    _, x1, r1 = simulate(LinearExampleGains(), ramp, 20.0, theta=0.5)
    _, x2, r2 = simulate(LinearExampleGains(kp=3.0, ki=0.5, kd=0.2), ramp, 20.0, theta=0.5)
    e1 = abs(x1[-1] - r1[-1])
    e2 = abs(x2[-1] - r2[-1])
    assert e1 == pytest.approx(0.2, abs=0.01)  # L1 lags the ramp: rate × (1/ω_c + 1)
    assert e2 < e1 / 10


def test_same_code_runs_on_arrays_of_vehicles():
    n = 4
    scalar = DepthController()
    batch = DepthController(ops=ARRAY)
    batch.reset(np.zeros(n))
    depths = [0.0, 0.1, 0.3, 0.6]
    for k in range(300):
        ref = 0.002 * k
        outs = [None] * n
        vec = batch.step(ControlInputs(np.array(depths) + 0.001 * k, ref, 0.2))
        if k == 299:
            for i, d in enumerate(depths):
                ctl = DepthController()
                for kk in range(300):
                    o = ctl.step(ControlInputs(d + 0.001 * kk, 0.002 * kk, 0.2))
                outs[i] = o
            assert np.allclose(vec.force, [o.force for o in outs], rtol=1e-12, atol=1e-12)
    assert scalar is not batch


def test_trajectory_paper_profile():
    tr = Trajectory.paper()
    assert tr.sample(0.0) == (0.0, 0.0)
    assert tr.sample(20.0)[0] == pytest.approx(0.4)
    assert tr.sample(40.0)[0] == pytest.approx(0.8)
    assert tr.sample(100.0) == (pytest.approx(0.8), 0.0)
    assert tr.sample(160.0) == (pytest.approx(0.6), pytest.approx(-0.01))
    assert tr.sample(250.0)[0] == pytest.approx(0.4)
    assert tr.sample(310.0)[0] == pytest.approx(0.6)
    assert tr.duration == pytest.approx(410.0)
    assert tr.reached_times == pytest.approx([40.0, 180.0, 310.0])


def test_trajectory_rejects_bad_waypoints():
    with pytest.raises(ValueError, match="rate"):
        Trajectory([Waypoint(1.0, rate=0.0)])
    with pytest.raises(ValueError, match="depth"):
        Trajectory([Waypoint(-1.0, rate=0.1)])


FORBIDDEN = {"time", "socket", "threading", "asyncio", "pymavlink", "select", "multiprocessing", "datetime"}


def test_core_is_pure():
    core = pathlib.Path(__file__).resolve().parents[3] / "autopilot" / "core"
    for path in core.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            for name in names:
                assert name.split(".")[0] not in FORBIDDEN, f"{path.name} imports {name}"
