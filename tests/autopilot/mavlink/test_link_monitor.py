"""Heartbeat watchdog, sequence-gap loss and rates, fed with real frames."""

from __future__ import annotations

import random

import pytest

from autopilot.mavlink.intake import FrameIntake
from autopilot.mavlink.link_monitor import LinkLost, LinkMonitor, LinkRegained, PeerFound
from autopilot.mavlink.wire import Encoder, Peer, mav


def vehicle_heartbeat():
    return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                         mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 19, mav.MAV_STATE_ACTIVE, 3)


def gcs_heartbeat():
    return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)


def attitude():
    return mav.MAVLink_attitude_message(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


class Sender:
    """Frames from one system, decoded by a receiver; ``drop`` loses a frame after its seq is used."""

    def __init__(self, sysid: int, compid: int) -> None:
        self.encoder = Encoder(sysid, compid)
        self.intake = FrameIntake()

    def frame(self, msg, drop: bool = False):
        data = self.encoder.pack(msg)
        return [] if drop else self.intake.feed(data)


def test_lost_and_regained_with_a_configurable_timeout():
    mon = LinkMonitor.watching_vehicle(sysid=1, timeout=3.0)
    vehicle = Sender(1, 1)
    events = []
    t = 0.0
    for _ in range(5):  # 1 Hz heartbeats
        for m in vehicle.frame(vehicle_heartbeat()):
            events += mon.handle(m, t)
        events += mon.poll(t)
        t += 1.0
    assert [type(e) for e in events] == [PeerFound] and mon.connected
    assert mon.heartbeat_age(4.5) == pytest.approx(0.5)
    assert mon.poll(7.0) == []  # age 3.0: not yet beyond the timeout
    [lost] = mon.poll(7.01)
    assert isinstance(lost, LinkLost) and lost.age == pytest.approx(3.01) and not mon.connected
    assert mon.poll(8.0) == []  # announced once
    [m] = vehicle.frame(vehicle_heartbeat())
    [regained] = mon.handle(m, 9.0)
    assert isinstance(regained, LinkRegained) and regained.outage == pytest.approx(5.0)
    assert regained.peer == Peer(1, 1) and mon.connected
    mon.timeout = 10.0
    assert mon.poll(15.0) == []


def test_vehicle_side_watches_only_ground_stations():
    mon = LinkMonitor.watching_gcs(timeout=5.0)
    other_vehicle, gcs = Sender(2, 1), Sender(255, 190)
    for m in other_vehicle.frame(vehicle_heartbeat()):
        assert mon.handle(m, 0.0) == []
    assert mon.heartbeat_age(1.0) is None and not mon.connected
    [m] = gcs.frame(gcs_heartbeat())
    assert mon.handle(m, 1.0) == [PeerFound(Peer(255, 190), 1.0)]
    assert mon.last_heartbeat().type == mav.MAV_TYPE_GCS


def test_gcs_side_ignores_other_systems():
    mon = LinkMonitor.watching_vehicle(sysid=1)
    [m] = Sender(7, 1).frame(vehicle_heartbeat())
    assert mon.handle(m, 0.0) == [] and mon.peers == []


def test_packet_loss_from_sequence_gaps():
    mon = LinkMonitor.watching_vehicle()
    vehicle = Sender(1, 1)
    rng = random.Random(3)
    dropped = 0
    for i in range(1000):  # the sequence wraps around 256 several times
        drop = rng.random() < 0.2
        dropped += drop
        for m in vehicle.frame(attitude(), drop=drop):
            mon.handle(m, i * 0.01)
    stats = mon.loss(Peer(1, 1))
    assert stats.received == 1000 - dropped
    assert stats.lost == dropped - (1 if drop else 0) or stats.lost == dropped  # trailing drops unseen
    assert stats.loss_fraction == pytest.approx(0.2, abs=0.04)


def test_duplicates_and_reordering_are_not_loss():
    mon = LinkMonitor.watching_vehicle()
    enc, intake = Encoder(1, 1), FrameIntake()
    frames = [enc.pack(attitude()) for _ in range(5)]
    for data in (frames[0], frames[1], frames[1], frames[3], frames[2], frames[4]):
        for m in intake.feed(data):
            mon.handle(m, 0.0)
    stats = mon.loss(Peer(1, 1))
    assert stats.received == 6 and stats.reordered == 2
    assert stats.lost == 1  # the jump 1 -> 3 before 2 arrived late


def test_a_restarted_sender_is_followed():
    mon = LinkMonitor.watching_vehicle()
    before, after = Sender(1, 1), Sender(1, 1)
    for _ in range(100):
        for m in before.frame(attitude()):
            mon.handle(m, 0.0)
    for _ in range(20):  # the vehicle rebooted: its sequence starts again at 0
        for m in after.frame(attitude()):
            mon.handle(m, 1.0)
    stats = mon.loss(Peer(1, 1))
    assert stats.received == 120 and stats.lost == 0 and stats.reordered == 3


def test_rates_per_message_type():
    mon = LinkMonitor.watching_vehicle(window=2.0)
    vehicle = Sender(1, 1)
    for i in range(300):  # 3 s of ATTITUDE at 50 Hz, HEARTBEAT at 1 Hz
        t = i * 0.02
        for m in vehicle.frame(attitude()):
            mon.handle(m, t)
        if i % 50 == 0:
            for m in vehicle.frame(vehicle_heartbeat()):
                mon.handle(m, t)
    rates = mon.rates(5.99)
    assert rates["ATTITUDE"] == pytest.approx(50.0, rel=0.02)
    assert rates["HEARTBEAT"] == pytest.approx(1.0, abs=0.5)
    assert mon.rates(20.0)["ATTITUDE"] == 0.0
