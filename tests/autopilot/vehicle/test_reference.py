"""Flight modes as reference generators: what depth each mode asks the controller for."""

from __future__ import annotations

import pytest

from autopilot.vehicle.reference import FlightPlan, ReferenceGenerator
from autopilot.vocabulary.mission import DEPTH_MARGIN, Waypoint, encode, paper_trajectory
from autopilot.vocabulary.modes import Mode

DT = 0.01


def gen() -> ReferenceGenerator:
    return ReferenceGenerator(depth_max=5.0, surf_rate=0.1, pilot_rate=0.3, guided_rate=0.5)


def run(g: ReferenceGenerator, t0: float, seconds: float) -> tuple[float, float]:
    n = round(seconds / DT)
    out = (g.r, g.r_dot)
    for k in range(1, n + 1):
        out = g.sample(t0 + k * DT, DT)
    return out


def paper_plan() -> FlightPlan:
    items = encode(paper_trajectory())
    seqs = tuple(it.seq for it in items if it.command == 16 and it.seq > 0)
    return FlightPlan(tuple(paper_trajectory()), seqs, len(items))


def test_alt_hold_holds_the_depth_at_entry() -> None:
    g = gen()
    g.enter(Mode.ALT_HOLD, 0.0, 1.23)
    assert run(g, 0.0, 10.0) == (1.23, 0.0)


def test_surface_ascends_at_surf_rate_then_stays_at_zero() -> None:
    g = gen()
    g.enter(Mode.SURFACE, 0.0, 1.0)
    r, r_dot = run(g, 0.0, 5.0)
    assert r == pytest.approx(0.5, abs=1e-9)
    assert r_dot == pytest.approx(-0.1)
    assert run(g, 5.0, 10.0) == (0.0, 0.0)


def test_manual_stick_commands_the_rate_and_the_reference_stays_in_bounds() -> None:
    g = gen()
    g.enter(Mode.MANUAL, 0.0, 0.0)
    g.set_stick(0)  # full down (ArduSub throttle: 500 neutral, below = down)
    r, r_dot = run(g, 0.0, 2.0)
    assert r == pytest.approx(0.6) and r_dot == pytest.approx(0.3)
    g.set_stick(1000)  # full up, beyond the surface
    assert run(g, 2.0, 5.0)[0] == 0.0
    g.set_stick(500)
    assert run(g, 7.0, 1.0) == (0.0, 0.0)


def test_guided_ramps_to_the_set_point_clamped_short_of_depth_max() -> None:
    g = gen()
    g.enter(Mode.GUIDED, 0.0, 0.0)
    assert g.set_target(9.0) == 5.0 - DEPTH_MARGIN
    r, _ = run(g, 0.0, 2.0)
    assert r == pytest.approx(1.0)
    assert run(g, 2.0, 20.0) == (5.0 - DEPTH_MARGIN, 0.0)


def test_a_full_stick_dive_stops_short_of_the_depth_failsafe_threshold() -> None:
    g = gen()
    g.enter(Mode.MANUAL, 0.0, 0.0)
    g.set_stick(0)
    r, r_dot = run(g, 0.0, 30.0)  # 9 m of stick at 0.3 m/s
    assert (r, r_dot) == (pytest.approx(5.0 - DEPTH_MARGIN), 0.0)
    shallow = ReferenceGenerator(depth_max=0.2, surf_rate=0.1, pilot_rate=0.3, guided_rate=0.5)
    shallow.enter(Mode.MANUAL, 0.0, 0.0)
    shallow.set_stick(0)
    assert run(shallow, 0.0, 5.0)[0] == pytest.approx(0.1)  # half of a shallow limit is still usable


def test_surface_from_beyond_depth_max_rises_at_surf_rate_without_a_step() -> None:
    g = gen()
    g.configure(depth_max=1.0, surf_rate=0.1, pilot_rate=0.3, guided_rate=0.5)  # lowered while at 1.5 m
    g.enter(Mode.SURFACE, 0.0, 1.5)
    assert g.r == 1.5
    r, r_dot = run(g, 0.0, 1.0)
    assert r == pytest.approx(1.4) and r_dot == pytest.approx(-0.1)


def test_auto_flies_the_paper_trajectory_and_reports_items_reached() -> None:
    g = gen()
    plan = paper_plan()
    g.set_plan(plan, 0.0, 0)
    g.enter(Mode.AUTO, 0.0, 0.0)
    r, r_dot = run(g, 0.0, 20.0)
    assert r == pytest.approx(0.4) and r_dot == pytest.approx(0.02)
    assert g.progress.current_seq == plan.seqs[0]
    run(g, 20.0, 30.0)
    assert g.drain_reached() == [plan.seqs[0]]  # 0.8 m reached at 40 s
    r, _ = run(g, 50.0, 400.0)
    assert r == pytest.approx(0.6)
    assert g.drain_reached() == list(plan.seqs[1:])
    assert g.progress.finished


def test_set_current_restarts_auto_from_that_leg_at_the_current_reference() -> None:
    g = gen()
    plan = paper_plan()
    g.set_plan(plan, 0.0, 0)
    g.enter(Mode.AUTO, 0.0, 0.0)
    run(g, 0.0, 10.0)  # r = 0.2
    g.set_plan(plan, 10.0, plan.seqs[2])  # jump to the 0.6 m leg
    r, r_dot = run(g, 10.0, 1.0)
    assert r_dot == pytest.approx(0.2 / 60.0)
    assert r == pytest.approx(0.2 + 0.2 / 60.0, abs=1e-9)
    assert g.progress.current_seq == plan.seqs[2]


def test_auto_without_a_plan_holds() -> None:
    g = gen()
    g.enter(Mode.AUTO, 0.0, 0.7)
    assert run(g, 0.0, 3.0) == (0.7, 0.0)
    assert g.progress.finished


def test_plan_must_pair_legs_with_seqs() -> None:
    with pytest.raises(ValueError):
        FlightPlan((Waypoint(1.0),), (), 1)
