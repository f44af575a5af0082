"""Tables I–V of section III, every cell, against the recomputed values (ERRATA 3) and the paper."""

import math

import control as ct
import pytest
from numpy.testing import assert_allclose

from autopilot.core.linear_example import LinearExampleGains
from autopilot.stability.example import example_loop
from autopilot.stability.margins import loop_margins
from autopilot.stability.tables import CASES


def case_id(c):
    return f"{c.table}-{c.controller}-G{c.gamma:g}-{c.kp:g},{c.ki:g},{c.kd:g}"


@pytest.fixture(scope="module")
def margins():
    return {case_id(c): loop_margins(example_loop(c.gains)) for c in CASES}


@pytest.mark.parametrize("case", CASES, ids=case_id)
def test_cell_matches_recomputed_value(case, margins):
    m = margins[case_id(case)]
    assert_allclose(m.gm_db, case.errata_gm_db, atol=0.05)
    assert_allclose(m.pm_deg, case.errata_pm_deg, atol=0.2)
    assert m.stable


@pytest.mark.parametrize("case", CASES, ids=case_id)
def test_cell_matches_paper_within_its_rounding(case, margins):
    # The paper prints GM truncated to 0.1 dB and PM to the degree (Table V with headings swapped).
    m = margins[case_id(case)]
    assert abs(m.gm_db - case.paper_gm_db) <= 0.1
    assert abs(m.pm_deg - case.paper_pm_deg) <= 0.55


@pytest.mark.parametrize("case", CASES, ids=case_id)
def test_agrees_with_python_control(case, margins):
    gm, pm, _, wpc, wgc, _ = ct.stability_margins(example_loop(case.gains))
    m = margins[case_id(case)]
    assert_allclose([m.gm_db, m.pm_deg, m.w_pc, m.w_gc], [20 * math.log10(gm), pm, wpc, wgc], rtol=1e-6)


@pytest.mark.parametrize("gamma", [5000.0, 1e4, 1e5])
def test_nominal_crossovers_in_closed_form(gamma):
    # Eq. (6) = Γ/(s((s+1)² + Γ)): the phase is −180° at ω = √(1+Γ) where |L| = Γ/(2(1+Γ)).
    m = loop_margins(example_loop(LinearExampleGains(gamma=gamma)))
    assert_allclose(m.w_pc, math.sqrt(1 + gamma), rtol=1e-9)
    assert_allclose(m.gm_db, 20 * math.log10(2 * (1 + gamma) / gamma), atol=1e-9)
    assert_allclose(m.w_gc, 1.0, rtol=1e-3)
