"""`rov-autopilot margins`: Tables I–V of section III beside the paper, Nyquist plots, ROV loop margins.

    rov-autopilot margins                     Tables I–V, ours beside the paper's, every cell
    rov-autopilot margins --json              the same as a JSON array, one object per cell row
    rov-autopilot margins --plot DIR          also write fig3.png, fig4a-c.png, fig5.png to DIR
    rov-autopilot margins --params FILE       margins of the ROV loop for a parameter file,
                                              continuous and sampled at its LOOP_RATE_HZ

Exit status: 0 on success, 1 when the sampled ROV loop of --params is unstable, 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from autopilot.stability.margins import Margins
from autopilot.stability.preview import LoopMargins, margins_for_params
from autopilot.stability.tables import TABLE_TITLES, CaseResult, compute_cases
from autopilot.vocabulary.params import PARAMS, defaults, validate_set

PROG = "rov-autopilot margins"


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, no usage dump
        raise _UsageError(message)


def _parser() -> _Parser:
    p = _Parser(prog=PROG, description="Stability margins of the extended L1 loop (section III of the paper).",
                epilog="Exit status: 0 ok, 1 the sampled ROV loop of --params is unstable, 2 bad input.")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--plot", metavar="DIR", type=Path, help="write Nyquist PNGs like Fig. 3, 4(a-c), 5 to DIR")
    p.add_argument("--params", metavar="FILE", type=Path,
                   help="report the ROV loop margins for this parameter file instead of the tables")
    return p


def _num(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _fmt(x: float, digits: int) -> str:
    if math.isnan(x):
        return "n/a"
    return "inf" if math.isinf(x) else f"{x:.{digits}f}"


# --- Tables I–V --------------------------------------------------------------------------------
def table_rows(results: Sequence[CaseResult]) -> list[dict[str, object]]:
    """The JSON objects of ``--json``: one per cell row, our value beside the paper's."""
    return [
        {
            "table": r.case.table,
            "controller": r.case.controller,
            "gamma": r.case.gamma,
            "kp": r.case.kp,
            "ki": r.case.ki,
            "kd": r.case.kd,
            "gm_db": _num(round(r.margins.gm_db, 4)),
            "pm_deg": _num(round(r.margins.pm_deg, 4)),
            "paper_gm_db": r.case.paper_gm_db,
            "paper_pm_deg": r.case.paper_pm_deg,
        }
        for r in results
    ]


def format_tables(results: Sequence[CaseResult]) -> str:
    lines: list[str] = []
    for name, title in TABLE_TITLES.items():
        rows = [r for r in results if r.case.table == name]
        width = 18
        lines.append(f"Table {name}: {title}")

        def line(label: str, cells: list[str], width: int = width) -> str:
            return f"  {label:<26}" + "".join(f"{c:<{width}}" for c in cells)

        lines.append(line("controller", [r.case.controller for r in rows]))
        lines.append(line("Γ", [f"{r.case.gamma:g}" for r in rows]))
        for key, label in (("kp", "Kp"), ("ki", "Ki"), ("kd", "Kd")):
            lines.append(line(label, [f"{getattr(r.case, key):g}" for r in rows]))
        lines.append(line("GM (dB)   ours / paper",
                          [f"{_fmt(r.margins.gm_db, 2)} / {r.case.paper_gm_db:g}" for r in rows]))
        lines.append(line("PM (deg)  ours / paper",
                          [f"{_fmt(r.margins.pm_deg, 1)} / {r.case.paper_pm_deg:g}" for r in rows]))
        lines.append("")
    lines.append("Loop broken at the plant input, C(s) = 1/(s+1); 'ours' from the block diagram, 'paper' as printed.")
    return "\n".join(lines)


# --- the ROV loop of a parameter file ----------------------------------------------------------
def _margins_json(m: Margins) -> dict[str, object]:
    return {"gm_db": _num(m.gm_db), "pm_deg": _num(m.pm_deg), "w_pc": _num(m.w_pc), "w_gc": _num(m.w_gc),
            "sm": _num(m.sm), "stable": m.stable}


def format_rov(result: LoopMargins, source: str, pm_floor: float) -> str:
    kind = PARAMS["CTL_TYPE"].format(result.ctl_type)
    lines = [f"ROV depth loop at hover, broken at the thrust τ — CTL_TYPE {kind}, {source}",
             f"  {'':<20}{'GM (dB)':>9}{'at rad/s':>10}{'PM (deg)':>10}{'at rad/s':>10}{'min|1+L|':>10}  closed loop"]
    for label, m in (("continuous", result.continuous), (f"sampled {result.rate_hz:g} Hz", result.discrete)):
        lines.append(f"  {label:<20}{_fmt(m.gm_db, 2):>9}{_fmt(m.w_pc, 2):>10}{_fmt(m.pm_deg, 1):>10}"
                     f"{_fmt(m.w_gc, 2):>10}{_fmt(m.sm, 3):>10}  {'stable' if m.stable else 'UNSTABLE'}")
    d = result.discrete
    if not d.stable:
        lines.append("  The sampled loop is unstable with these parameters.")
    elif d.pm_deg < pm_floor:
        lines.append(f"  The sampled loop's phase margin is below ARM_MARGIN_PM ({pm_floor:g} deg).")
    return "\n".join(lines)


def _rov_report(path: Path, as_json: bool, plot_dir: Path | None) -> int:
    from autopilot.paramstore import load_param_file

    try:
        params = load_param_file(path)  # ParamFileError (a ValueError) already names file and line
    except ValueError as exc:
        raise _UsageError(str(exc)) from exc
    try:
        result = margins_for_params(params)
    except ValueError as exc:
        raise _UsageError(f"{path}: {exc}") from exc
    merged = defaults() | params
    # Whole-set checks the vehicle applies before arming (each value alone is already valid).
    notes = [str(e) for e in validate_set(merged)]
    if as_json:
        print(json.dumps({"params_file": str(path), "ctl_type": result.ctl_type, "rate_hz": result.rate_hz,
                          "continuous": _margins_json(result.continuous),
                          "discrete": _margins_json(result.discrete), "warnings": notes}, indent=2))
    else:
        print(format_rov(result, str(path), merged["ARM_MARGIN_PM"]))
        for note in notes:
            print(f"  warning: {note}")
    if plot_dir is not None:
        from autopilot.stability.plots import write_rov_figure
        from autopilot.stability.rov import rov_loop_continuous
        from autopilot.stability.sampled import rov_loop_discrete

        out = write_rov_figure(rov_loop_continuous(merged), rov_loop_discrete(merged), result.rate_hz,
                               plot_dir / "rov-nyquist.png")
        if not as_json:
            print(f"wrote {out}")
    return 0 if result.stable else 1


def main(argv: Sequence[str] | None = None) -> int:
    args_in = list(sys.argv[1:] if argv is None else argv)
    try:
        try:
            args = _parser().parse_args(args_in)
        except SystemExit as exc:  # --help
            return int(exc.code or 0)
        if args.plot is not None and args.plot.exists() and not args.plot.is_dir():
            raise _UsageError(f"--plot {args.plot}: not a directory")
        if args.params is not None:
            return _rov_report(args.params, args.json, args.plot)
        results = compute_cases()
        if args.json:
            print(json.dumps(table_rows(results), indent=2))
        else:
            print(format_tables(results))
        if args.plot is not None:
            from autopilot.stability.plots import write_paper_figures

            try:
                written = write_paper_figures(args.plot)
            except OSError as exc:
                raise _UsageError(f"--plot {args.plot}: {exc.strerror or exc}") from exc
            if not args.json:
                print("wrote " + ", ".join(str(p) for p in written))
        return 0
    except _UsageError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader (e.g. `| head`) went away: stop quietly, as the Python docs recommend.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1


if __name__ == "__main__":
    sys.exit(main())
