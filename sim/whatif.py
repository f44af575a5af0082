"""Closed-loop what-if of a ``rov-sim run`` log: the whole run re-simulated with changed parameters.

    rov-autopilot replay LOG.mcap --closed-loop --set NAME=VALUE [--set ...] [--out NEW.mcap]

(``autopilot/cli.py``, the composition root, hands ``replay ... --closed-loop`` to :func:`main`;
the arguments are those of ``rov-autopilot replay``, see :func:`autopilot.replay.build_parser`.)

Open-loop replay feeds the logged depths back, so it cannot show how the vehicle would have moved.
This re-runs the simulation: the same scenario (its trajectory, plant, sensor, disturbances and
faults), the same controller type, the logged initial parameter set, the same sensor-noise seed —
taken from the log's metadata (``scenario_toml`` when the log carries the scenario's text, else
``scenario_file``, else the shipped ``scenario``; ``controller``; ``seed``) — first with the logged
parameters, which must reproduce the log bit for bit (volts, measured and true depth at every
logged tick: otherwise the scenario file changed, or the seed is not the one used, and the what-if
would compare different runs), then with the ``--set`` changes, written to a new log
(default ``LOG-whatif.mcap`` next to LOG, never overwriting). Both runs' metrics are printed; the
new log reads like any run (``rov-sim report NEW.mcap``).

Exit status: 0 the what-if was run and written, 1 the log does not re-simulate exactly, 2 bad
input (not a ``rov-sim run`` log, missing scenario, bad ``--set``); errors are one line on stderr.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.log import Run, RunLogger
from autopilot.replay import UsageError, build_parser, load, parse_overrides, same_bits
from autopilot.vocabulary.topics import TOPIC_TICK, TOPIC_TRUTH
from sim import runner
from sim import scenario as scenario_mod
from sim.scenario import CONTROLLERS, Scenario

PROG = "rov-autopilot replay --closed-loop"
_CONTROLLER_NAMES = {v: k for k, v in CONTROLLERS.items()}


def scenario_of(run: Run) -> Scenario:
    """The scenario a ``rov-sim run`` log was made from (see the module docstring for the order)."""
    md = run.metadata
    if md.get("process") == "rov-autopilot" or TOPIC_TRUTH not in run.topics or "controller" not in md:
        raise UsageError(f"{run.path}: not a `rov-sim run` log (closed-loop what-if re-simulates those; this one "
                         f"is from {md.get('process') or 'another program'}: use open-loop --set)")
    try:
        if md.get("scenario_toml"):
            return scenario_mod.parse(str(md["scenario_toml"]), str(md.get("scenario_file") or run.path))
        source = str(md.get("scenario_file") or "")
        if source and Path(source).is_file():
            return scenario_mod.load(source)
        if md.get("scenario"):
            return scenario_mod.load(str(md["scenario"]))
    except scenario_mod.ScenarioError as exc:
        raise UsageError(f"{run.path}: its scenario: {exc}") from None
    raise UsageError(f"{run.path}: the log names no scenario that can be found "
                     f"(scenario_file {md.get('scenario_file')!r}, scenario {md.get('scenario')!r})")


def _first_difference(run: Run, trace: runner.Trace) -> str | None:
    """Where the re-simulated baseline departs from the log (None: identical at every logged tick)."""
    ticks, truth = run.topic(TOPIC_TICK), run.topic(TOPIC_TRUTH)
    n = len(ticks)
    if n > len(trace.t):
        return f"the log has {n} ticks, the scenario only {len(trace.t)}"
    # In causal order, so that at a tick where several differ the first named is the likely cause.
    pairs = [("depth_meas", ticks["depth_meas"], trace.depth_meas)]
    if len(truth) == n:
        pairs.append(("true depth z", truth["z"], trace.depth))
    pairs += [("volts1", ticks["volts1"], trace.volts1), ("volts2", ticks["volts2"], trace.volts2)]
    first: tuple[int, str, float, float] | None = None
    for name, logged, again in pairs:
        bad = np.flatnonzero(~same_bits(np.asarray(logged, dtype=float), again[:n]))
        if bad.size and (first is None or bad[0] < first[0]):
            i = int(bad[0])
            first = (i, name, float(logged[i]), float(again[i]))
    if first is None:
        return None
    i, name, logged_v, again_v = first
    return f"tick {i} (t = {float(trace.t[i]):g} s): {name} logged {logged_v!r}, re-simulated {again_v!r}"


def _free_path(path: Path) -> Path:
    if not path.exists():
        return path
    for k in range(1, 10_000):
        candidate = path.with_name(f"{path.stem}-{k}{path.suffix}")
        if not candidate.exists():
            return candidate
    raise UsageError(f"{path}: no free file name")


def whatif(run: Run, overrides: Mapping[str, float], out: Path) -> tuple[runner.RunResult, runner.RunResult]:
    """(baseline, what-if) runs; the what-if is logged to ``out``. Raises UsageError / MismatchError."""
    sc = scenario_of(run)
    md = run.metadata
    base_params = run.params.initial
    if not base_params:
        raise UsageError(f"{run.path}: no /params record: the run's parameters are unknown")
    controller = str(md.get("controller") or _CONTROLLER_NAMES.get(int(base_params["CTL_TYPE"]), sc.controller))
    if controller not in CONTROLLERS:
        raise UsageError(f"{run.path}: unknown controller {controller!r} in the metadata")
    try:
        seed = int(md["seed"]) if md.get("seed") not in (None, "") else sc.seed
    except (TypeError, ValueError):
        raise UsageError(f"{run.path}: seed {md.get('seed')!r} in the metadata is not an integer") from None

    baseline = runner.run(sc, controller, params=base_params, seed=seed)
    assert baseline.trace is not None
    diff = _first_difference(run, baseline.trace)
    if diff is not None:
        raise MismatchError(f"{run.path}: the scenario does not re-simulate this log (scenario file changed, "
                            f"or not the seed used?): first difference at {diff}")

    params = {**base_params, **overrides}
    new_controller = _CONTROLLER_NAMES.get(int(params["CTL_TYPE"]), controller)
    plant = md.get("plant_params") if isinstance(md.get("plant_params"), dict) else None
    extra: dict[str, Any] = {k: md[k] for k in ("scenario_file", "scenario_toml") if md.get(k)}
    extra.update({"controller": new_controller, "seed": seed, "whatif_of": str(run.path),
                  "whatif_set": dict(overrides), "process": "rov-autopilot replay --closed-loop"})
    logger = RunLogger(path=out, threaded=False, scenario=sc.name, plant_params=plant, metadata=extra)
    try:
        result = runner.run(sc, new_controller, params=params, seed=seed, logger=logger)
    finally:
        logger.close()
    return baseline, result


class MismatchError(Exception):
    """The log does not re-simulate exactly: exit status 1."""


def main(argv: Sequence[str] | None = None) -> int:
    """``rov-autopilot replay LOG.mcap --closed-loop --set NAME=VALUE ... [--out NEW.mcap]``."""
    try:
        args = build_parser(PROG).parse_args(list(sys.argv[1:] if argv is None else argv))
        run = load(args.log)
        if not args.set:
            raise UsageError("--closed-loop needs at least one --set NAME=VALUE (what to change)")
        overrides = parse_overrides(args.set, run.params.initial)
        if args.out is not None:
            if args.out.exists():
                raise UsageError(f"--out {args.out}: exists (a what-if never overwrites a log)")
            out = args.out
        else:
            out = _free_path(args.log.with_name(f"{args.log.stem}-whatif.mcap"))
        baseline, result = whatif(run, overrides, out)
    except UsageError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except MismatchError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 1
    from sim.cli import _metrics_lines  # the lines `rov-sim run` prints

    what = ", ".join(f"{k}={v:g}" for k, v in overrides.items())
    print(f"{args.log}: re-simulated exactly ({len(run.topic(TOPIC_TICK))} ticks); what-if {what}, closed loop:")
    print("  logged : " + _metrics_lines(baseline.controller, baseline.metrics).strip())
    print("  what-if: " + _metrics_lines(result.controller, result.metrics).strip())
    print(f"wrote {out}")
    return 0
