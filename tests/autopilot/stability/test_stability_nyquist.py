"""The Nyquist criterion (section III.B): no encirclement, no unstable open-loop pole, stable loop."""

import numpy as np
import pytest

from autopilot.stability.example import example_loop
from autopilot.stability.nyquist import nyquist_data
from autopilot.stability.rov import rov_loop_continuous
from autopilot.stability.sampled import rov_loop_discrete
from autopilot.stability.tables import FIGURES
from autopilot.vocabulary.params import defaults

FIGURE_CASES = [(f.name, label, case) for f in FIGURES for label, case in zip(f.labels, f.cases, strict=True)]


@pytest.mark.parametrize("fig, label, case", FIGURE_CASES, ids=[f"{f}-{lab}" for f, lab, _ in FIGURE_CASES])
def test_paper_loops_never_encircle_minus_one(fig, label, case):
    n = nyquist_data(example_loop(case.gains))
    assert n.encirclements == 0
    assert n.open_loop_unstable == 0
    assert n.stable and n.consistent


@pytest.mark.parametrize("ctl_type", [0, 1, 2])
@pytest.mark.parametrize("build", [rov_loop_continuous, rov_loop_discrete], ids=["continuous", "sampled"])
def test_rov_loop_at_defaults_satisfies_the_criterion(build, ctl_type):
    n = nyquist_data(build(defaults() | {"CTL_TYPE": ctl_type}))
    assert (n.encirclements, n.open_loop_unstable) == (0, 0)
    assert n.stable and n.consistent
    assert n.boundary_poles >= 1  # the plant's integrator, passed by the indentation


def test_criterion_detects_an_unstable_sampled_loop():
    # Kp = 5000 N/m puts the crossover beyond what the 100 Hz loop (observer, ZOH) can support.
    n = nyquist_data(rov_loop_discrete(defaults() | {"PID_KP": 5000.0}))
    assert n.closed_loop_unstable > 0
    assert n.consistent and not n.stable


def test_criterion_agrees_with_closed_loop_poles_over_random_gains():
    rng = np.random.default_rng(7)
    for _ in range(12):
        p = defaults() | {
            "CTL_TYPE": int(rng.integers(0, 3)),
            "LOOP_RATE_HZ": float(rng.choice([50, 100, 400])),
            "PID_KP": float(10 ** rng.uniform(-1, 3.5)),
            "PID_KI": float(10 ** rng.uniform(-2, 2.5)),
            "PID_KD": float(10 ** rng.uniform(-1, 2.5)),
            "L1_GAMMA": float(10 ** rng.uniform(1, 6)),
            "L1_WC": float(10 ** rng.uniform(-1, 1.3)),
            "L1_ADAPT_METH": int(rng.integers(0, 2)),
        }
        for build in (rov_loop_continuous, rov_loop_discrete):
            assert nyquist_data(build(p)).consistent, p
