"""The pre-arm failures shown are those of the latest arming check, however far apart they arrive."""

from __future__ import annotations

import math

from rovgcs.prearm import Stamp, add_prearm, stamp


def feed(lines: list[tuple[float, str]], gcs_times: list[float] | None = None) -> list[str]:
    """The group after ``lines`` (vehicle time, text); ``gcs_times``: the GCS's clock at each arrival."""
    group: list[str] = []
    t0: Stamp | None = None
    for i, (t, text) in enumerate(lines):
        group, t0 = add_prearm(group, t0, text, stamp(t, gcs_times[i] if gcs_times else math.nan))
    return group


def test_failures_of_one_check_stay_together_on_a_slow_link() -> None:
    # 1.6 s between two lines of the same check (a loaded link): both are shown.
    assert feed([(10.0, "PreArm: depth sensor unhealthy"), (11.6, "PreArm: phase margin 12 deg")]) == [
        "depth sensor unhealthy", "phase margin 12 deg"]


def test_a_repeated_failure_starts_the_next_check() -> None:
    # Attempt 1 fails two checks; the operator fixes one and tries again at once.
    assert feed([(10.0, "PreArm: depth sensor unhealthy"), (10.0, "PreArm: battery low"),
                 (12.0, "PreArm: battery low")]) == ["battery low"]


def test_an_old_group_is_replaced_and_no_clock_at_all_never_merges() -> None:
    assert feed([(10.0, "PreArm: a"), (40.0, "PreArm: b")]) == ["b"]
    assert feed([(math.nan, "PreArm: a"), (math.nan, "PreArm: b")]) == ["b"]


def test_before_the_vehicles_clock_is_known_the_gcs_clock_groups_the_texts() -> None:
    # No time-stamped telemetry heard yet (a loaded link, or a vehicle that sends none): both
    # failures of the check are shown, and a check 30 s later replaces them.
    nan = math.nan
    assert feed([(nan, "PreArm: a"), (nan, "PreArm: b")], [100.0, 100.4]) == ["a", "b"]
    assert feed([(nan, "PreArm: a"), (nan, "PreArm: b"), (nan, "PreArm: c")], [100.0, 100.4, 130.0]) == ["c"]
    # texts timed by different clocks never belong together
    assert feed([(nan, "PreArm: a"), (12.0, "PreArm: b")], [100.0, 100.1]) == ["b"]


def test_a_flood_of_distinct_failures_is_bounded() -> None:
    group = feed([(10.0 + i * 1e-3, f"PreArm: check {i}") for i in range(10_000)])
    assert len(group) == 32 and group[0] == "check 0", "the first failures of the check are kept"
