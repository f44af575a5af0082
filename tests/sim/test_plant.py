"""The heave plant (eq. 7–8): force balance, integration accuracy, surface, thrusters, batches."""

import math

import numpy as np
import pytest

from autopilot.core.ops import ARRAY
from sim.plant import Plant
from sim.vehicle import AC_ROV, Vehicle


def settle(plant, v1, v2, seconds, dt=0.01):
    for _ in range(round(seconds / dt)):
        plant.step(v1, v2, dt)


def test_hover_volts_hold_the_vehicle_still_with_the_papers_thrust():
    plant = Plant()
    plant.reset(0.5)
    v = AC_ROV.hover_volts
    settle(plant, v, v, 30.0)  # the thrusters spin up (meanwhile it drifts a little), then it stops
    z0 = plant.z
    settle(plant, v, v, 60.0)
    assert plant.z == pytest.approx(z0, abs=1e-6)
    assert plant.thrust == pytest.approx(1.2, abs=1e-9)  # ERRATA 9: 1.2 N total, 0.6 N per thruster
    assert plant.f1 == pytest.approx(0.6, abs=1e-9)


def test_free_linear_plant_matches_the_closed_form_solution():
    # Linear damping, no lag, no dead-band, no buoyancy: M ẇ = F − D w  ⇒  w = F/D (1 − e^{−D t / M}).
    veh = Vehicle(damping_quad=0.0, thruster_tau_s=0.0, thruster_deadband_v=0.0, buoyancy_n=0.0)
    plant = Plant(veh)
    plant.reset(1.0)
    force, t_end, dt = 2 * veh.thruster_k * 4.0, 3.0, 0.01
    settle(plant, 4.0, 4.0, t_end, dt)
    a = veh.damping_lin / veh.m_z
    w_exact = force / veh.damping_lin * (1.0 - math.exp(-a * t_end))
    z_exact = 1.0 + force / veh.damping_lin * (t_end - (1.0 - math.exp(-a * t_end)) / a)
    assert plant.w == pytest.approx(w_exact, rel=1e-9)
    assert plant.z == pytest.approx(z_exact, rel=1e-9)


def test_rk4_at_the_loop_rate_agrees_with_a_twenty_times_finer_step():
    # The same zero-order-hold command sequence (one value per 10 ms tick), integrated in one step
    # per tick or in 20: the difference is the integration error at the loop rate.
    def trajectory(substeps):
        plant = Plant()
        plant.reset(0.3)
        out = []
        for k in range(2000):
            t = k * 0.01
            v = 6.0 * math.sin(0.7 * t) + 3.0 * math.copysign(1.0, math.sin(0.23 * t))
            for _ in range(substeps):
                plant.step(v, 0.8 * v, 0.01 / substeps)
            out.append(plant.z)
        return np.array(out)

    coarse, fine = trajectory(1), trajectory(20)
    assert np.ptp(coarse) > 0.5  # the commands did move the vehicle
    assert np.max(np.abs(coarse - fine)) < 1e-6  # far below the 1 mm sensor resolution


def test_buoyant_vehicle_floats_up_and_rests_at_the_surface():
    plant = Plant()
    plant.reset(0.4)
    settle(plant, 0.0, 0.0, 30.0)
    assert plant.z == 0.0 and plant.w == 0.0


def test_full_upward_thrust_cannot_lift_the_vehicle_out_of_the_water():
    plant = Plant()
    settle(plant, -100.0, -100.0, 5.0)
    assert plant.z == 0.0 and plant.w == 0.0


def test_voltage_saturates_at_the_supply_and_dead_band_gives_no_thrust():
    plant = Plant()
    plant.reset(1.0)
    settle(plant, 100.0, AC_ROV.thruster_deadband_v * 0.9, 2.0)
    assert plant.f1 == pytest.approx(AC_ROV.thruster_k * (AC_ROV.thruster_vmax - AC_ROV.thruster_deadband_v))
    assert plant.f2 == 0.0


def test_thruster_force_follows_a_first_order_lag():
    plant = Plant()
    plant.reset(1.0)
    target = AC_ROV.thruster_k * (5.0 - AC_ROV.thruster_deadband_v)
    settle(plant, 5.0, 5.0, AC_ROV.thruster_tau_s)
    assert plant.f1 == pytest.approx(target * (1.0 - math.exp(-1.0)), rel=1e-9)


def test_tilt_reduces_the_vertical_effect_through_j():
    level, tilted = Plant(), Plant()
    level.reset(1.0)
    tilted.reset(1.0)
    tilted.j = math.cos(math.radians(20.0)) * math.cos(math.radians(10.0))
    settle(level, 6.0, 6.0, 3.0)
    settle(tilted, 6.0, 6.0, 3.0)
    assert 1.0 < tilted.z < level.z  # sinks less deep: part of the thrust is horizontal
    assert tilted.depth_rate == pytest.approx(tilted.j * tilted.w)


def test_a_batch_plant_is_element_wise_the_single_plant():
    mass = np.array([0.7, 1.0, 1.3])
    damping = np.array([1.2, 0.8, 1.0])
    buoy = np.array([1.0, 0.7, 1.25])
    batch = Plant(ops=ARRAY, n=3, mass_scale=mass, damping_scale=damping, buoyancy_scale=buoy)
    batch.reset(0.2)
    singles = [Plant(mass_scale=m, damping_scale=d, buoyancy_scale=b)
               for m, d, b in zip(mass, damping, buoy, strict=True)]
    for s in singles:
        s.reset(0.2)
    for k in range(500):
        v = 3.0 * math.sin(0.01 * k)
        batch.step(np.full(3, v), np.full(3, -0.5 * v), 0.01)
        for s in singles:
            s.step(v, -0.5 * v, 0.01)
    assert batch.z.tolist() == [s.z for s in singles]
    assert batch.thrust.tolist() == [s.thrust for s in singles]


def test_bad_inputs_are_refused():
    plant = Plant()
    with pytest.raises(ValueError, match="depth"):
        plant.reset(-0.1)
    with pytest.raises(ValueError, match="dt"):
        plant.step(0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="mass_kg"):
        Plant(Vehicle(mass_kg=0.0))
    with pytest.raises(ValueError, match="number of runs"):
        Plant(ops=ARRAY)
