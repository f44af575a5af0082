"""Simulator speed: one paper-tracking run at 100 Hz, and a 1000-run batch.

    python bench/bench_sim.py [--runs 1000] [--scalar-runs 40] [--repeat 3]

Prints, for one run (same DepthController code as the autopilot, no logging): simulated seconds per
wall second for the bare loop and with the trace and metrics, and the per-tick cost of each part.
For the batch (extended controller, --vary mass=0.3,damping=0.3,buoyancy=0.3): wall time of the
vectorized batch in one process and split across 2 processes, and of one-run-at-a-time fanned out
to 2 processes (measured on --scalar-runs runs, scaled to --runs). Figures are the best of --repeat.
Targets (issue 3): ≥ 2000× real time for one run; ≤ 10 s for 1000 runs on 2 cores.
"""

from __future__ import annotations

import argparse
import os
import time

from autopilot.core.controller import ControlInputs, DepthController
from autopilot.core.trajectory import Trajectory
from sim import batch, runner, scenario


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def per_tick_parts(sc: scenario.Scenario, chunks: int = 10, ticks: int = 2000) -> dict[str, float]:
    """µs per tick of trajectory, controller and world (plant + sensor), best chunk of each."""
    world = runner.make_world(sc)
    world.reset(1)
    ctl = DepthController(sc.controller_params("extended"))
    traj = Trajectory(sc.waypoints)
    inp = ControlInputs(0.0, 0.0)
    h = ctl.dt
    clock = time.perf_counter
    best = {"trajectory": float("inf"), "controller": float("inf"), "plant+sensor": float("inf")}
    k = 0
    for _ in range(chunks):
        t_traj = t_ctl = t_world = 0.0
        for _ in range(ticks):
            a = clock()
            r, rd = traj.sample(k * h)
            b = clock()
            y = world.measure()
            c = clock()
            inp.depth, inp.ref, inp.ref_rate = y, r, rd
            out = ctl.step(inp)
            d = clock()
            world.step((out.volts1, out.volts2), h)
            e = clock()
            t_traj += b - a
            t_ctl += d - c
            t_world += (c - b) + (e - d)
            k += 1
        for key, value in (("trajectory", t_traj), ("controller", t_ctl), ("plant+sensor", t_world)):
            best[key] = min(best[key], value / ticks * 1e6)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--scalar-runs", type=int, default=40, help="runs actually timed for the scalar fan-out")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    sc = scenario.load("paper-tracking")
    load = os.getloadavg()[0]
    print(f"machine: {os.cpu_count()} CPUs, load average {load:.2f} at start (other work skews the figures); "
          f"scenario {sc.name}: {sc.duration_s:g} s at 100 Hz "
          f"({round(sc.duration_s * 100)} ticks), extended controller, no logging")

    bare = best(lambda: runner.run(sc, "extended", record=False), args.repeat)
    full = best(lambda: runner.run(sc, "extended"), args.repeat)
    print(f"one run, bare loop:            {bare:6.3f} s wall  → {sc.duration_s / bare:7.0f}× real time "
          f"({bare / (sc.duration_s * 100) * 1e6:.2f} µs per tick)")
    print(f"one run, with trace + metrics: {full:6.3f} s wall  → {sc.duration_s / full:7.0f}× real time")
    parts = per_tick_parts(sc)
    print("per tick: " + ", ".join(f"{k} {v:.2f} µs" for k, v in parts.items()) + " (target: 5 µs in all)")

    vary = batch.Variation.parse("mass=0.3,damping=0.3,buoyancy=0.3")
    n = args.runs
    scales, seeds = vary.draw(n, 1), list(range(1, n + 1))
    results = {}
    for label, kwargs in (("vectorized, 1 process", {"workers": 1}),
                          ("vectorized, 2 processes", {"workers": 2})):
        results[label] = best(lambda kw=kwargs: batch.run_batch(sc, "extended", scales, seeds, **kw),
                              max(1, args.repeat - 1))
    m = min(args.scalar_runs, n)
    sub = {k: v[:m] for k, v in scales.items()}
    t_scalar = best(lambda: batch.run_batch(sc, "extended", sub, seeds[:m], mode="scalar", workers=2), 1)
    results[f"one run at a time, 2 processes (timed on {m}, scaled)"] = t_scalar * n / m
    print(f"batch of {n} runs ({sc.duration_s:g} s each, {n * sc.duration_s / 3600:.0f} simulated hours), "
          f"target ≤ 10 s:")
    for label, wall in results.items():
        print(f"  {label:<52} {wall:7.2f} s  ({n * sc.duration_s / wall:9.0f}× real time)")
    fastest = min(results, key=lambda k: results[k])
    print(f"fastest: {fastest}; load average now {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
