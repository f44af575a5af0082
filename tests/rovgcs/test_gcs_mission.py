"""Mission screen: the table, its validation and preview, files, upload/download over a real link."""

from __future__ import annotations

import asyncio
import json
from collections.abc import Sequence
from pathlib import Path

import pytest
from gcs_helpers import answer, text_of, wait_for
from gcs_peer import QUIET_HZ, PeerVehicle
from textual.widgets import DataTable

from autopilot.vocabulary.mission import Waypoint, decode, from_wpl, paper_trajectory
from rovgcs.app import GcsApp
from rovgcs.live import LiveLink
from rovgcs.missionfiles import MissionFileError, load_trajectory
from rovgcs.screens.mission import MissionScreen
from rovgcs.sitl import free_udp_port
from rovgcs.widgets.dialogs import PromptScreen
from rovgcs.widgets.plots import TimePlot


def unconnected_app() -> GcsApp:
    return GcsApp(LiveLink(f"udpin:127.0.0.1:{free_udp_port()}"))


def rows(app: GcsApp) -> list[list[str]]:
    table = app.screen.query_one("#waypoints", DataTable)
    return [[str(c) for c in table.get_row_at(i)] for i in range(table.row_count)]


def flat(waypoints: Sequence[Waypoint]) -> list[float]:
    """Waypoint values in a row, to compare with float32 tolerance (missions travel as float32)."""
    return [v for w in waypoints for v in (w.depth, w.rate, w.hold)]


def test_paper_preset_table_and_preview() -> None:
    async def run() -> None:
        app = unconnected_app()
        async with app.run_test(size=(150, 40)) as pilot:
            await pilot.press("f2")
            assert isinstance(app.screen, MissionScreen)
            assert rows(app) == [["1", "0.800", "0.0200", "100.0", "40.0"],
                                 ["2", "0.400", "0.0100", "70.0", "180.0"],
                                 ["3", "0.600", "0.0033", "100.0", "310.0"]]
            assert "3 waypoints, 410 s, max depth 0.80 m" in text_of(app.screen.query_one("#summary"))
            preview = app.screen.query_one("#preview", TimePlot)
            await wait_for(pilot, lambda: preview.renders > 0)
            assert preview.points > 10

    asyncio.run(run())


def test_editing_refuses_what_the_vehicle_would_refuse() -> None:
    async def run() -> None:
        app = unconnected_app()
        async with app.run_test(size=(150, 40)) as pilot:
            await pilot.press("f2")
            await pilot.press("e")  # the cursor starts on waypoint 1; the "#" column edits the depth
            assert isinstance(app.screen, PromptScreen)
            await answer(pilot, "9")  # DEPTH_MAX is 5 m
            assert isinstance(app.screen, PromptScreen), "a refused value keeps the dialog open"
            assert "depth 9 m outside [0, 4.8]" in text_of(app.screen.query_one("#error"))
            await answer(pilot, "abc")
            assert "not a number" in text_of(app.screen.query_one("#error"))
            await answer(pilot, "1.25")
            assert isinstance(app.screen, MissionScreen)
            assert rows(app)[0][1] == "1.250"
            assert app.model.mission[0] == Waypoint(1.25, 0.02, 100.0)

            # Rate column: zero is refused, the table keeps its value.
            await pilot.press("right", "e")  # the cursor stayed on the depth column
            await answer(pilot, "0")
            assert "vertical rate 0 m/s outside (0, 0.5]" in text_of(app.screen.query_one("#error"))
            await pilot.press("escape")
            assert rows(app)[0][2] == "0.0200"

            await pilot.press("i")  # duplicate the row under the cursor after it
            assert len(rows(app)) == 4 and rows(app)[1][1:4] == rows(app)[0][1:4]
            await pilot.press("x")
            await pilot.press("x")
            assert [r[1] for r in rows(app)] == ["1.250", "0.600"]

    asyncio.run(run())


def test_save_then_load_waypoints_plan_and_scenario(tmp_path: Path) -> None:
    async def run() -> None:
        app = unconnected_app()
        saved = tmp_path / "paper.waypoints"
        async with app.run_test(size=(150, 40)) as pilot:
            await pilot.press("f2", "s")
            await answer(pilot, str(saved))
            assert isinstance(app.screen, MissionScreen)
            assert decode(from_wpl(saved.read_text())) == paper_trajectory()

            await pilot.press("l")
            await answer(pilot, str(tmp_path / "missing.waypoints"))
            assert "No such file" in text_of(app.screen.query_one("#error"))
            await answer(pilot, "step")  # a scenario shipped with the simulator, by name
            assert rows(app) == [["1", "0.500", "0.5000", "59.0", "1.0"]]

            await pilot.press("l")
            await answer(pilot, str(saved))
            assert app.model.mission == paper_trajectory()

    asyncio.run(run())


def test_qgc_plan_files(tmp_path: Path) -> None:
    plan = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
            "mission": {"plannedHomePosition": [47.0, 8.0, 0.0], "items": [
                {"type": "SimpleItem", "command": 178, "frame": 2, "autoContinue": True,
                 "params": [3, 0.05, -1, 0, 0, 0, 0]},
                {"type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": True,
                 "params": [30, 0, 0, None, 47.0, 8.0, -1.5]}]}}
    path = tmp_path / "dive.plan"
    path.write_text(json.dumps(plan))
    assert load_trajectory(path) == [Waypoint(1.5, 0.05, 30.0)]
    plan["mission"]["items"].append({"type": "ComplexItem", "complexItemType": "survey"})
    path.write_text(json.dumps(plan))
    with pytest.raises(MissionFileError, match="only simple items"):
        load_trajectory(path)


def test_upload_shows_progress_and_the_ack_then_download_gets_it_back() -> None:
    async def run() -> None:
        port = free_udp_port()
        app = GcsApp(LiveLink(f"udpin:127.0.0.1:{port}"))
        with PeerVehicle(port, rate_hz=QUIET_HZ) as peer:
            async with app.run_test(size=(150, 40)) as pilot:
                await wait_for(pilot, lambda: app.model.link.connected)
                await pilot.press("f2", "u")
                status = app.screen.query_one("#transfer-status")
                await wait_for(pilot, lambda: "upload done" in text_of(status), what="the ACK")
                assert "accepted" in text_of(status)
                assert flat(peer.mission.waypoints) == pytest.approx(flat(paper_trajectory()), rel=1e-6)
                assert app.screen.query_one("#transfer").percentage == 1.0

                await pilot.press("p")  # the table is replaced by the download
                app.model.mission = []
                await pilot.press("d")
                await wait_for(pilot, lambda: "download" in text_of(status) and app.model.mission,
                               what="the download")
                assert flat(app.model.mission) == pytest.approx(flat(paper_trajectory()), rel=1e-6)
                assert app.model.mission[0] == Waypoint(0.8, 0.02, 100.0)  # as typed, not 0.800000012
                assert len(rows(app)) == 3

    asyncio.run(run())


def test_the_vehicles_refusal_is_shown_in_words() -> None:
    async def run() -> None:
        port = free_udp_port()
        app = GcsApp(LiveLink(f"udpin:127.0.0.1:{port}"))
        with PeerVehicle(port, rate_hz=QUIET_HZ) as peer:
            peer.params._values["DEPTH_MAX"] = 0.5  # stricter than the GCS believes (it has not fetched)
            async with app.run_test(size=(150, 40)) as pilot:
                await wait_for(pilot, lambda: app.model.link.connected)
                await pilot.press("f2", "u")
                status = app.screen.query_one("#transfer-status")
                await wait_for(pilot, lambda: "upload failed" in text_of(status), what="the refusal")
                assert "depth 0.8 m outside [0, 0.3]" in text_of(status)
                assert peer.mission.waypoints == ()

    asyncio.run(run())


def test_a_bad_waypoints_file_is_refused_with_its_line_and_the_table_is_kept(tmp_path: Path) -> None:
    async def run() -> None:
        app = unconnected_app()
        bad = tmp_path / "bad.waypoints"
        bad.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t0\t0\t0\t1\n1\t0\t3\t16\t0\t0\t0\tdeep\t0\t0\t-1\t1\n")
        too_deep = tmp_path / "deep.waypoints"
        too_deep.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t0\t0\t0\t1\n1\t0\t3\t16\t0\t0\t0\t0\t0\t0\t-50\t1\n")
        async with app.run_test(size=(150, 40)) as pilot:
            await pilot.press("f2", "p")
            before = rows(app)
            await pilot.press("l")
            await answer(pilot, str(bad))
            assert isinstance(app.screen, PromptScreen), "a refused file keeps the dialog open"
            assert ":3:" in text_of(app.screen.query_one("#error"))  # names the line
            await answer(pilot, str(too_deep))
            assert "depth 50 m" in text_of(app.screen.query_one("#error"))
            await pilot.press("escape")
            assert rows(app) == before  # nothing lost

    asyncio.run(run())
