"""Ticks re-run from their logged state: the state is complete, and the array code is the scalar code.

These are the two facts on which ``rov-autopilot replay``'s batch check rests (autopilot/tickcheck.py):
a controller restored from a tick's outputs is, attribute for attribute, the controller that produced
them; and the array code (one element per tick) gives, bit for bit, what the scalar code gives. Both are
checked by property over drawn runs: sensor dropouts, tilt, arming and disarming, saturation, every
controller type and adaptation method, and a parameter change in the middle.
"""

from __future__ import annotations

import math
from copy import deepcopy
from typing import Any

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from autopilot.core.controller import ControlInputs, ControlOutputs, DepthController
from autopilot.tickcheck import RESTORED_FIELDS, array_controller, differing, same_bits
from autopilot.vocabulary.params import defaults, validate_set
from autopilot.vocabulary.topics import TOPIC_TICK, TOPICS

FIELDS = TOPICS[TOPIC_TICK].group("internals") + TOPICS[TOPIC_TICK].group("outputs") + \
    TOPICS[TOPIC_TICK].group("state")
PROPERTY = settings(max_examples=30, deadline=None, derandomize=True, database=None)


def _bits(value: Any) -> Any:
    return float(value).hex() if isinstance(value, float) else value


def state_of(ctl: DepthController) -> dict[str, Any]:
    """Every number and flag the controller and its parts hold, by owner and name (floats by their bits)."""
    out = {}
    for owner, obj in (("controller", ctl), ("l1", ctl.l1), ("observer", ctl.observer), ("pid", ctl.pid)):
        for name, value in vars(obj).items():
            if isinstance(value, bool | int | float):
                out[f"{owner}.{name}"] = _bits(value)
    out["l1.disc"] = ctl.l1.disc
    out["alloc"] = ctl.alloc
    return out


gains = st.fixed_dictionaries({
    "CTL_TYPE": st.sampled_from([0.0, 1.0, 2.0]),
    "L1_ADAPT_METH": st.sampled_from([0.0, 1.0]),
    "PID_KP": st.floats(0.0, 40.0),
    "PID_KI": st.sampled_from([0.0, 0.5, 4.0]),
    "L1_GAMMA": st.sampled_from([10.0, 1000.0, 50000.0]),
    "L1_THETA_MAX": st.sampled_from([0.5, 10.0]),
    "THR_VMAX": st.sampled_from([1.0, 12.0]),  # 1 V: the thrusters saturate
})
tick_input = st.builds(
    ControlInputs,
    depth=st.one_of(st.floats(-1.0, 60.0), st.just(math.nan)),
    ref=st.floats(0.0, 50.0), ref_rate=st.floats(-0.5, 0.5),
    roll=st.one_of(st.just(0.0), st.floats(-1.4, 1.4)), pitch=st.one_of(st.just(0.0), st.floats(-1.4, 1.4)),
    active=st.booleans())


@st.composite
def runs(draw: st.DrawFn) -> tuple[dict[str, float], dict[str, float], int, list[ControlInputs]]:
    first, second = ({**defaults(), **draw(gains)} for _ in range(2))
    assume(not validate_set(first) and not validate_set(second))
    inputs = draw(st.lists(tick_input, min_size=10, max_size=60))
    return first, second, draw(st.integers(1, len(inputs) - 1)), inputs


Restored = tuple[bool, dict[str, Any], dict[str, Any], DepthController]


def fly(first: dict[str, float], second: dict[str, float], change_at: int,
        inputs: list[ControlInputs]) -> tuple[DepthController, list[ControlOutputs], list[Restored]]:
    """Step a controller through the inputs (``second`` set at ``change_at``); a restored copy after each tick."""
    ctl = DepthController(first)
    pristine = DepthController(dict(ctl.params))  # never stepped: what restore starts from
    outs: list[ControlOutputs] = []
    restored: list[Restored] = []
    for k, inp in enumerate(inputs):
        if k == change_at:
            ctl.set_params(second)
            pristine = DepthController(dict(ctl.params))
        outs.append(ctl.step(inp))
        copy = deepcopy(pristine)  # (cheaper than building one: the design solves a Lyapunov equation)
        copy.restore(outs[-1], ctl.dt)
        restored.append((ctl.started, state_of(ctl), state_of(copy), copy))
    return ctl, outs, restored


@PROPERTY
@given(runs())
def test_a_controller_restored_from_a_ticks_outputs_is_the_controller_after_that_tick(run: Any) -> None:
    first, second, change_at, inputs = run
    _ctl, outs, restored = fly(first, second, change_at, inputs)
    checked = 0
    for k, (started, stepped, copy_state, copy) in enumerate(restored):
        if not started:
            continue  # before a valid depth the estimators have not started: restore is not for that
        assert copy_state == stepped, f"tick {k}: the outputs do not hold the whole state"
        if k + 1 < len(inputs):
            # and so it goes on as the original did (which steps tick k + 1 in the next entry)
            nxt = copy.step(inputs[k + 1]) if k + 1 != change_at else None
            if nxt is not None:
                assert all(same_bits(getattr(nxt, f), getattr(outs[k + 1], f)) for f in FIELDS)
        checked += 1
    assume(checked)


def _columns(outs: list[ControlOutputs], inputs: list[ControlInputs], lo: int, hi: int) -> dict[str, np.ndarray]:
    cols = {f: np.array([float(getattr(o, f)) for o in outs[lo:hi]]) for f in FIELDS}
    for name, f in (("depth", "depth_meas"), ("ref", "ref"), ("ref_rate", "ref_rate"), ("roll", "roll"),
                    ("pitch", "pitch")):
        cols[f] = np.array([getattr(i, name) for i in inputs[lo:hi]], dtype=np.float64)
    cols["active"] = np.array([i.active for i in inputs[lo:hi]])
    return cols


@PROPERTY
@given(runs())
def test_the_array_code_reproduces_every_tick_of_the_scalar_code(run: Any) -> None:
    first, second, change_at, inputs = run
    ctl, outs, restored = fly(first, second, change_at, inputs)
    start = next((k + 1 for k, r in enumerate(restored) if r[0]), len(inputs))
    # The stretches of one parameter set after the start (the change's own tick is stepped by replay).
    for lo, hi, params in ((start, change_at, first), (max(start, change_at + 1), len(inputs), second)):
        if lo >= hi:
            continue
        prev = _columns(outs, inputs, lo - 1, hi - 1)
        ticks = _columns(outs, inputs, lo, hi)
        arrays = array_controller(restored[lo - 1][3].params)
        assert arrays.params == {**defaults(), **params, "LOOP_RATE_HZ": arrays.params["LOOP_RATE_HZ"]}
        bad = differing(arrays, ctl.dt, {f: prev[f] for f in RESTORED_FIELDS}, ticks, FIELDS)
        assert not bad.any(), f"ticks {np.flatnonzero(bad) + lo} differ between the scalar and the array code"


def test_a_tick_that_does_not_follow_from_its_predecessor_is_found_there() -> None:
    inputs = [ControlInputs(0.2 + 0.01 * k, 1.0, 0.05, 0.1, -0.05, k < 150) for k in range(200)]
    params = {**defaults(), "THR_VMAX": 2.0}
    ctl = DepthController(params)
    outs = [ctl.step(i) for i in inputs]
    arrays = array_controller(ctl.params)
    for f in (*FIELDS, "depth_meas"):
        for at in (1, 77, 150, 199):
            ticks = _columns(outs, inputs, 1, 200)
            prev = _columns(outs, inputs, 0, 199)
            ticks[f][at - 1] = np.nextafter(ticks[f][at - 1], np.inf) if f != "saturated" else 5.0
            bad = differing(arrays, ctl.dt, {g: prev[g] for g in RESTORED_FIELDS}, ticks, FIELDS)
            assert np.flatnonzero(bad).tolist() == [at - 1], (f, at)
