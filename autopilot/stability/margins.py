"""Gain and phase margins of a loop transfer function L, continuous or discrete, from its state space.

Why not ``control.stability_margins`` alone: it converts to a transfer function and finds crossings
as roots of polynomials. That is fine for the low-order example of section III (the tests check
that both agree there), but the sampled ROV loop has a dozen poles clustered near z = 1, where
the polynomial coefficients lose all precision and python-control falls back to a coarse grid.
Here the frequency response is evaluated from the state space itself, (jωI − A)⁻¹ B solved per
frequency, on a grid that is dense around every lightly damped pole and zero; crossings are then
refined with Brent's method. Conventions are python-control's: GM = 1/|L(jω₁₈₀)| and PM =
180° + ∠L(jω_c) at the crossing closest to instability (smallest |log GM|, smallest |PM|), GM is
infinite when the phase never crosses −180° and PM infinite when |L| never crosses 1.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.linalg
import scipy.optimize

#: Grid points per decade of the base frequency grid.
_PER_DECADE = 60
#: Poles/zeros with a damping ratio below this get a dense local grid around their frequency.
_LIGHT_DAMPING = 0.3


@dataclass(frozen=True)
class Margins:
    """Stability margins of one loop (continuous when ``dt`` is None, else sampled at ``dt``)."""

    gm_db: float  #: gain margin, dB (inf: the phase never crosses −180°; < 0: gain must not drop)
    pm_deg: float  #: phase margin, degrees (inf: |L| never crosses 1)
    w_pc: float  #: phase-crossover frequency of the gain margin, rad/s (nan when none)
    w_gc: float  #: gain-crossover frequency of the phase margin, rad/s (nan when none)
    sm: float  #: stability margin min |1 + L| (distance of the Nyquist plot to −1)
    w_sm: float  #: frequency of the stability margin, rad/s
    stable: bool  #: closed loop 1/(1 + L) stable (from its eigenvalues, not from the margins)
    dt: float | None = None  #: sample time, s, of a discrete loop

    @property
    def has_phase_crossover(self) -> bool:
        return math.isfinite(self.gm_db)

    @property
    def has_gain_crossover(self) -> bool:
        return math.isfinite(self.pm_deg)


def closed_loop_stable(loop: ct.StateSpace) -> bool:
    """True when u = −L u + r is stable: eig(A − B (1 + D)⁻¹ C) in the open left half plane / unit disk."""
    a, b, c, d = (np.asarray(m, dtype=float) for m in (loop.A, loop.B, loop.C, loop.D))
    one_plus_d = 1.0 + float(d[0, 0])
    if abs(one_plus_d) < 1e-12:
        return False  # 1 + L(∞) = 0: the loop is not well posed
    if a.size == 0:
        return True
    poles = np.linalg.eigvals(a - (b @ c) / one_plus_d)
    if not np.all(np.isfinite(poles)):
        return False
    # A pole on the boundary (an integrator) is not asymptotically stable, and rounding in the model's
    # coefficients (e.g. A = A_m + b k_mᵀ) can move it by ~1e-17 to either side: decide with a margin.
    tol = 1e-9
    if loop.isdtime(strict=True):
        return bool(np.max(np.abs(poles)) < 1.0 - tol)
    return bool(np.max(poles.real) < -tol * max(1.0, float(np.max(np.abs(poles)))))


class _Response:
    """L evaluated on the imaginary axis (continuous) or the unit circle (discrete), in rad/s."""

    def __init__(self, loop: ct.StateSpace) -> None:
        self.a = np.asarray(loop.A, dtype=float)
        self.b = np.asarray(loop.B, dtype=float)[:, 0]
        self.c = np.asarray(loop.C, dtype=float)[0, :]
        self.d = float(np.asarray(loop.D, dtype=float)[0, 0])
        self.dt: float | None = float(loop.dt) if loop.isdtime(strict=True) else None
        self.n = self.a.shape[0]

    def points(self, w: np.ndarray) -> np.ndarray:
        return np.exp(1j * w * self.dt) if self.dt else 1j * w

    def __call__(self, w: np.ndarray) -> np.ndarray:
        w = np.atleast_1d(np.asarray(w, dtype=float))
        if self.n == 0:
            return np.full(w.shape, self.d, dtype=complex)
        s = self.points(w)
        m = s[:, None, None] * np.eye(self.n) - self.a
        x = np.linalg.solve(m, np.broadcast_to(self.b, (len(w), self.n))[..., None])[..., 0]
        return x @ self.c + self.d

    def one(self, w: float) -> complex:
        return complex(self(np.array([w]))[0])

    def natural(self) -> np.ndarray:
        """Poles and zeros of L as continuous-time equivalents s (for a discrete loop, ln z / dt)."""
        pts = [np.linalg.eigvals(self.a)] if self.n else []
        if self.n:
            # Transmission zeros: finite generalized eigenvalues of the pencil [[A, B], [C, D]].
            top = np.hstack([self.a, self.b[:, None]])
            bottom = np.hstack([self.c[None, :], [[self.d]]])
            e = np.zeros((self.n + 1, self.n + 1))
            e[: self.n, : self.n] = np.eye(self.n)
            with np.errstate(all="ignore"):
                zeros = scipy.linalg.eigvals(np.vstack([top, bottom]), e)
            pts.append(zeros[np.isfinite(zeros)])
        if not pts:
            return np.zeros(0, dtype=complex)
        s = np.concatenate(pts)
        if self.dt:
            s = s[np.abs(s) > 1e-300]
            with np.errstate(all="ignore"):
                s = np.log(s.astype(complex)) / self.dt
        return s[np.isfinite(s)]


def frequency_grid(resp: _Response) -> np.ndarray:
    """Log grid covering every pole and zero, refined around the lightly damped ones."""
    s = resp.natural()
    mags = np.abs(s)
    w_top = math.pi / resp.dt if resp.dt else None
    # Integrators sit at s = 0 (z = 1) up to eigenvalue noise; they set no frequency of interest.
    nonzero = mags[mags > 1e-6 * mags.max()] if mags.size else mags
    lo = float(nonzero.min()) / 100.0 if nonzero.size else 1e-3
    hi = float(nonzero.max()) * 100.0 if nonzero.size else 1e3
    if w_top is not None:
        hi = w_top
        lo = min(lo, w_top / 1e4)
    lo = max(lo, 1e-6 * hi)
    n = max(int(_PER_DECADE * math.log10(hi / lo)), 50)
    parts = [np.logspace(math.log10(lo), math.log10(hi), n)]
    for p in s:
        w0, sigma = abs(p.imag), abs(p.real)
        if w0 > lo and sigma < _LIGHT_DAMPING * abs(p):
            width = max(8.0 * sigma, 1e-6 * w0)
            parts.append(np.linspace(max(w0 - width, lo), min(w0 + width, hi), 41))
    w = np.unique(np.concatenate(parts))
    return w[(w >= lo) & (w <= hi)]


def _roots(f: Callable[[float], float], w: np.ndarray, vals: np.ndarray) -> list[float]:
    """Brent-refined roots of f on each grid interval where ``vals`` changes sign."""
    out: list[float] = []
    sign = np.sign(vals)
    for i in np.nonzero(sign[:-1] * sign[1:] < 0)[0]:
        try:
            out.append(scipy.optimize.brentq(f, w[i], w[i + 1], xtol=1e-12 * w[i], rtol=1e-12))
        except (ValueError, RuntimeError):
            continue
    out += [float(w[i]) for i in np.nonzero(vals == 0.0)[0]]
    return out


def loop_margins(loop: ct.StateSpace) -> Margins:
    """GM, PM, crossovers and stability margin of a SISO loop L (negative feedback: 1 + L)."""
    resp = _Response(loop)
    stable = closed_loop_stable(loop)
    nan = float("nan")
    try:
        w = frequency_grid(resp)
        with np.errstate(all="ignore"):
            lw = resp(w)
        ok = np.isfinite(lw)
        w, lw = w[ok], lw[ok]
        if w.size < 2:
            raise np.linalg.LinAlgError("no finite frequency response")
        # Phase crossovers: Im L = 0 with Re L < 0. The Nyquist frequency of a sampled loop is one
        # whenever L(−1) < 0 (L is real there), so keep the exact end point.
        im = lw.imag.copy()
        if resp.dt:
            im[-1] = 0.0 if abs(im[-1]) <= 1e-9 * abs(lw[-1]) else im[-1]
        w180 = [x for x in _roots(lambda x: resp.one(x).imag, w, im) if resp.one(x).real < 0.0]
        # Gain crossovers: |L| = 1.
        with np.errstate(divide="ignore"):
            logmag = np.log(np.abs(lw))
        wc = _roots(lambda x: math.log(abs(resp.one(x))), w, logmag)
        # Stability margin: the closest approach of L to −1.
        dist = np.abs(1.0 + lw)
        i = int(np.argmin(dist))
        lo_w, hi_w = w[max(i - 1, 0)], w[min(i + 1, len(w) - 1)]
        if hi_w > lo_w:
            best = scipy.optimize.minimize_scalar(lambda x: abs(1.0 + resp.one(x)), bounds=(lo_w, hi_w),
                                                  method="bounded", options={"xatol": 1e-9 * hi_w})
            w_sm, sm = float(best.x), float(best.fun)
            if sm > dist[i]:
                w_sm, sm = float(w[i]), float(dist[i])
        else:
            w_sm, sm = float(w[i]), float(dist[i])
    except (np.linalg.LinAlgError, ValueError, FloatingPointError):
        return Margins(nan, nan, nan, nan, nan, nan, stable, resp.dt)

    gm_db, w_pc = math.inf, nan
    if w180:
        gains = [-20.0 * math.log10(abs(resp.one(x))) for x in w180]
        k = int(np.argmin(np.abs(gains)))
        gm_db, w_pc = gains[k], w180[k]
    pm_deg, w_gc = math.inf, nan
    if wc:
        pms = [float(np.remainder(np.angle(resp.one(x), deg=True), 360.0) - 180.0) for x in wc]
        k = int(np.argmin(np.abs(pms)))
        pm_deg, w_gc = pms[k], wc[k]
    return Margins(gm_db, pm_deg, w_pc, w_gc, sm, w_sm, stable, resp.dt)
