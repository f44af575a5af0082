"""Stability analysis of the extended L1 loop (section III of the paper) with python-control.

- :mod:`~autopilot.stability.blocks`: the loop assembled from its named blocks, broken at the plant input.
- :mod:`~autopilot.stability.example`: the linear example of section III.A (eq. 5 and 6).
- :mod:`~autopilot.stability.rov` / :mod:`~autopilot.stability.sampled`: the ROV depth loop at hover,
  continuous and as the sampled algorithm that flies.
- :mod:`~autopilot.stability.margins` / :mod:`~autopilot.stability.nyquist`: margins and the Nyquist count.
- :mod:`~autopilot.stability.preview`: :func:`margins_for_params`, the ground station's gain-change preview.
- :mod:`~autopilot.stability.tables`, :mod:`~autopilot.stability.plots`, :mod:`~autopilot.stability.cli`:
  Tables I–V, Fig. 3–5 and ``rov-autopilot margins``.
"""

from autopilot.stability.margins import Margins, loop_margins
from autopilot.stability.nyquist import NyquistData, nyquist_data
from autopilot.stability.preview import LoopMargins, margins_for_params

__all__ = ["LoopMargins", "Margins", "NyquistData", "loop_margins", "margins_for_params", "nyquist_data"]
