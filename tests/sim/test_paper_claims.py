"""The paper's claims (sections V.A and V.B) hold in our SITL with the shipped preset.

Paper: the original L1 settles in about 65 s, the extended one in 45 s, neither overshoots, the
extended one tracks the moving trajectory without the L1's lag (Fig. 7); with disturbances, every
impact is recovered in 8 s on average with about 1.2 N of holding thrust (Fig. 8).
"""

import pytest

from autopilot.vocabulary.params import defaults
from sim import runner, scenario
from sim.metrics import summary

#: One xdist worker runs this module: its module fixtures (the two simulated runs) are built once, not once per worker.
pytestmark = pytest.mark.xdist_group("test-paper-claims")


@pytest.fixture(scope="module")
def tracking():
    sc = scenario.load("paper-tracking")
    return {c: runner.run(sc, c).metrics for c in ("l1", "extended")}


@pytest.fixture(scope="module")
def disturbance():
    return runner.run(scenario.load("paper-disturbance"), "extended").metrics


def test_the_shipped_scenarios_use_the_shipped_preset():
    for name in ("paper-tracking", "paper-disturbance"):
        assert scenario.load(name).controller_params("extended") == defaults()


def test_extended_settles_at_least_a_quarter_faster_than_l1(tracking):
    assert tracking["extended"]["settling_time_s"] <= 0.75 * tracking["l1"]["settling_time_s"]


@pytest.mark.parametrize("controller", ["l1", "extended"])
def test_no_overshoot_beyond_two_percent_of_the_step(tracking, controller):
    assert tracking[controller]["overshoot_m"] <= 0.02 * 0.8


def test_extended_tracks_the_ramps_at_least_five_times_better(tracking):
    assert tracking["extended"]["rms_error_ramps_m"] <= tracking["l1"]["rms_error_ramps_m"] / 5.0
    assert tracking["extended"]["lag_s"] < tracking["l1"]["lag_s"]


def test_every_impact_is_recovered_within_ten_seconds_eight_on_average(disturbance):
    recs = disturbance["recoveries"]
    assert len(recs) == 11
    assert max(r["peak_deviation_m"] for r in recs) == pytest.approx(0.16, abs=0.01)
    assert all(r["recovery_s"] <= 10.0 for r in recs)  # NaN (never recovered) fails too
    assert summary(disturbance)["recovery_mean_s"] <= 8.0


def test_holding_thrust_is_about_the_papers_1_2_newton(disturbance, tracking):
    for m in (disturbance, tracking["extended"], tracking["l1"]):
        assert m["holding_thrust_n"] == pytest.approx(1.2, abs=0.1)
