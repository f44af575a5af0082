"""margins_for_params: the ground station's preview — sound figures, fast, never an exception for a bad loop."""

import math

import pytest

from autopilot.stability.preview import LoopMargins, margins_for_params
from autopilot.vocabulary.params import defaults


def test_default_preset_is_stable_with_sensible_margins():
    m = margins_for_params(defaults())
    assert isinstance(m, LoopMargins) and m.rate_hz == 100 and m.ctl_type == 2
    assert m.continuous.stable and m.discrete.stable and m.stable
    d = m.discrete
    assert d.dt == pytest.approx(0.01)
    assert d.pm_deg >= defaults()["ARM_MARGIN_PM"]
    assert d.gm_db >= 6.0
    assert 1.0 < d.w_gc < 10.0 and d.w_gc < d.w_pc < math.pi * 100
    assert 0.5 < d.sm <= 1.0
    c = m.continuous
    assert c.dt is None and c.pm_deg > 60.0 and 0.0 < c.gm_db < 1.0  # the adaptation resonance (docs/stability.md)


def test_partial_mapping_uses_defaults_for_the_rest():
    assert margins_for_params({"PID_KP": 8.0}) == margins_for_params(defaults())


def test_no_phase_crossover_gives_infinite_gain_margin():
    m = margins_for_params({"CTL_TYPE": 0})
    assert m.continuous.gm_db == math.inf and not m.continuous.has_phase_crossover
    assert math.isnan(m.continuous.w_pc) and m.continuous.has_gain_crossover


@pytest.mark.parametrize("over", [
    {"PID_KP": 5000.0},  # crossover beyond what 100 Hz allows
    {"PID_KP": -50.0, "PID_KD": 0.0},  # positive feedback
    {"L1_ADAPT_METH": 0, "L1_GAMMA": 1e7, "LOOP_RATE_HZ": 10},  # explicit law far past its limit
], ids=["high-kp", "negative-kp", "euler-unstable"])
def test_unstable_loops_are_reported_not_raised(over):
    m = margins_for_params(over)
    assert not m.discrete.stable and not m.stable


def test_loop_without_any_gain_has_no_crossover_and_is_not_stable():
    m = margins_for_params({"CTL_TYPE": 0, "PID_KP": 0.0, "PID_KI": 0.0, "PID_KD": 0.0})
    for part in (m.continuous, m.discrete):
        assert part.gm_db == math.inf and part.pm_deg == math.inf
        assert not part.stable  # the plant's integrator is left alone


@pytest.mark.parametrize("over, word", [
    ({"LOOP_RATE_HZ": 0.0}, "LOOP_RATE_HZ"),
    ({"MDL_MZ": -1.0}, "MDL_MZ"),
    ({"PID_KD": float("nan")}, "PID_KD"),
    ({"CTL_TYPE": 3}, "CTL_TYPE"),
    ({"PID_KP": "fast"}, "PID_KP"),
])
def test_impossible_parameters_raise_value_error_naming_them(over, word):
    with pytest.raises(ValueError, match=word):
        margins_for_params(over)


def test_docs_table_of_the_default_preset_is_current():
    # docs/stability.md quotes these figures; a preset change must update the page too.
    import re
    from pathlib import Path

    text = (Path(__file__).parents[3] / "docs" / "stability.md").read_text()
    m = margins_for_params(defaults())
    for label, got in (("continuous", m.continuous), ("sampled, 100 Hz", m.discrete)):
        row = re.search(rf"^\| {re.escape(label)} \| (.+) \|$", text, re.M)
        assert row, f"no '{label}' row in docs/stability.md"
        cells = [c.strip() for c in row.group(1).split("|")]
        nums = [float(re.match(r"-?[\d.]+", c).group()) for c in cells[:5]]
        quoted = [got.gm_db, got.w_pc, got.pm_deg, got.w_gc, got.sm]
        for shown, value, cell in zip(nums, quoted, cells, strict=False):
            decimals = len(cell.split()[0].rstrip("°").partition(".")[2])
            assert round(value, decimals) == shown, f"docs/stability.md {label}: {cell} but computed {value:.4f}"
        assert cells[5] == ("stable" if got.stable else "unstable")


def test_switching_the_integral_off_is_not_reported_as_unstable():
    # Ki = 0 leaves the integrator out of the loop; it must not count as a pole on the boundary.
    m = margins_for_params({"PID_KI": 0.0})
    assert m.continuous.stable and m.discrete.stable
    assert m.discrete.pm_deg == pytest.approx(margins_for_params({}).discrete.pm_deg, abs=1.0)
