"""Drift of θ̂, σ̂ in a still-water depth hold: its cause and its effect (docs/controller-discrete.md).

    python bench/bench_drift.py [--runs 16] [--hold 300] [--quick]

Not a speed benchmark: it prints the measurements behind the "Drift of θ̂, σ̂ in a long hold" section.

1. Cause. The shipped ``step`` scenario (surface → 0.5 m, then hold), ``--runs`` vehicles at once on
   the batch simulator (the same plant, sensor and DepthController code as ``rov-sim run``), each with
   its own sensor-noise seed. For each variant: the drift rate of θ̂ and σ̂ (slope of a straight-line
   fit over the hold after t = 30 s, per hour, mean ± standard error over the runs), the total
   estimated force θ̂‖η‖∞ + σ̂, and the rms depth error. Variants: sensor noise (off, halved, doubled),
   adaptation law (implicit / explicit Euler) and Γ, and where the regressor n = ‖η‖∞ comes from (the
   observer as in the paper; the true state; the reference; the last tick's; the raw reading), and the
   hold depth. The regressor variants swap n inside the adaptation step only (an experiment, not a
   controller option).
2. Consequence. A 0.5 → 1.0 m step (at WP_RATE_MAX) and a 0.5 → 2.0 m step after θ̂ was put at 10, 19
   and 20 (the bound) along the drift direction (σ̂ moved by −0.5 times as much, so θ̂·0.5 + σ̂ is
   unchanged: the state hours of drift leave, since nothing else in the controller depends on θ̂, σ̂
   but through θ̂n + σ̂), against a fresh start on the same sensor noise.
3. The real thing (``--real-hours``, one vehicle on floats): a hold of that many hours at 0.5 m, then
   the 0.5 → 1.0 m step, against the same step after a 10-minute hold (other noise: compare the figures
   with the spread between seeds, not bit for bit). About 8 s of wall time per simulated hour.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from autopilot.core.controller import ControlInputs, DepthController
from autopilot.core.l1 import L1Adaptive
from autopilot.core.ops import ARRAY
from autopilot.core.trajectory import Trajectory
from sim import scenario
from sim.runner import make_world

HOLD = 0.5  # m, the step scenario's depth


class _SwappedRegressor(L1Adaptive):
    """The L1 part with the regressor n of the adaptation step taken from elsewhere (experiment only)."""

    n_ext: Any = None  # set by the loop before each tick; None: the observer's ‖η‖∞
    lag = False  # use the previous tick's observer ‖η‖∞
    _n_prev: Any = None

    def _adapt(self, z: Any, w: Any, n: Any) -> Any:
        if self.lag:
            n, self._n_prev = (n if self._n_prev is None else self._n_prev), n
        elif self.n_ext is not None:
            n = self.n_ext
        return super()._adapt(z, w, n)


def _scenario(hold_s: float, sensor: str = "", change_to: float | None = None,
              depth: float = HOLD) -> scenario.Scenario:
    change = (f"[[trajectory.waypoint]]\ndepth_m = {change_to}\nrate_m_s = 0.5\nhold_s = 40.0\n"
              if change_to is not None else "")
    return scenario.parse(f"""
duration_s = {hold_s + 1.0 + (42.0 + abs(change_to - HOLD) * 2 if change_to is not None else 0.0)}
seed = 4
controller = "extended"
[trajectory]
start_depth_m = 0.0
[[trajectory.waypoint]]
depth_m = {depth}
rate_m_s = 0.5
hold_s = {hold_s}
{change}
{"[sensor]" if sensor else ""}
{sensor}
""", "drift.toml")


def _fly(sc: scenario.Scenario, seeds: list[int], params: Mapping[str, float] | None = None,
         regressor: str = "observer", put_at: float | None = None,
         put_theta: np.ndarray | None = None) -> dict[str, np.ndarray]:
    n = len(seeds)
    p = sc.controller_params()
    p.update(params or {})
    ctl = DepthController(p, ops=ARRAY)
    swapped = _SwappedRegressor(ctl.l1.design, ctl.dt, ARRAY)
    if regressor != "observer":
        swapped.lag = regressor == "last tick"
        ctl.l1 = swapped
    ctl.reset(np.zeros(n))
    h = ctl.dt
    n_ticks = round(sc.duration_s / h)
    traj = Trajectory(sc.waypoints, sc.start_depth_m)
    world = make_world(sc, ops=ARRAY, n=n)
    world.reset(seeds)
    plant = world.plant
    inp = ControlInputs(np.zeros(n), 0.0)
    rec = {k: np.empty((n_ticks, n)) for k in ("z", "r", "force", "theta", "sigma", "n", "total")}
    held = np.zeros(n)
    for k in range(n_ticks):
        t = k * h
        if put_at is not None and put_theta is not None and abs(t - put_at) < h / 2:
            d = np.where(np.isnan(put_theta), 0.0, put_theta - ctl.l1.theta)
            ctl.l1.theta, ctl.l1.sigma = ctl.l1.theta + d, ctl.l1.sigma - HOLD * d
        y = world.measure()
        r, rd = traj.sample(t)
        inp.depth, inp.ref, inp.ref_rate = y, r, rd
        if regressor == "true state":
            swapped.n_ext = np.maximum(abs(plant.z), abs(plant.w))
        elif regressor == "reference":
            swapped.n_ext = np.full(n, max(abs(r), abs(rd)))
        elif regressor == "raw reading":
            held = np.where(np.isfinite(y), np.abs(y), held)
            swapped.n_ext = held
        out = ctl.step(inp)
        rec["z"][k], rec["r"][k], rec["force"][k] = plant.z, r, out.force
        rec["theta"][k], rec["sigma"][k] = out.theta_hat, out.sigma_hat
        rec["n"][k] = np.maximum(abs(out.z_obs), abs(out.w_obs))
        rec["total"][k] = out.theta_hat * rec["n"][k] + out.sigma_hat
        world.step((out.volts1, out.volts2), h)
    rec["t"] = np.arange(n_ticks) * h
    return rec


CAUSES: list[tuple[str, dict[str, Any]]] = [
    ("shipped: 1.5 mm noise, 1 mm steps, implicit, Γ=1e4", {}),
    ("sensor without noise or quantization", {"sensor": "noise_m = 0.0\nresolution_m = 0.0"}),
    ("sensor 0.75 mm noise, no quantization", {"sensor": "noise_m = 0.00075\nresolution_m = 0.0"}),
    ("sensor 1.5 mm noise, no quantization", {"sensor": "resolution_m = 0.0"}),
    ("sensor 3 mm noise, no quantization", {"sensor": "noise_m = 0.003\nresolution_m = 0.0"}),
    ("quantization only (1 mm steps)", {"sensor": "noise_m = 0.0"}),
    ("explicit Euler law, Γ=1e3", {"params": {"L1_ADAPT_METH": 0, "L1_GAMMA": 1e3}}),
    ("implicit law, Γ=1e3", {"params": {"L1_GAMMA": 1e3}}),
    ("implicit law, Γ=1e5", {"params": {"L1_GAMMA": 1e5}}),
    ("regressor from the true state", {"regressor": "true state"}),
    ("regressor from the reference max(|r|,|ṙ|)", {"regressor": "reference"}),
    ("regressor from the last tick's ‖η‖∞", {"regressor": "last tick"}),
    ("regressor from the raw reading |y|", {"regressor": "raw reading"}),
    ("hold at 0.25 m", {"depth": 0.25}),
    ("hold at 1 m", {"depth": 1.0}),
    ("hold at 2 m", {"depth": 2.0}),
    ("hold at 5 m", {"depth": 5.0}),
]
QUICK_CAUSES = (0, 1, 4, 6, 10)


def cause(runs: int, hold_s: float, quick: bool) -> None:
    print(f"1. drift in a {hold_s:g} s hold at {HOLD} m (unless said), {runs} runs each (fit after t = 30 s)")
    seeds = list(range(100, 100 + runs))
    for i, (name, kw) in enumerate(CAUSES):
        if quick and i not in QUICK_CAUSES:
            continue
        sc = _scenario(hold_s, kw.get("sensor", ""), depth=kw.get("depth", HOLD))
        rec = _fly(sc, seeds, kw.get("params"), kw.get("regressor", "observer"))
        m = rec["t"] >= 30.0
        t = rec["t"][m]
        th = np.polyfit(t, rec["theta"][m], 1)[0] * 3600.0
        sg = np.polyfit(t, rec["sigma"][m], 1)[0] * 3600.0
        e = rec["z"][m] - rec["r"][m]
        print(f"   {name:48s} dθ̂/dt {th.mean():+7.2f} ± {th.std(ddof=1) / np.sqrt(runs):.2f} /h   "
              f"dσ̂/dt {sg.mean():+7.2f} /h   θ̂‖η‖∞+σ̂ {rec['total'][m].mean():+.3f} N   "
              f"rms e {100 * np.sqrt((e ** 2).mean()):.3f} cm", flush=True)


def consequence(quick: bool) -> None:
    thetas = np.array([np.nan, 10.0, 19.0, 20.0])
    print("2. a depth change after θ̂ was put at 10, 19, 20 (bound) along the drift, vs fresh (same noise)")
    for target in (1.0,) if quick else (1.0, 2.0):
        sc = _scenario(90.0, change_to=target)
        rec = _fly(sc, [7] * len(thetas), put_at=30.0, put_theta=thetas)
        t = rec["t"]
        chg = t >= 91.0
        after = t >= 30.0
        print(f"   step {HOLD} → {target} m at 0.5 m/s:")
        for j, th in enumerate(thetas):
            z, e, f = rec["z"][:, j], rec["z"][:, j] - rec["r"][:, j], rec["force"][:, j]
            label = "fresh" if j == 0 else f"θ̂ put at {th:g}"
            print(f"     {label:14s} overshoot {100 * (z[chg].max() - target):5.2f} cm  "
                  f"rms e {100 * np.sqrt((e[chg] ** 2).mean()):5.3f} cm  peak |F| {abs(f[chg]).max():5.2f} N  "
                  f"max|z − z_fresh| {100 * abs(z[after] - rec['z'][after, 0]).max():6.3f} cm  "
                  f"max|F − F_fresh| {abs(rec['force'][after, j] - rec['force'][after, 0]).max():5.2f} N  "
                  f"θ̂ max {rec['theta'][after, j].max():6.2f}, at the end {rec['theta'][-1, j]:6.2f}", flush=True)


def real_hold(hours: float, seeds: list[int]) -> None:
    print(f"3. a real {hours:g} h hold at {HOLD} m, then a step {HOLD} → 1.0 m at 0.5 m/s (one vehicle, floats)")
    for hold_s in (600.0, hours * 3600.0):
        for seed in seeds:
            sc = _scenario(hold_s, change_to=1.0)
            ctl = DepthController(sc.controller_params())
            h = ctl.dt
            n_ticks = round(sc.duration_s / h)
            traj = Trajectory(sc.waypoints, sc.start_depth_m)
            world = make_world(sc)
            world.reset(seed)
            inp = ControlInputs(0.0, 0.0)
            t_step = hold_s + 1.0
            k_keep = round((t_step - 60.0) / h)
            kept, theta_max = [], -np.inf
            for k in range(n_ticks):
                inp.depth = world.measure()
                inp.ref, inp.ref_rate = traj.sample(k * h)
                out = ctl.step(inp)
                theta_max = max(theta_max, out.theta_hat)
                if k >= k_keep:
                    n_eta = max(abs(out.z_obs), abs(out.w_obs))
                    kept.append((k * h, world.plant.z, inp.ref, out.force, out.theta_hat, out.sigma_hat,
                                 out.theta_hat * n_eta + out.sigma_hat))
                world.step((out.volts1, out.volts2), h)
            t, z, r, f, th, sg, tot = np.array(kept).T
            pre, chg = t < t_step, t >= t_step
            e = z - r
            print(f"   hold {hold_s / 3600:5.2f} h, seed {seed}: before the step θ̂ {th[pre].mean():6.2f} "
                  f"(max over the hold {theta_max:5.2f}) σ̂ {sg[pre].mean():6.2f} θ̂‖η‖∞+σ̂ {tot[pre].mean():+.3f} N | "
                  f"step: overshoot {100 * (z[chg].max() - 1.0):.2f} cm  "
                  f"rms e {100 * np.sqrt((e[chg] ** 2).mean()):.3f} cm  peak |F| {abs(f[chg]).max():.2f} N", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=16, help="runs (sensor-noise seeds) per variant")
    ap.add_argument("--hold", type=float, default=300.0, help="hold length, s")
    ap.add_argument("--quick", action="store_true", help="fewer variants")
    ap.add_argument("--real-hours", type=float, default=8.0, help="length of the real hold (0: skip it)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    cause(args.runs, args.hold, args.quick)
    consequence(args.quick)
    if args.real_hours > 0:
        real_hold(args.real_hours, [7, 8])
    print(f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
