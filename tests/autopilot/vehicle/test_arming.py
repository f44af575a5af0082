"""Pre-arm checks: every reason is reported, the margin comes from the stability analysis."""

from __future__ import annotations

from autopilot.vehicle.arming import MarginCheck, MarginResult, prearm_failures, sampled_phase_margin
from autopilot.vocabulary.modes import Mode
from autopilot.vocabulary.params import defaults

GOOD = MarginResult(1, 48.0, True)


def failures(**kw: object) -> list[str]:
    args: dict[str, object] = {"params": defaults(), "sensor_reason": "", "depth": 0.2, "mode": Mode.MANUAL,
                               "has_plan": False, "margin": GOOD}
    args.update(kw)
    return prearm_failures(**args)  # type: ignore[arg-type]


def test_defaults_with_a_healthy_sensor_are_ready() -> None:
    assert failures() == []


def test_each_problem_is_reported() -> None:
    assert failures(sensor_reason="no depth reading yet") == ["no depth reading yet"]
    assert "L1_WC" in failures(params={**defaults(), "L1_WC": 200.0})[0]
    assert "phase margin 20.0" in failures(margin=MarginResult(1, 20.0, True))[0]
    assert "unstable" in failures(margin=MarginResult(1, 60.0, False))[0]
    assert "still running" in failures(margin=None)[0]
    assert "DEPTH_MAX" in failures(depth=6.0)[0]
    assert "no mission" in failures(mode=Mode.AUTO)[0]
    assert len(failures(sensor_reason="x", depth=6.0, mode=Mode.AUTO)) == 3


def test_default_gains_have_the_margin_the_floor_asks_for() -> None:
    pm, stable = sampled_phase_margin(defaults())
    assert stable and pm > defaults()["ARM_MARGIN_PM"]


def test_margin_check_runs_in_a_child_process_per_parameter_version() -> None:
    check = MarginCheck()
    try:
        check.request(7, defaults())
        assert check.result(7) is None  # never blocks: the answer comes later
        r = check.wait(7, 20.0)
        assert r is not None and r.stable and r.pm_deg > 30.0
        assert check.result(8) is None
        check.request(8, {**defaults(), "L1_WN": 20.0})
        r8 = check.wait(8, 20.0)
        assert r8 is not None and (not r8.stable or r8.pm_deg < r.pm_deg)
    finally:
        check.close()
