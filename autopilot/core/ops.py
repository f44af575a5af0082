"""Elementwise operations for code that runs on floats (one vehicle) or numpy arrays (a batch).

The controller and the plant are written once, in arithmetic plus these few functions, so that the
autopilot runs them on Python floats (fast for one vehicle, no small-array overhead) and the batch
simulator runs the very same code on arrays of N vehicles.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


class ScalarOps:
    """Python floats: builtins only (a numpy call on a scalar costs ~1 µs, the tick budget is ~5 µs)."""

    @staticmethod
    def where(cond: Any, a: Any, b: Any) -> Any:
        return a if cond else b

    @staticmethod
    def clip(x: Any, lo: Any, hi: Any) -> Any:
        return lo if x < lo else hi if x > hi else x

    @staticmethod
    def maximum(a: Any, b: Any) -> Any:
        return a if a > b else b

    @staticmethod
    def minimum(a: Any, b: Any) -> Any:
        return a if a < b else b

    @staticmethod
    def isfinite(x: Any) -> Any:
        return math.isfinite(x)

    @staticmethod
    def zeros_like(x: Any) -> Any:
        return 0.0

    @staticmethod
    def sign(x: Any) -> Any:
        return 1.0 if x > 0 else -1.0 if x < 0 else 0.0


class ArrayOps:
    """numpy arrays of equal shape (one element per simulated vehicle)."""

    @staticmethod
    def where(cond: Any, a: Any, b: Any) -> Any:
        return np.where(cond, a, b)

    @staticmethod
    def clip(x: Any, lo: Any, hi: Any) -> Any:
        return np.clip(x, lo, hi)

    @staticmethod
    def maximum(a: Any, b: Any) -> Any:
        return np.maximum(a, b)

    @staticmethod
    def minimum(a: Any, b: Any) -> Any:
        return np.minimum(a, b)

    @staticmethod
    def isfinite(x: Any) -> Any:
        return np.isfinite(x)

    @staticmethod
    def zeros_like(x: Any) -> Any:
        return np.zeros_like(x)

    @staticmethod
    def sign(x: Any) -> Any:
        return np.sign(x)


Ops = ScalarOps | ArrayOps
SCALAR = ScalarOps()
ARRAY = ArrayOps()
