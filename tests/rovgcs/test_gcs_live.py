"""The live link against a real MAVLink peer on 127.0.0.1: link state, telemetry, arm and modes."""

from __future__ import annotations

import asyncio

from gcs_helpers import text_of, wait_for
from gcs_peer import QUIET_HZ, PeerVehicle
from textual.widgets import Input, RichLog

from autopilot.mavlink.statustext import Severity
from autopilot.mavlink.wire import mav
from autopilot.vocabulary.modes import Mode
from rovgcs.app import GcsApp
from rovgcs.live import DEPTH_ONLY, LiveLink
from rovgcs.sitl import free_udp_port
from rovgcs.widgets.dialogs import ConfirmScreen, PromptScreen


def test_dashboard_shows_the_vehicle_and_arms_it_after_confirmation() -> None:
    async def run() -> None:
        port = free_udp_port()
        app = GcsApp(LiveLink(f"udpin:127.0.0.1:{port}"))
        with PeerVehicle(port) as peer:
            async with app.run_test(size=(140, 45)) as pilot:
                bar = app.screen.query_one("#linkbar")
                await wait_for(pilot, lambda: "LINK OK" in text_of(bar), what="a heartbeat")
                assert "submarine" in text_of(bar)
                vehicle = app.screen.query_one("#vehicle")
                await wait_for(pilot, lambda: "depth     0.000 m" in text_of(vehicle), what="depth")
                assert "disarmed" in text_of(vehicle) and "MANUAL" in text_of(vehicle)
                assert "θ̂  +0.100 N" in text_of(app.screen.query_one("#controller"))

                await pilot.press("a")
                await wait_for(pilot, lambda: isinstance(app.screen, ConfirmScreen), what="the confirmation")
                assert not peer.commands("COMMAND_LONG"), "nothing is sent before the operator confirms"
                await pilot.press("y")
                await wait_for(pilot, lambda: "ARMED" in text_of(app.screen.query_one("#vehicle")), what="ARMED")
                arm = peer.commands("COMMAND_LONG")[0]
                assert arm.command == mav.MAV_CMD_COMPONENT_ARM_DISARM and arm.param1 == 1.0
                await wait_for(pilot, lambda: any("arm: accepted" in line.text for line in app.model.log))

                await pilot.press("h")
                await wait_for(pilot, lambda: "ALT_HOLD" in text_of(app.screen.query_one("#vehicle")))
                mode = peer.commands("COMMAND_LONG")[-1]
                assert mode.command == mav.MAV_CMD_DO_SET_MODE and int(mode.param2) == Mode.ALT_HOLD

                # Disarming asks too, and "n" sends nothing.
                await pilot.press("a")
                await wait_for(pilot, lambda: isinstance(app.screen, ConfirmScreen))
                sent = len(peer.commands("COMMAND_LONG"))
                await pilot.press("n")
                await pilot.pause(0.3)
                assert len(peer.commands("COMMAND_LONG")) == sent
                assert app.model.state.armed

    asyncio.run(run())


def test_link_loss_and_reconnection_are_announced() -> None:
    async def run() -> None:
        port = free_udp_port()
        app = GcsApp(LiveLink(f"udpin:127.0.0.1:{port}", link_timeout=0.6))
        with PeerVehicle(port) as peer:
            async with app.run_test(size=(140, 45)) as pilot:
                bar = app.screen.query_one("#linkbar")
                await wait_for(pilot, lambda: "LINK OK" in text_of(bar))
                peer.silent.set()
                await wait_for(pilot, lambda: "LINK LOST" in text_of(bar), what="the loss")
                assert bar.has_class("lost")
                assert any("LINK LOST" in line.text for line in app.model.log)
                peer.silent.clear()
                await wait_for(pilot, lambda: "LINK OK" in text_of(bar), what="the reconnection")
                assert any("link regained" in line.text for line in app.model.log)

    asyncio.run(run())


def test_go_to_depth_sends_a_guided_set_point() -> None:
    async def run() -> None:
        port = free_udp_port()
        app = GcsApp(LiveLink(f"udpin:127.0.0.1:{port}"))
        with PeerVehicle(port, rate_hz=QUIET_HZ) as peer:
            async with app.run_test(size=(140, 45)) as pilot:
                await wait_for(pilot, lambda: app.model.link.connected)
                await pilot.press("d")
                assert isinstance(app.screen, PromptScreen)
                app.screen.query_one("#answer", Input).value = "9"
                await pilot.press("enter")
                assert "outside [0, 4.8] m (DEPTH_MAX 5 m less its margin)" in text_of(app.screen.query_one("#error"))
                app.screen.query_one("#answer", Input).value = "1.5"
                await pilot.press("enter")
                await wait_for(pilot, lambda: peer.commands("SET_POSITION_TARGET_LOCAL_NED"), what="the set-point")
                target = peer.commands("SET_POSITION_TARGET_LOCAL_NED")[0]
                assert target.z == 1.5 and target.type_mask == DEPTH_ONLY and target.target_system == 1
                await wait_for(pilot, lambda: app.model.state.mode_name == "GUIDED", what="GUIDED")
                # A vehicle ignores set-points outside GUIDED: the mode change goes first, the depth after
                # its ACK, so the vehicle adopts it (the peer, like the vehicle, drops it in MANUAL).
                order = [msg.get_type() for msg in peer.received
                         if msg.get_type() in ("COMMAND_LONG", "SET_POSITION_TARGET_LOCAL_NED")]
                assert order.index("COMMAND_LONG") < order.index("SET_POSITION_TARGET_LOCAL_NED")
                assert peer.reference == 1.5
                await wait_for(pilot, lambda: "reference 1.500 m" in text_of(app.screen.query_one("#vehicle")))

    asyncio.run(run())


def test_failsafe_sensor_fault_and_statustext_are_shown() -> None:
    async def run() -> None:
        port = free_udp_port()
        app = GcsApp(LiveLink(f"udpin:127.0.0.1:{port}"))
        with PeerVehicle(port, rate_hz=5.0) as peer:
            async with app.run_test(size=(140, 45)) as pilot:
                vehicle = app.screen.query_one("#vehicle")
                await wait_for(pilot, lambda: "STANDBY" in text_of(vehicle))
                peer.failsafe, peer.sensor_ok = True, False
                peer.say("Failsafe: no valid depth for 0.5 s, surfacing", Severity.CRITICAL)
                await wait_for(pilot, lambda: "FAILSAFE (CRITICAL)" in text_of(vehicle), what="the failsafe")
                assert "DEPTH SENSOR FAULT" in text_of(vehicle)
                log = app.screen.query_one("#log", RichLog)
                await wait_for(pilot, lambda: any("surfacing" in line.text for line in log.lines))
                assert any("FAILSAFE: the vehicle reports CRITICAL" in line.text for line in app.model.log)
                peer.failsafe, peer.sensor_ok = False, True
                await wait_for(pilot, lambda: "FAILSAFE" not in text_of(vehicle), what="the recovery")
                assert any(line.text == "failsafe cleared" for line in app.model.log)

                for i in range(4):  # a burst: every line shown once, in order
                    peer.say(f"burst line {i}")
                await wait_for(pilot, lambda: sum("burst line" in line.text for line in log.lines) >= 4)
                shown = [line.text.split("veh ")[-1] for line in log.lines if "burst line" in line.text]
                assert shown == [f"burst line {i}" for i in range(4)]

    asyncio.run(run())


def test_long_messages_wrap_inside_the_log_panel() -> None:
    """A STATUSTEXT longer than the panel is wrapped to its width: every word stays readable."""

    async def run() -> None:
        port = free_udp_port()
        app = GcsApp(LiveLink(f"udpin:127.0.0.1:{port}"))
        with PeerVehicle(port, rate_hz=QUIET_HZ) as peer:
            async with app.run_test(size=(140, 45)) as pilot:
                await wait_for(pilot, lambda: app.model.link.connected)
                text = "PreArm: phase margin 12.3 deg below ARM_MARGIN_PM 30 deg, gains refused END"
                peer.say(text, Severity.WARNING)
                log = app.screen.query_one("#log", RichLog)
                await wait_for(pilot, lambda: any("END" in line.text for line in log.lines), what="the message")
                width = log.scrollable_content_region.width
                assert all(line.cell_length <= width for line in log.lines), "a line wider than the panel"
                joined = " ".join(line.text.strip() for line in log.lines)
                assert " ".join(text.split()) in " ".join(joined.split())

    asyncio.run(run())
