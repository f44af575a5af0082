"""The ground station's mission client against the real mission server, with loss."""

from __future__ import annotations

import pytest

from autopilot.mavlink.intake import FrameIntake
from autopilot.mavlink.mission_client import MissionBusy, MissionClient, MissionDone, MissionOp, MissionProgress
from autopilot.mavlink.mission_server import MissionServer
from autopilot.mavlink.wire import Encoder, mav
from autopilot.vocabulary import mission as voc
from autopilot.vocabulary.mission import Waypoint


class Silent:
    def handle(self, msg, now):
        return []

    def poll(self, now):
        return []


def paper_items():
    return voc.encode(voc.paper_trajectory())


def long_items(n=40):
    return voc.encode([Waypoint(depth=0.1 * (1 + i % 20), rate=0.05 + 0.01 * (i % 3), hold=float(i))
                       for i in range(n)])


def run_op(link, client, start):
    link.exchange(start)
    link.run(lambda: not client.busy)
    events = client.take_events()
    [done] = [e for e in events if isinstance(e, MissionDone)]
    return done, [e for e in events if isinstance(e, MissionProgress)]


def same_items(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert (x.seq, x.frame, x.command) == (y.seq, y.frame, y.command)
        for f in ("param1", "param2", "param3", "param4", "x", "y", "z"):
            assert getattr(x, f) == pytest.approx(getattr(y, f), rel=1e-6, abs=1e-7), f


def test_upload_reports_progress_and_the_ack_in_words(duplex):
    server, client = MissionServer(), MissionClient()
    link = duplex(server, client)
    items = paper_items()
    done, progress = run_op(link, client, client.upload(items, 0.0))
    assert done == MissionDone(MissionOp.UPLOAD, True, mav.MAV_MISSION_ACCEPTED, "accepted")
    assert [(p.done, p.total) for p in progress] == [(i, len(items)) for i in range(1, len(items) + 1)]
    assert len(server.waypoints) == 3


@pytest.mark.parametrize("seed", range(10))
def test_upload_and_download_converge_with_30_percent_loss_both_ways(duplex, seed):
    server = MissionServer()
    client = MissionClient()
    link = duplex(server, client, loss=0.3, seed=seed)
    items = long_items()
    done, _ = run_op(link, client, client.upload(items, link.now))
    assert done.ok, done.text
    same_items(server.items, items)
    done, _ = run_op(link, client, client.download(link.now))
    assert done.ok, done.text
    same_items(done.items, items)
    assert link.dropped > 30  # the loss really happened
    assert link.now < 60.0


def test_refused_upload_says_why(duplex):
    server, client = MissionServer(), MissionClient()
    link = duplex(server, client)
    run_op(link, client, client.upload(paper_items(), 0.0))
    done, _ = run_op(link, client, client.upload(voc.encode([Waypoint(depth=8.0)]), link.now))
    assert not done.ok and done.code == mav.MAV_MISSION_INVALID_PARAM7
    assert done.text.startswith("invalid param7")
    assert "depth 8 m outside [0, 4.8]" in done.text
    assert len(server.waypoints) == 3  # the previous mission stays


def test_lost_final_ack_is_recovered_by_resending_the_last_item(duplex):
    acks = []

    def lose_first_ack(msg, dst):
        if msg.get_type() == "MISSION_ACK" and not acks:
            acks.append(msg)
            return True
        return False

    server, client = MissionServer(), MissionClient(retry_interval=1.0)
    link = duplex(server, client, drop=lose_first_ack)
    items = paper_items()
    done, _ = run_op(link, client, client.upload(items, 0.0))
    assert done.ok and acks
    last_items = [m for m in link.vehicle.received if m.get_type() == "MISSION_ITEM_INT" and m.seq == len(items) - 1]
    assert len(last_items) == 2 and link.now == pytest.approx(1.0, abs=0.02)
    assert server.version == 1  # committed once


def test_timeout_when_the_vehicle_is_silent(duplex):
    client = MissionClient(retry_interval=0.5, timeout=2.0)
    link = duplex(Silent(), client)
    done, _ = run_op(link, client, client.upload(paper_items(), 0.0))
    assert not done.ok and done.code is None and "no answer" in done.text and "0/" in done.text
    sent = [m.get_type() for m in link.vehicle.received]
    assert sent == ["MISSION_COUNT"] * 4 + ["MISSION_ACK"]
    assert link.vehicle.received[-1].type == mav.MAV_MISSION_OPERATION_CANCELLED


def test_download_and_clear(duplex):
    server, client = MissionServer(), MissionClient()
    link = duplex(server, client)
    run_op(link, client, client.upload(paper_items(), 0.0))
    done, progress = run_op(link, client, client.download(link.now))
    assert done.ok and progress[-1] == MissionProgress(MissionOp.DOWNLOAD, len(paper_items()), len(paper_items()))
    same_items(done.items, paper_items())
    done, _ = run_op(link, client, client.clear(link.now))
    assert done.ok and done.op is MissionOp.CLEAR and server.items == ()
    done, _ = run_op(link, client, client.download(link.now))
    assert done.ok and done.items == ()


def test_one_operation_at_a_time():
    client = MissionClient()
    client.upload(paper_items(), 0.0)
    with pytest.raises(MissionBusy):
        client.download(0.0)
    assert client.cancel(0.0)[0].type == mav.MAV_MISSION_OPERATION_CANCELLED
    [done] = client.take_events()
    assert not done.ok and "cancelled" in done.text and not client.busy


def test_answers_an_old_style_mission_request_with_mission_item():
    client = MissionClient()
    client.upload(paper_items(), 0.0)
    enc, intake = Encoder(1, 1), FrameIntake()
    [req] = intake.feed(enc.pack(mav.MAVLink_mission_request_message(255, 190, 0, 0)))
    [item] = client.handle(req, 0.1)
    assert item.get_type() == "MISSION_ITEM" and item.seq == 0
    assert client.progress == (1, len(paper_items()))


def test_ignores_other_systems():
    client = MissionClient(target_sysid=1)
    client.upload(paper_items(), 0.0)
    enc, intake = Encoder(2, 1), FrameIntake()
    [ack] = intake.feed(enc.pack(mav.MAVLink_mission_ack_message(255, 190, mav.MAV_MISSION_DENIED, 0)))
    assert client.handle(ack, 0.1) == [] and client.busy
