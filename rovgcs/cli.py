"""``rovgcs``: the terminal ground station.

    rovgcs [--connect CONN]          listen for a vehicle (default udpin:127.0.0.1:14550, like every GCS)
    rovgcs --connect udpout:HOST:PORT   the ground-station side of a depth bridge (rov-autopilot bridge --gcs
                                     udpin:HOST:PORT): modes, missions and parameters go to the bridge (191)
    rovgcs --sitl [--sitl-arg ARG]   start the simulated vehicle (rov-autopilot --sitl), fly it, stop it on exit
    rovgcs replay LOG.mcap           the same dashboard fed from a run's log

CONN is a pymavlink connection string: udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, or a
serial device (/dev/ttyUSB0, with --baud).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from rovgcs.live import DEFAULT_CONNECTION
from rovgcs.source import SPEEDS


def _live_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rovgcs", description="Terminal ground station for the rov-l1 vehicle.",
                                epilog="rovgcs replay LOG.mcap replays a run's log (rovgcs replay -h).")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--connect", metavar="CONN", default=None,
                       help=f"pymavlink connection string (default {DEFAULT_CONNECTION})")
    group.add_argument("--sitl", action="store_true",
                       help="start rov-autopilot --sitl as a child process on a free port and connect to it")
    p.add_argument("--sitl-arg", action="append", default=[], metavar="ARG",
                   help="extra argument for rov-autopilot --sitl (repeatable), e.g. --sitl-arg=--speedup=5")
    p.add_argument("--component", type=_component, default=None, metavar="N",
                   help="component of the vehicle's system that modes, go-to-depth, missions and parameters go to "
                        "(default: auto, the depth bridge 191 when one is heard, else the vehicle); "
                        "arm/disarm always go to the vehicle")
    p.add_argument("--baud", type=int, default=115200, help="serial baud rate (serial devices only)")
    p.add_argument("--link-timeout", type=float, default=3.0, metavar="S",
                   help="heartbeat age after which the link is announced lost (default 3 s)")
    p.add_argument("--redraw-hz", type=float, default=10.0, help="dashboard redraw rate (default 10)")
    return p


def _component(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a component id (1 … 255)") from None
    if not 1 <= value <= 255:
        raise argparse.ArgumentTypeError(f"{value} is not a component id (1 … 255; 191 is a depth bridge)")
    return value


def _replay_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rovgcs replay", description="Replay a run's MCAP log in the dashboard.")
    p.add_argument("log", type=Path, help="the run's .mcap file")
    p.add_argument("--speed", type=float, default=1.0, choices=SPEEDS, help="initial speed (default 1)")
    p.add_argument("--paused", action="store_true", help="start paused at the beginning")
    p.add_argument("--redraw-hz", type=float, default=10.0, help="dashboard redraw rate (default 10)")
    return p


def _replay(argv: Sequence[str]) -> int:
    from rovgcs.app import GcsApp
    from rovgcs.replay import ReplayData, ReplaySource

    args = _replay_parser().parse_args(argv)

    print(f"rovgcs replay: reading {args.log} …", file=sys.stderr, flush=True)
    try:
        data = ReplayData.open(args.log)  # the index and small topics only: ticks are read by window
    except (OSError, ValueError) as exc:
        print(f"rovgcs replay: {exc}", file=sys.stderr)
        return 2
    source = ReplaySource(args.log, speed=args.speed, playing=not args.paused, data=data)
    app = GcsApp(source, redraw_hz=args.redraw_hz)
    app.run()
    return app.return_code or 0


def _live(argv: Sequence[str]) -> int:
    from rovgcs.app import GcsApp
    from rovgcs.live import LiveLink
    from rovgcs.sitl import SitlVehicle, Terminated, exit_on_termination

    args = _live_parser().parse_args(argv)
    connection = args.connect or DEFAULT_CONNECTION
    if connection.startswith("/dev/") or connection.upper().startswith("COM"):
        connection = f"{connection},{args.baud}"
    vehicle: SitlVehicle | None = None

    def stop_vehicle() -> None:  # the watchdog's last resort, when the GCS does not end by itself
        if vehicle is not None:
            vehicle.stop(grace=2.0)

    try:
        with exit_on_termination(stop_vehicle):
            if args.sitl:
                vehicle = SitlVehicle(extra_args=args.sitl_arg)
                vehicle.start()  # before any thread exists (the child gets a parent-death signal)
                connection = vehicle.connection
            link = LiveLink(connection, link_timeout=args.link_timeout, component=args.component)
            app = GcsApp(link, redraw_hz=args.redraw_hz, child=vehicle)
            app.run()
            code = app.return_code or 0
    except (Terminated, KeyboardInterrupt):
        code = 130
    finally:
        if vehicle is not None:
            exit_code = vehicle.stop()
            if exit_code not in (0, None, -2, 130) and vehicle.output_tail():
                print(f"rov-autopilot --sitl exited with {exit_code}; its last output "
                      f"({vehicle.log_path}):\n{vehicle.output_tail()}", file=sys.stderr)
            else:
                vehicle.discard_output()  # kept only when it says why the vehicle failed
    return code


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] == "replay":
        return _replay(args[1:])
    return _live(args)


if __name__ == "__main__":
    sys.exit(main())
