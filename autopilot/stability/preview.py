"""Margins of the ROV depth loop for a parameter set: the ground station's gain-change preview.

:func:`margins_for_params` builds the hover-linearized loop twice — the continuous-time ideal
(eq. 10–13 with η measured) and the sampled algorithm that flies at LOOP_RATE_HZ (observer,
sampled predictor and adaptation, ZOH plant) — and returns both sets of margins. It takes about
10–20 ms, never raises for an unstable or crossover-free loop (margins are inf, flags say why),
and raises :class:`ValueError` only for parameter values no loop can be built from.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from autopilot.stability.margins import Margins, loop_margins
from autopilot.stability.rov import rov_loop_continuous
from autopilot.stability.sampled import rov_loop_discrete
from autopilot.vocabulary.params import defaults

#: Parameters that divide or set a time scale: they must be strictly positive.
_POSITIVE = ("LOOP_RATE_HZ", "MDL_MZ", "L1_WC", "L1_WN", "L1_ZETA", "L1_Q", "PID_D_FC")


@dataclass(frozen=True)
class LoopMargins:
    """Margins of the ROV loop at hover: continuous-time ideal and the sampled loop that flies."""

    continuous: Margins
    discrete: Margins  #: at ``rate_hz``; this is the loop the vehicle runs
    rate_hz: float
    ctl_type: int

    @property
    def stable(self) -> bool:
        """The sampled closed loop is stable (the continuous ideal may differ at low rates)."""
        return self.discrete.stable


def _checked(params: Mapping[str, float]) -> dict[str, float]:
    values = defaults()
    for k, v in params.items():
        try:
            values[k] = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"{k}: {v!r} is not a number") from None
    bad = [k for k, v in values.items() if not math.isfinite(v)]
    if bad:
        raise ValueError(f"non-finite parameter value: {', '.join(sorted(bad))}")
    for name in _POSITIVE:
        if values[name] <= 0.0:
            raise ValueError(f"{name} must be > 0 for the loop analysis (got {values[name]:g})")
    if int(values["CTL_TYPE"]) not in (0, 1, 2) or values["CTL_TYPE"] != int(values["CTL_TYPE"]):
        raise ValueError(f"CTL_TYPE must be 0, 1 or 2 (got {values['CTL_TYPE']:g})")
    if values["L1_ADAPT_METH"] not in (0.0, 1.0):
        raise ValueError(f"L1_ADAPT_METH must be 0 or 1 (got {values['L1_ADAPT_METH']:g})")
    return values


def margins_for_params(params: Mapping[str, float]) -> LoopMargins:
    """Continuous and sampled margins of the ROV depth loop for ``params`` (missing names: defaults)."""
    values = _checked(params)
    try:
        continuous = loop_margins(rov_loop_continuous(values))
        discrete = loop_margins(rov_loop_discrete(values))
    except (np.linalg.LinAlgError, ZeroDivisionError, OverflowError) as exc:
        raise ValueError(f"cannot build the loop for these parameters: {exc}") from exc
    return LoopMargins(continuous, discrete, values["LOOP_RATE_HZ"], int(values["CTL_TYPE"]))
