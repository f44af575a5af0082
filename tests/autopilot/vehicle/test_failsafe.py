"""Failsafes fire once on their edge, with the configured action, and clear."""

from __future__ import annotations

from autopilot.vehicle.failsafe import Action, Failsafes
from autopilot.vocabulary.params import defaults


def fs(**overrides: float) -> Failsafes:
    return Failsafes({**defaults(), **overrides})


def check(f: Failsafes, **kw: object) -> list:
    args = {"armed": True, "gcs_age": 0.1, "sensor_reason": "", "depth": 1.0}
    args.update(kw)
    return f.check(**args)  # type: ignore[arg-type]


def test_gcs_loss_fires_once_with_the_configured_action_and_clears_on_regain() -> None:
    for setting, action in ((1, Action.HOLD), (2, Action.SURFACE), (3, Action.DISARM)):
        f = fs(FS_GCS_ENABLE=setting, FS_GCS_TIMEOUT=5.0)
        assert check(f, gcs_age=4.9) == []
        (ev,) = check(f, gcs_age=5.1)
        assert ev.kind == "gcs" and ev.action is action and not ev.cleared
        assert check(f, gcs_age=9.0) == []  # no repeat while lost
        (ev,) = check(f, gcs_age=0.2)
        assert ev.cleared


def test_gcs_loss_is_ignored_when_disabled_disarmed_or_no_gcs_was_ever_heard() -> None:
    assert check(fs(FS_GCS_ENABLE=0), gcs_age=60.0) == []
    assert check(fs(), gcs_age=60.0, armed=False) == []
    assert check(fs(), gcs_age=None) == []


def test_sensor_failure_surfaces() -> None:
    f = fs()
    (ev,) = check(f, sensor_reason="no valid depth reading for 0.6 s")
    assert ev.action is Action.SURFACE and "no valid depth" in ev.text
    (ev,) = check(f)
    assert ev.cleared


def test_depth_limit_surfaces_with_hysteresis() -> None:
    f = fs(DEPTH_MAX=2.0)
    (ev,) = check(f, depth=2.01)
    assert ev.kind == "depth" and ev.action is Action.SURFACE
    assert check(f, depth=1.98) == []  # inside the hysteresis band: still active
    (ev,) = check(f, depth=1.9)
    assert ev.cleared
    assert check(fs(DEPTH_MAX=2.0, FS_DEPTH_ENABLE=0), depth=3.0) == []
