"""The loop built from named blocks is the paper's loop: eq. (5), eq. (6), and the ROV's terms."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from autopilot.core.l1 import L1Design
from autopilot.core.linear_example import LinearExampleGains
from autopilot.stability.example import example_loop
from autopilot.stability.preview import margins_for_params
from autopilot.stability.rov import rov_loop_continuous
from autopilot.stability.tables import CASES
from autopilot.vocabulary.params import defaults

# Test points: the imaginary axis over the whole range of the loop, and points off the axis.
POINTS = np.concatenate([1j * np.logspace(-2, 4, 40), [0.3 + 2j, -0.5 + 7j, 5.0 - 1j, 100.0 + 316j]])


def evaluate(loop, s):
    return np.array([complex(loop(x)) for x in s])


def eq5(s, g: LinearExampleGains):
    """G_extended of eq. (5) with −u_PID = Kp + Ki/s + Kd s (ERRATA 2), C(s) = ω_c/(s + ω_c)."""
    c = g.omega_c / (s + g.omega_c)
    pid = g.kp + g.ki / s + g.kd * s
    return ((s + g.gamma / (s + 1)) * pid + g.gamma * c) / (s * (s + 1) + g.gamma * (1 - c))


GAINS = [c.gains for c in CASES] + [
    LinearExampleGains(gamma=300.0, omega_c=3.0, kp=1.0, ki=0.0, kd=0.0),
    LinearExampleGains(gamma=2e4, omega_c=0.5, kp=0.0, ki=2.0, kd=0.7),
]


@pytest.mark.parametrize("gains", GAINS, ids=lambda g: f"G{g.gamma:g}-wc{g.omega_c:g}-{g.kp:g},{g.ki:g},{g.kd:g}")
def test_example_loop_is_eq5_or_eq6(gains):
    got = evaluate(example_loop(gains), POINTS)
    assert_allclose(got, eq5(POINTS, gains), rtol=1e-8)  # eq. (6) is eq. (5) with the PID at zero


def test_nominal_loop_simplifies_as_errata_note_1():
    gamma = 1e5
    got = evaluate(example_loop(LinearExampleGains(gamma=gamma)), POINTS)
    assert_allclose(got, gamma / (POINTS * ((POINTS + 1) ** 2 + gamma)), rtol=1e-8)


def test_pid_only_rov_loop_is_pid_times_plant():
    p = defaults() | {"CTL_TYPE": 0}
    wd = 2 * math.pi * p["PID_D_FC"]
    s = POINTS
    pid = p["PID_KP"] + p["PID_KI"] / s + p["PID_KD"] * s * wd / (s + wd)
    plant = 1.0 / (p["MDL_MZ"] * s**2 + p["MDL_DZ"] * s)
    assert_allclose(evaluate(rov_loop_continuous(p), s), pid * plant, rtol=1e-8)


@pytest.mark.parametrize("ctl_type, states", [(0, 4), (1, 6), (2, 8)])
def test_ctl_type_selects_the_terms(ctl_type, states):
    # plant 2, PID 2 (∫e, derivative filter), L1: predictor 2, adaptation 1, C(s) 1.
    assert rov_loop_continuous(defaults() | {"CTL_TYPE": ctl_type}).nstates == states


@pytest.mark.parametrize("omega_c", [0.5, 2.0, 5.0])
@pytest.mark.parametrize("gamma", [1e4, 1e5])
def test_l1_loop_gain_margin_is_set_by_filter_and_predictor_damping(omega_c, gamma):
    # At the adaptation resonance ω ≈ √(Γ bᵀPb) the loop gain tends to ω_c/(ω_c + a), a = −pᵀA_m b / pᵀb,
    # whatever Γ: for the example (a = 1, ω_c = 1) that is Table I's 6.02 dB; for the ROV preset it is small.
    p = defaults() | {"CTL_TYPE": 1, "L1_WC": omega_c, "L1_GAMMA": gamma}
    des = L1Design.from_params(p)
    a = -(des.p @ des.a_m @ des.b) / (des.p @ des.b)
    m = margins_for_params(p).continuous
    assert m.gm_db == pytest.approx(20 * math.log10(1 + a / omega_c), abs=0.01)
    assert m.w_pc == pytest.approx(math.sqrt(gamma * des.bpb), rel=0.01)
