"""Logged ticks re-run from their logged state, many at once: the fast path of ``rov-autopilot replay``.

A ``/controller/tick`` record holds the controller's whole state after its tick (the fields that
:meth:`DepthController.restore <autopilot.core.controller.DepthController.restore>` reads). So whether
the controller, given tick k's inputs, produces tick k's record can be decided from records k − 1 and
k alone, and for every k at once: the controller's own array code (``ops=ARRAY``, the batch
simulator's) runs one element per tick.

This is the same verdict as stepping one controller through the whole run from its start. If every
tick follows from its predecessor's record, the controller started from the log's first state goes
through exactly the logged states (induction on k); and the first tick that does not follow is the
first at which stepping from the start diverges, since up to it the stepped state is the logged one.

The array code computes what the scalar code does, operation for operation (tests/autopilot/
test_tickcheck.py), so a tick it reports as different is then re-run alone by the scalar controller,
which decides; a difference of the two codes (say, a ``cos`` of another libm) costs time, never a
wrong verdict. What this needs from the log: every tick (no gaps), and the three ``state`` fields
(``pid_integral``, ``pid_d_filt``, ``xfer_bump``) that logs before them lack: those replay by stepping.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import SimpleNamespace
from typing import Any

import numpy as np

from autopilot.core.controller import ControlInputs, DepthController
from autopilot.core.ops import ARRAY
from autopilot.vocabulary.topics import TOPIC_TICK, TOPICS

#: The tick fields :meth:`DepthController.restore` reads (the state carried from one tick to the next).
RESTORED_FIELDS = ("z_obs", "w_obs", "z_hat", "w_hat", "theta_hat", "sigma_hat", "u_a", "u_m", "force",
                   "force_cmd", *TOPICS[TOPIC_TICK].group("state"))
#: The inputs of a tick, by their log names, as :class:`ControlInputs` takes them.
INPUTS = (("depth", "depth_meas"), ("ref", "ref"), ("ref_rate", "ref_rate"), ("roll", "roll"), ("pitch", "pitch"))


def same_bits(a: Any, b: Any) -> np.ndarray:
    """Element-wise: the same IEEE double (so 0.0 ≠ -0.0), or both NaN (the log keeps no NaN payload)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    same = a.view(np.int64) == b.view(np.int64)
    if same.all():  # the common case, without looking for NaNs
        return same
    return same | (np.isnan(a) & np.isnan(b))


def array_controller(params: Mapping[str, float]) -> DepthController:
    """A controller on arrays with these parameters, for :func:`differing`."""
    return DepthController(params, ops=ARRAY)


def differing(ctl: DepthController, dt: float, prev: Mapping[str, np.ndarray], ticks: Mapping[str, np.ndarray],
              fields: Sequence[str]) -> np.ndarray:
    """Which ticks the array controller ``ctl`` does not reproduce from their predecessors' records.

    ``prev`` holds the :data:`RESTORED_FIELDS` of each tick's predecessor, ``ticks`` the ticks'
    own records (inputs, ``active`` and ``fields``), all of one length; ``ctl``'s parameters and
    ``dt`` are those in force over all of them (no parameter change or new step h among them).
    """
    n = len(ticks["ref"])
    bad = np.zeros(n, dtype=bool)
    active = np.asarray(ticks["active"], dtype=bool)
    # ControlInputs.active is one flag for the whole batch: armed and disarmed ticks go separately.
    for flag in (True, False):
        sel = np.flatnonzero(active == flag)
        if sel.size == 0:
            continue
        whole = sel.size == n

        def take(col: np.ndarray, whole: bool = whole, sel: np.ndarray = sel) -> np.ndarray:
            return col if whole else col[sel]

        ctl.restore(SimpleNamespace(**{f: take(prev[f]) for f in RESTORED_FIELDS}), dt)
        inp = ControlInputs(**{name: take(ticks[f]) for name, f in INPUTS}, active=flag)
        out = ctl.step(inp, dt)
        part = np.zeros(sel.size, dtype=bool)
        for f in fields:
            part |= ~same_bits(np.broadcast_to(getattr(out, f), (sel.size,)), take(ticks[f]))
        bad[sel] = part
    return bad
