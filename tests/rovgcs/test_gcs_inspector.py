"""Inspector and link health: every message type with its rate and last values; loss from sequence gaps."""

from __future__ import annotations

import asyncio
import itertools
import re
import time

from gcs_helpers import text_of, wait_for
from gcs_peer import PeerVehicle
from textual.widgets import DataTable

from rovgcs.app import GcsApp
from rovgcs.decode import RATE_WINDOW
from rovgcs.live import LiveLink
from rovgcs.screens.inspector import InspectorScreen
from rovgcs.sitl import free_udp_port


def table(app: GcsApp, name: str) -> dict[str, list[str]]:
    t = app.screen.query_one(name, DataTable)
    return {str(t.get_row_at(i)[0]): [str(c) for c in t.get_row_at(i)] for i in range(t.row_count)}


def test_inspector_lists_types_rates_and_last_values() -> None:
    async def run() -> None:
        port = free_udp_port()
        app = GcsApp(LiveLink(f"udpin:127.0.0.1:{port}"))
        with PeerVehicle(port, rate_hz=20.0) as peer:
            peer.depth = 0.25
            async with app.run_test(size=(150, 45)) as pilot:
                await wait_for(pilot, lambda: app.model.link.connected)
                await pilot.press("f4")
                assert isinstance(app.screen, InspectorScreen)
                await wait_for(pilot, lambda: "LOCAL_POSITION_NED" in table(app, "#messages"), what="the messages")
                await pilot.pause(1.2)  # two snapshots: rates need an interval
                rows = table(app, "#messages")
                assert {"HEARTBEAT", "ATTITUDE", "NAMED_VALUE_FLOAT THETA_HAT", "SERVO_OUTPUT_RAW"} <= set(rows)
                assert 14.0 <= float(rows["LOCAL_POSITION_NED"][2]) <= 26.0
                assert 14.0 <= float(rows["NAMED_VALUE_FLOAT SIGMA_HAT"][2]) <= 26.0  # one row per name
                messages = app.screen.query_one("#messages", DataTable)
                messages.move_cursor(row=messages.get_row_index("LOCAL_POSITION_NED"))
                await pilot.pause(0.1)
                fields = table(app, "#fields")
                assert fields["z"][1] == "0.25 m" and "time_boot_ms" in fields

    asyncio.run(run())


def test_packet_loss_from_sequence_gaps_is_shown() -> None:
    counter = itertools.count()

    async def run() -> None:
        port = free_udp_port()
        app = GcsApp(LiveLink(f"udpin:127.0.0.1:{port}"))
        # Every 5th frame is lost on the way (its sequence number is used, the frame not sent): 20 %.
        with PeerVehicle(port, rate_hz=20.0, drop=lambda msg: next(counter) % 5 == 4):
            async with app.run_test(size=(150, 45)) as pilot:
                await wait_for(pilot, lambda: app.model.link.received > 200, timeout=10, what="traffic")
                health = app.model.link
                assert 17.0 < health.loss_percent < 23.0
                # The bar is redrawn on its own clock: it shows a figure of the same window, not this instant's.
                shown = re.search(r"loss +([\d.]+) %", text_of(app.screen.query_one("#linkbar")))
                assert shown is not None and 17.0 < float(shown.group(1)) < 23.0

    asyncio.run(run())


def test_rates_over_a_sliding_window_match_what_the_peer_sends_and_fields_are_decoded() -> None:
    """HEARTBEAT, SYS_STATUS and MISSION_CURRENT at 4 Hz, the telemetry at 20 Hz: every reading, snapshot
    after snapshot, is that rate (the old per-snapshot count jumped between 0.0 and 2.0 for 1 Hz)."""

    async def run() -> None:
        port = free_udp_port()
        app = GcsApp(LiveLink(f"udpin:127.0.0.1:{port}"))
        with PeerVehicle(port, rate_hz=20.0, heartbeat_hz=4.0) as peer:
            async with app.run_test(size=(150, 45)) as pilot:
                await wait_for(pilot, lambda: app.model.link.connected)
                await pilot.press("f4")
                await wait_for(pilot, lambda: "SYS_STATUS" in table(app, "#messages"), what="the messages")
                await pilot.pause(1.5)  # the window fills
                readings: dict[str, list[float]] = {"HEARTBEAT": [], "SYS_STATUS": [], "MISSION_CURRENT": [],
                                                    "LOCAL_POSITION_NED": [], "NAMED_VALUE_FLOAT U_A": []}
                sent: dict[str, list[float]] = {name: [] for name in readings}
                for _ in range(5):
                    snapshot = app.model.inspector
                    await wait_for(pilot, lambda s=snapshot: app.model.inspector is not s, what="a snapshot")
                    rows = table(app, "#messages")
                    now = time.monotonic()
                    for name in readings:
                        readings[name].append(float(rows[name][2]))
                        # what the peer really sent over the GCS's window (a loaded machine sends fewer)
                        recent = [t for t in list(peer.sent_at[name]) if t > now - RATE_WINDOW]
                        sent[name].append((len(recent) - 1) / (recent[-1] - recent[0]) if len(recent) > 2 else 0.0)
                for name, nominal in (("HEARTBEAT", 4.0), ("SYS_STATUS", 4.0), ("MISSION_CURRENT", 4.0),
                                      ("LOCAL_POSITION_NED", 20.0), ("NAMED_VALUE_FLOAT U_A", 20.0)):
                    # The GCS reads the rate that arrived, snapshot after snapshot: within 0.5 Hz (4 Hz
                    # streams) or 3 Hz (20 Hz) of what was sent, and the peer sent about what was asked.
                    tol = 0.5 if nominal < 10 else 3.0
                    assert all(abs(r - s) <= tol for r, s in zip(readings[name], sent[name], strict=True)), \
                        (name, readings[name], sent[name])
                    assert all(s >= 0.6 * nominal for s in sent[name]), (name, sent[name])

                messages = app.screen.query_one("#messages", DataTable)
                messages.move_cursor(row=messages.get_row_index("HEARTBEAT"))
                await pilot.pause(0.1)
                fields = table(app, "#fields")
                assert fields["type"][1] == "12 (SUBMARINE)" and fields["autopilot"][1] == "3 (ARDUPILOTMEGA)"
                assert fields["base_mode"][1] == "1 (CUSTOM_MODE_ENABLED)"
                assert fields["custom_mode"][1] == "19 (MANUAL)" and fields["system_status"][1] == "3 (STANDBY)"
                messages.move_cursor(row=messages.get_row_index("SYS_STATUS"))
                await pilot.pause(0.1)
                fields = table(app, "#fields")
                assert fields["onboard_control_sensors_health"][1] == "8 (ABSOLUTE_PRESSURE)"
                assert fields["voltage_battery"][1] == "65535 (not measured)"
                assert fields["load"][1] == "100 d%"

    asyncio.run(run())
