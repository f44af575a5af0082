"""``rov-sim``: headless mission runs of the SITL, batches and comparisons.

    rov-sim scenarios
    rov-sim run SCENARIO --controller pid|l1|extended --out DIR [--json] [--no-log]
    rov-sim compare SCENARIO [--out DIR] [--json]
    rov-sim batch SCENARIO --runs N --vary mass=0.3,damping=0.3,buoyancy=0.3 --seed S --out DIR
    rov-sim report LOG.mcap [--out DIR]     metrics and figures from any log (sim.logtools)
    rov-sim identify LOG.mcap [--out DIR]   heave model from a logged dive (sim.identify)
    rov-sim tune SCENARIO [--budget N] [--scheduler ADDRESS] [--out DIR]   robust gains (sim.tune)
    rov-sim export LOG.mcap --csv DIR       the log's signals as CSV, one file per topic
    rov-sim ardusub --link URL [--link URL …] [--speedup K] [--seed N] [--log-dir DIR]
                                            an ArduSub flight-controller emulator (docs/ardusub-emulator.md)

SCENARIO is a shipped scenario's name (``rov-sim scenarios``) or a path to a TOML file. Errors are
reported as one line on stderr with a non-zero exit status (2 for bad usage or input, 1 otherwise).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

from autopilot.vocabulary import params as vocab

if TYPE_CHECKING:
    from sim import scenario as scenario_mod

# sim.scenario (the plant, numpy) is imported by the commands that use it, not with this module:
# `rov-sim report` and `export` need none of it (sim.log_cli).

CONTROLLER_NAMES = ("pid", "l1", "extended")


class CliError(Exception):
    """An error for the user: printed as one line, exit status ``code``."""

    def __init__(self, message: str, code: int = 2) -> None:
        super().__init__(message)
        self.code = code


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise CliError(f"{self.prog}: {message}")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="rov-sim", description="Headless SITL runs of the extended-L1 depth controller.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    sub.add_parser("scenarios", help="list the shipped scenarios")
    # Listed for --help; main() hands these to sim.logtools before parsing.
    sub.add_parser("report", help="metrics and Fig. 7/8-style figures from any log: report LOG.mcap [--out DIR]")
    sub.add_parser("export", help="a log's signals as CSV, one file per topic: export LOG.mcap --csv DIR")

    def common(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("scenario", help="shipped scenario name or path to a .toml file")
        sp.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override a controller parameter (repeatable)")
        sp.add_argument("--seed", type=int, help="sensor-noise seed (default: the scenario's)")

    r = sub.add_parser("run", help="run one scenario with one controller")
    common(r)
    r.add_argument("--controller", choices=CONTROLLER_NAMES, help="default: the scenario's")
    r.add_argument("--out", type=Path, help="output directory (default: sim-out/SCENARIO-CONTROLLER)")
    r.add_argument("--json", action="store_true", help="also print the metrics as JSON")
    r.add_argument("--no-log", action="store_true", help="do not write DIR/run.mcap")
    r.add_argument("--realtime", type=float, metavar="FACTOR",
                   help="pace the run at FACTOR × real time (1 = wall clock)")

    c = sub.add_parser("compare", help="run all three controllers and overlay them (Fig. 7)")
    common(c)
    c.add_argument("--out", type=Path, help="output directory (default: sim-out/SCENARIO-compare)")
    c.add_argument("--json", action="store_true", help="also print the metrics as JSON")

    b = sub.add_parser("batch", help="many runs with randomized plants; percentiles per controller")
    b.add_argument("scenario", help="shipped scenario name or path to a .toml file")
    b.add_argument("--runs", type=int, required=True, help="runs per controller")
    b.add_argument("--vary", default="mass=0.3,damping=0.3,buoyancy=0.3",
                   help="relative uniform variations, NAME=FRACTION,… (mass, damping, buoyancy)")
    b.add_argument("--seed", type=int, default=1, help="seed of the plant draws; run i has sensor seed S + i")
    b.add_argument("--out", type=Path, help="output directory (default: sim-out/SCENARIO-batch)")
    b.add_argument("--controller", action="append", choices=CONTROLLER_NAMES,
                   help="controller(s) to run (repeatable; default: all three)")
    b.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a controller parameter (repeatable)")
    b.add_argument("--mode", choices=("vectorized", "scalar"), default="vectorized",
                   help="numpy arrays of runs (default) or one run at a time")
    b.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                   help="worker processes (default: min(2, CPUs))")
    b.add_argument("--decimate", type=int, default=5, help="metrics from every N-th tick (default 5 = 20 Hz)")
    b.add_argument("--engine", choices=("dask", "processes"), default="dask",
                   help="dask: chunks on a local Dask cluster of --workers processes or on --scheduler (default); "
                        "processes: the batch split across --workers forked processes")
    b.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://HOST:8786")
    b.add_argument("--chunk", type=int, default=100, help="runs per Dask task (default 100; fixes the result)")

    from sim import analysis_cli

    analysis_cli.add_parsers(sub)

    a = sub.add_parser("ardusub", help="an ArduSub flight-controller emulator over a BlueROV2-like heave plant")
    a.add_argument("--link", action="append", default=[], metavar="URL",
                   help="MAVLink endpoint, repeatable (udpin:, udpout:, tcpin:, tcp:, serial; "
                        "default udpout:127.0.0.1:14550)")
    a.add_argument("--speedup", type=float, default=1.0, help="emulated time per wall second (default 1: real time)")
    a.add_argument("--seed", type=int, default=0, help="sensor-noise seed (default 0)")
    a.add_argument("--sysid", type=int, default=1, help="the flight controller's system id (default 1)")
    a.add_argument("--log-dir", type=Path, help="write the emulator's truth (true depth, thrust) to an MCAP file here")
    a.add_argument("--start-depth", type=float, default=0.0, help="true depth at boot, m (default 0: at the surface)")
    a.add_argument("--duration", type=float, help="stop after this many emulated seconds (default: until SIGINT)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("report", "export"):
        from sim import log_cli

        if argv[0] == "report":
            return log_cli.report_main(argv[1:])
        return log_cli.export_main(argv[1:])
    from sim import scenario as scenario_mod

    try:
        args = _parser().parse_args(argv)
        from sim import analysis_cli

        return {"scenarios": _cmd_scenarios, "run": _cmd_run, "compare": _cmd_compare,
                "batch": _cmd_batch, "ardusub": _cmd_ardusub, "identify": analysis_cli.cmd_identify,
                "tune": analysis_cli.cmd_tune}[args.command](args)
    except CliError as exc:
        print(f"rov-sim: error: {exc}" if not str(exc).startswith("rov-sim") else str(exc), file=sys.stderr)
        return exc.code
    except scenario_mod.ScenarioError as exc:
        print(f"rov-sim: error: {exc}", file=sys.stderr)
        return 2
    except (OSError, ValueError) as exc:
        print(f"rov-sim: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("rov-sim: interrupted", file=sys.stderr)
        return 130


# --- helpers ----------------------------------------------------------------------------------

def _overrides(items: Sequence[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep:
            raise CliError(f"--set {item!r}: expected NAME=VALUE")
        if name == "CTL_TYPE":
            raise CliError("--set CTL_TYPE: choose the controller with --controller")
        try:
            out[name] = vocab.parse_value_for(name, text)
        except vocab.ParamError as exc:
            raise CliError(f"--set {exc}") from None
    merged = vocab.defaults()
    merged.update(out)
    for err in vocab.validate_set(merged):
        raise CliError(f"--set {err}")
    return out


def _jsonable(value: Any) -> Any:
    """Metrics → JSON: numpy scalars to floats, NaN and infinities to null."""
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (int, float)) or hasattr(value, "item"):
        f = float(value)
        return f if math.isfinite(f) else None
    return value


def _metrics_json(metrics: dict[str, Any]) -> dict[str, Any]:
    from sim.metrics import METRIC_KEYS

    return {k: _jsonable(metrics[k]) for k in METRIC_KEYS}


def _write_json(path: Path, data: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    os.replace(tmp, path)


def _out_dir(args: argparse.Namespace, sc: scenario_mod.Scenario, suffix: str) -> Path:
    out = args.out if args.out is not None else Path("sim-out") / f"{sc.name}-{suffix}"
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    return out


def _fmt(x: Any, scale: float = 1.0, digits: int = 2) -> str:
    return "—" if x is None or not math.isfinite(float(x)) else f"{float(x) * scale:.{digits}f}"


def _metrics_lines(controller: str, m: dict[str, Any]) -> str:
    recs = m["recoveries"]
    rec_txt = ""
    if recs:
        vals = [r["recovery_s"] for r in recs]
        finite = [v for v in vals if math.isfinite(v)]
        mean = sum(finite) / len(finite) if len(finite) == len(vals) else math.nan
        rec_txt = (f", recoveries {len(vals)}: mean {_fmt(mean, digits=1)} s, "
                   f"worst {_fmt(max(vals) if len(finite) == len(vals) else math.nan, digits=1)} s")
    return (f"{controller:>9}: settling {_fmt(m['settling_time_s'], digits=1)} s, "
            f"overshoot {_fmt(m['overshoot_m'], 100)} cm, rms {_fmt(m['rms_error_m'], 100)} cm, "
            f"rms on ramps {_fmt(m['rms_error_ramps_m'], 100)} cm, max {_fmt(m['max_error_m'], 100)} cm, "
            f"lag {_fmt(m['lag_s'])} s, holding thrust {_fmt(m['holding_thrust_n'])} N{rec_txt} "
            f"[{m['sim_s']:g} s simulated in {m['wall_s']:.2f} s]")


# --- commands ---------------------------------------------------------------------------------

def _cmd_scenarios(args: argparse.Namespace) -> int:
    from sim import scenario as scenario_mod

    for name, path in scenario_mod.shipped().items():
        try:
            sc = scenario_mod.load(str(path))
            print(f"{name:<20} {sc.duration_s:>6g} s  {sc.description}")
        except scenario_mod.ScenarioError as exc:
            print(f"{name:<20} (broken: {exc})")
    return 0


def _open_logger(out: Path, sc: scenario_mod.Scenario, controller: str, seed: int) -> Any:
    from autopilot.log import RunLogger

    path = out / "run.mcap"
    if path.exists():
        path.unlink()
    return RunLogger(path=path, threaded=False, scenario=sc.name,
                     plant_params={**asdict(sc.vehicle), **{f"sensor_{k}": v for k, v in asdict(sc.sensor).items()}},
                     metadata={"controller": controller, "scenario_file": sc.source, "seed": seed,
                               "scenario_toml": Path(sc.source).read_text(encoding="utf-8")})


def _cmd_run(args: argparse.Namespace) -> int:
    from sim import report, runner
    from sim import scenario as scenario_mod

    sc = scenario_mod.load(args.scenario)
    params = _overrides(args.set)
    controller = args.controller or sc.controller
    if args.realtime is not None and not args.realtime > 0.0:
        raise CliError("--realtime: FACTOR must be > 0")
    out = _out_dir(args, sc, controller)
    seed = args.seed if args.seed is not None else sc.seed
    logger = None if args.no_log else _open_logger(out, sc, controller, seed)
    try:
        res = runner.run(sc, controller, params=params, logger=logger, realtime=args.realtime, seed=args.seed)
    finally:
        if logger is not None:
            logger.close()
    data = _metrics_json(res.metrics)
    _write_json(out / "metrics.json", data)
    png = report.run_report(res, out / "report.png")
    print(_metrics_lines(controller, res.metrics))
    written = [str(out / "metrics.json"), str(png)] + ([str(out / "run.mcap")] if logger is not None else [])
    print("wrote " + ", ".join(written))
    if args.json:
        print(json.dumps(data, indent=2))
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from sim import report, runner
    from sim import scenario as scenario_mod

    sc = scenario_mod.load(args.scenario)
    params = _overrides(args.set)
    out = _out_dir(args, sc, "compare")
    results = [runner.run(sc, c, params=params, seed=args.seed) for c in CONTROLLER_NAMES]
    data = {r.controller: _metrics_json(r.metrics) for r in results}
    _write_json(out / "metrics.json", data)
    png = report.compare_report(results, out / "compare.png")
    for r in results:
        print(_metrics_lines(r.controller, r.metrics))
    print(f"wrote {out / 'metrics.json'}, {png}")
    if args.json:
        print(json.dumps(data, indent=2))
    return 0


class _ProgressBar:
    """A one-line progress bar on stderr (redrawn in place on a terminal, in steps otherwise)."""

    def __init__(self, label: str, width: int = 30) -> None:
        self.label, self.width = label, width
        self.t0 = time.perf_counter()
        self.tty = sys.stderr.isatty()
        self._last = -1

    def __call__(self, fraction: float) -> None:
        pct = int(100 * min(max(fraction, 0.0), 1.0))
        if pct == self._last or (not self.tty and pct % 25 and pct != 100):
            return
        self._last = pct
        filled = self.width * pct // 100
        line = (f"{self.label} [{'#' * filled}{'.' * (self.width - filled)}] {pct:3d}% "
                f"{time.perf_counter() - self.t0:6.1f} s")
        print(("\r" + line) if self.tty else line, end="" if self.tty else "\n", file=sys.stderr, flush=True)

    def done(self) -> None:
        if self.tty:
            print(file=sys.stderr, flush=True)


def _cmd_batch(args: argparse.Namespace) -> int:
    from sim import batch
    from sim import scenario as scenario_mod

    sc = scenario_mod.load(args.scenario)
    params = _overrides(args.set)
    if args.runs < 1:
        raise CliError("--runs must be ≥ 1")
    if args.workers < 1:
        raise CliError("--workers must be ≥ 1")
    if args.decimate < 1:
        raise CliError("--decimate must be ≥ 1")
    if args.seed < 0:
        raise CliError("--seed must be ≥ 0")
    try:
        variation = batch.Variation.parse(args.vary)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    if args.chunk < 1:
        raise CliError("--chunk must be ≥ 1")
    if args.scheduler and args.engine != "dask":
        raise CliError("--scheduler needs --engine dask")
    if args.engine == "dask" and args.mode != "vectorized":
        raise CliError("--engine dask runs vectorized chunks; use --engine processes for --mode scalar")
    controllers = args.controller or list(CONTROLLER_NAMES)
    out = _out_dir(args, sc, "batch")
    scales = variation.draw(args.runs, args.seed)
    seeds = [args.seed + i for i in range(args.runs)]
    results = []
    wall0 = time.perf_counter()
    if args.engine == "dask":
        from sim import campaign

        with campaign.engine_for(args.scheduler, args.workers) as eng:
            where = eng.description
            for c in controllers:
                bar = _ProgressBar(f"{c:>9} × {args.runs}")
                try:
                    results.append(campaign.run_batch(eng, sc, c, scales, seeds, chunk_size=args.chunk,
                                                      decimate=args.decimate, progress=bar, params=params))
                finally:
                    bar.done()
    else:
        where = f"{args.workers} process(es)"
        for c in controllers:
            bar = _ProgressBar(f"{c:>9} × {args.runs}")
            try:
                results.append(batch.run_batch(sc, c, scales, seeds, mode=args.mode, workers=args.workers,
                                               decimate=args.decimate, progress=bar, params=params))
            finally:
                bar.done()
    wall = time.perf_counter() - wall0
    print(f"{sc.name}: {args.runs} runs × {len(controllers)} controller(s), vary {args.vary}, seed {args.seed}, "
          f"{args.mode} on {where}: {wall:.1f} s")
    print(batch.percentile_table(results))
    csv_path = batch.write_csv(results, out / "batch.csv")
    print(f"wrote {csv_path}")
    return 0


def _cmd_ardusub(args: argparse.Namespace) -> int:
    from autopilot.vehicle.links import LinkError
    from sim.ardusub import process

    if not args.speedup > 0 or not math.isfinite(args.speedup):
        raise CliError("--speedup must be a positive number")
    if not 1 <= args.sysid <= 255:
        raise CliError("--sysid must be 1…255")
    if not 0.0 <= args.start_depth <= 100.0:
        raise CliError("--start-depth must be 0…100 m")
    if args.duration is not None and not args.duration > 0:
        raise CliError("--duration must be > 0 s")
    try:
        return process.main(args.link or ["udpout:127.0.0.1:14550"], seed=args.seed, speedup=args.speedup,
                            sysid=args.sysid, log_dir=args.log_dir, start_depth=args.start_depth,
                            duration=args.duration)
    except LinkError as exc:
        raise CliError(str(exc)) from None


if __name__ == "__main__":
    raise SystemExit(main())
