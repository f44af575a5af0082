"""Nyquist plot data and the Nyquist criterion Z = N + P for a loop L (section III.B).

The loops of the paper and of the ROV carry several integrators (plant, adaptation, PID), i.e.
poles on the stability boundary, s = 0 or z = 1. Computed eigenvalues put such a repeated pole at
±10⁻⁷ instead of 0, and ``control.nyquist_response`` then indents on the wrong side and reports
a count that contradicts the closed-loop poles. Here the contour is indented explicitly: every
open-loop pole within ε of the boundary point is passed on the stable side (ε is well below
the slowest closed-loop pole and far above the eigenvalue noise), P counts the open-loop poles outside
that contour, N the clockwise encirclements of −1 by L along it (argument principle, sampled
finely enough that 1 + L never turns more than 45° between samples), and Z = N + P the number of
closed-loop poles outside it. For a discrete loop the contour is the unit circle with the same
indentation around z = 1.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import control as ct
import numpy as np

from autopilot.stability.margins import _Response, frequency_grid

#: Largest turn of 1 + L between two samples of the contour before the interval is bisected.
_MAX_TURN = math.pi / 4
#: Largest step of L between samples, relative to 1 + |L| (keeps the plotted curve smooth).
_MAX_STEP = 0.03
_MAX_BISECT = 14


@dataclass(frozen=True, eq=False)
class NyquistData:
    """The Nyquist plot of L for ω > 0 and the criterion's counts."""

    omega: np.ndarray  #: rad/s, increasing, from the indentation to ∞ (continuous) or π/dt
    response: np.ndarray  #: L at those frequencies (the mirror image is its conjugate)
    encirclements: int  #: N, clockwise encirclements of −1 by the whole closed contour
    open_loop_unstable: int  #: P, open-loop poles outside the (indented) stability region
    boundary_poles: int  #: open-loop poles on the boundary (s = 0 / z = 1), passed by the indentation
    closed_loop_poles_unstable: int  #: closed-loop poles outside the region, from the eigenvalues
    dt: float | None

    @property
    def closed_loop_unstable(self) -> int:
        """Z = N + P: closed-loop poles outside the stability region according to the criterion."""
        return self.encirclements + self.open_loop_unstable

    @property
    def stable(self) -> bool:
        return self.closed_loop_unstable == 0

    @property
    def consistent(self) -> bool:
        """The criterion agrees with the closed-loop eigenvalues (a check of the whole computation)."""
        return self.closed_loop_unstable == self.closed_loop_poles_unstable


def _as_s(values: np.ndarray, dt: float | None) -> np.ndarray:
    if not dt:
        return values
    with np.errstate(all="ignore"):
        s = np.log(values.astype(complex)) / dt
    return np.where(np.isfinite(s), s, -1e300)


def _refine(f: Callable[[np.ndarray], np.ndarray], w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bisect (geometrically) every interval over which 1 + f turns by more than _MAX_TURN (what the
    encirclement count needs) or f moves by more than _MAX_STEP (what a smooth plot needs)."""
    vals = f(w)
    for _ in range(_MAX_BISECT):
        with np.errstate(all="ignore"):
            turn = np.abs(np.angle((1.0 + vals[1:]) / (1.0 + vals[:-1])))
            step = np.abs(vals[1:] - vals[:-1]) / (1.0 + np.minimum(np.abs(vals[1:]), np.abs(vals[:-1])))
        bad = np.nonzero(~((turn <= _MAX_TURN) & (step <= _MAX_STEP)))[0]
        if bad.size == 0:
            break
        mids = np.sqrt(w[bad] * w[bad + 1]) if w[0] > 0 else 0.5 * (w[bad] + w[bad + 1])
        w = np.insert(w, bad + 1, mids)
        vals = np.insert(vals, bad + 1, f(mids))
    return w, vals


def nyquist_data(loop: ct.StateSpace) -> NyquistData:
    """Nyquist response of a SISO loop and the counts N, P, Z of the Nyquist criterion."""
    resp = _Response(loop)
    dt = resp.dt
    a = resp.a
    d = resp.d
    one_plus_d = 1.0 + d
    ol = np.linalg.eigvals(a) if resp.n else np.zeros(0, dtype=complex)
    cl = np.linalg.eigvals(a - np.outer(resp.b, resp.c) / one_plus_d) if resp.n else np.zeros(0, dtype=complex)
    s_cl = _as_s(cl, dt)
    s_ol = _as_s(ol, dt)
    # ε: well below the slowest closed-loop pole, well above the noise of a repeated eigenvalue at
    # the boundary (≈ (10⁻¹⁶)^(1/k) relative for a k-fold pole, k ≤ 3 here).
    slowest = float(np.min(np.abs(s_cl))) if s_cl.size else 1.0
    finite = np.abs(s_ol[np.abs(s_ol) < 1e299])
    scale = float(finite.max()) if finite.size else 1.0
    eps = max(1e-3 * min(slowest, 1.0), 1e-6 * max(scale, 1.0))
    if dt:
        eps = min(eps, 0.1 / dt)
    on_boundary = np.abs(s_ol) < eps
    p = int(np.sum((s_ol.real > 0) & ~on_boundary))
    z_eig = int(np.sum(s_cl.real > 0))

    # Upper half of the contour: from the indentation's end (ε) to ∞ or to the Nyquist frequency.
    grid = frequency_grid(resp)
    w_top = math.pi / dt if dt else float(grid[-1])
    w = np.unique(np.concatenate([[eps], grid[grid > eps]]))
    if dt:
        w[-1] = w_top
    w, lw = _refine(resp, w)

    # Indentation around s = 0 (z = 1), on the stable side, from −90° to +90°.
    phi = np.linspace(-0.5 * math.pi, 0.5 * math.pi, 65)
    centre = 1.0 if dt else 0.0
    radius = (1.0 - math.exp(-eps * dt)) if dt else eps
    pts = centre + radius * np.exp(1j * phi)
    arc = np.array([_at(resp, x) for x in pts])
    # Closed contour: lower half (mirror) → indentation → upper half → (∞ arc: L → D, or z = −1).
    path = np.concatenate([np.conj(lw[::-1]), arc, lw, [d] if not dt else []])
    f = 1.0 + path
    f = f[np.isfinite(f)]
    f = np.append(f, f[0])  # close the contour
    winding = float(np.sum(np.angle(f[1:] / f[:-1]))) / (2.0 * math.pi)
    n_cw = -round(winding)
    return NyquistData(w, lw, n_cw, p, int(np.sum(on_boundary)), z_eig, dt)


def _at(resp: _Response, point: complex) -> complex:
    """L at an arbitrary complex point (s, or z for a discrete loop)."""
    if resp.n == 0:
        return complex(resp.d)
    x = np.linalg.solve(point * np.eye(resp.n) - resp.a, resp.b)
    return complex(resp.c @ x + resp.d)
