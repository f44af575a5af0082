"""Disturbances reach the plant with the right impulse, at the right time, once."""

import pytest

from sim.disturbances import BuoyancyStep, Current, DisturbanceSchedule, Impact
from sim.plant import Plant
from sim.vehicle import Vehicle

# A vehicle with no damping, no buoyancy and thrusters off: momentum changes only by disturbances.
INERT = Vehicle(damping_lin=0.0, damping_quad=0.0, buoyancy_n=0.0)


def drive(schedule, plant, seconds, dt=0.01):
    for k in range(round(seconds / dt)):
        schedule.apply(plant, k * dt, dt)
        plant.step(0.0, 0.0, dt)


@pytest.mark.parametrize("t0, duration", [(1.0, 0.5), (1.003, 0.004), (0.995, 0.0125)])
def test_force_pulse_delivers_its_exact_impulse_even_off_the_tick_grid(t0, duration):
    plant = Plant(INERT)
    plant.reset(1.0)
    drive(DisturbanceSchedule([Impact(t0, force_n=3.0, duration_s=duration)]), plant, 3.0)
    assert plant.w * INERT.m_z == pytest.approx(3.0 * duration, rel=1e-9)


def test_displacement_moves_the_vehicle_once_at_its_time():
    plant = Plant(INERT)
    plant.reset(1.0)
    schedule = DisturbanceSchedule([Impact(0.505, displacement_m=0.16)])
    drive(schedule, plant, 0.5)
    assert plant.z == 1.0
    for k in range(50, 300):
        schedule.apply(plant, k * 0.01, 0.01)
        plant.step(0.0, 0.0, 0.01)
    assert plant.z == pytest.approx(1.16) and plant.w == 0.0


def test_buoyancy_step_changes_the_thrust_needed_to_hold():
    # Held still (inert vehicle), a +0.8 N buoyancy step accelerates it upwards at 0.8 N / M_z.
    plant = Plant(INERT)
    plant.reset(1.0)
    drive(DisturbanceSchedule(buoyancy_steps=[BuoyancyStep(0.0, 0.8)]), plant, 1.0)
    assert plant.w == pytest.approx(-0.8 / INERT.m_z, rel=1e-9)


def test_current_drags_a_damped_vehicle_along():
    veh = Vehicle(buoyancy_n=0.0)
    plant = Plant(veh)
    plant.reset(1.0)
    drive(DisturbanceSchedule(currents=[Current(0.05, 0.0)]), plant, 30.0)
    assert plant.w == pytest.approx(0.05, rel=1e-6)  # it drifts with the water


def test_events_list_the_punctual_disturbances_in_time_order():
    s = DisturbanceSchedule([Impact(30.0, displacement_m=-0.1), Impact(10.0, force_n=5.0, duration_s=0.2)],
                            [BuoyancyStep(20.0, 0.5)])
    assert [t for t, _ in s.events] == [10.0, 20.0, 30.0]
    assert "−" not in s.events[2][1] and "-10 cm" in s.events[2][1]
