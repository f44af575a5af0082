"""Vehicle and ground station assembled from the shared machines, over a lossy, signed link."""

from __future__ import annotations

from autopilot.mavlink.commands import CommandDispatcher
from autopilot.mavlink.link_monitor import LinkMonitor, PeerFound
from autopilot.mavlink.message_requests import MessageRequests
from autopilot.mavlink.mission_client import MissionClient, MissionDone
from autopilot.mavlink.mission_server import MissionServer
from autopilot.mavlink.mode_requests import ModeRequests
from autopilot.mavlink.params_client import FetchDone, ParamClient, SetOutcome, SetResult
from autopilot.mavlink.params_server import ParamServer
from autopilot.mavlink.router import Router
from autopilot.mavlink.signing import Signing, key_from_passphrase
from autopilot.mavlink.statustext import StatusTexts
from autopilot.mavlink.telemetry import TelemetryScheduler
from autopilot.mavlink.version import autopilot_version
from autopilot.mavlink.wire import Encoder, mav
from autopilot.paramstore import ParamStore
from autopilot.vocabulary import mission as voc
from autopilot.vocabulary.mission import MissionLimits
from autopilot.vocabulary.modes import Mode


class Vehicle:
    """What the autopilot process wires together (minus the controller)."""

    def __init__(self, store: ParamStore) -> None:
        texts = StatusTexts()
        self.params = ParamServer(store.values, texts=texts)
        self.params.add_listener(store.set)
        self.missions = MissionServer(limits=lambda: MissionLimits.from_params(self.params.values), texts=texts)
        self.telemetry = TelemetryScheduler()
        self.mode = Mode.MANUAL
        commands = CommandDispatcher(texts)
        commands.register_all(MessageRequests(
            {mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION: lambda cmd: [autopilot_version()]}, self.telemetry,
        ).command_handlers())
        commands.register_all(self.telemetry.command_handlers())
        modes = ModeRequests(self._set_mode, texts)
        commands.register_all(modes.command_handlers())
        self.gcs_link = LinkMonitor.watching_gcs()
        self.router = Router(1, 1)
        for machine in (self.params, self.missions, commands, modes, self.telemetry):
            self.router.add(machine)
        self.heartbeat_at = 0.0

    def _set_mode(self, mode: Mode) -> str | None:
        if mode is Mode.AUTO and not self.missions.waypoints:
            return "no mission loaded"
        self.mode = mode
        return None

    def handle(self, msg, now):
        self.gcs_link.handle(msg, now)
        return self.router.handle(msg, now)

    def poll(self, now):
        out = self.router.poll(now)
        if mav.MAVLINK_MSG_ID_HEARTBEAT in self.telemetry.due(now):
            out.append(mav.MAVLink_heartbeat_message(
                mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                int(self.mode), mav.MAV_STATE_STANDBY, 3))
        return out


class Gcs:
    def __init__(self) -> None:
        self.params = ParamClient()
        self.missions = MissionClient()
        self.link = LinkMonitor.watching_vehicle(sysid=1)
        self.router = Router(255, 190)
        self.router.add(self.params)
        self.router.add(self.missions)
        self.events = []
        self.heartbeat_at = -1.0

    def handle(self, msg, now):
        self.events += self.link.handle(msg, now)
        return self.router.handle(msg, now)

    def poll(self, now):
        out = self.router.poll(now)
        if now - self.heartbeat_at >= 1.0:
            self.heartbeat_at = now
            out.append(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
        self.events += self.link.poll(now)
        return out


def test_a_signed_lossy_session(duplex, tmp_path):
    key = key_from_passphrase("dive safe")
    store = ParamStore(tmp_path / "vehicle.parm")
    store.load()
    vehicle, gcs = Vehicle(store), Gcs()
    link = duplex(vehicle, gcs, loss=0.3, seed=11, signing=(Signing(key), Signing(key)))

    link.exchange(gcs.params.fetch_all(link.now))
    link.run(lambda: not gcs.params.fetching)
    assert any(isinstance(e, FetchDone) and e.complete for e in gcs.params.take_events())

    link.exchange(gcs.params.set("DEPTH_MAX", 2.0, link.now))
    link.run(lambda: not gcs.params.pending_sets)
    [result] = [e for e in gcs.params.take_events() if isinstance(e, SetResult)]
    assert result.outcome is SetOutcome.ACCEPTED
    assert ParamStore(tmp_path / "vehicle.parm").load()["DEPTH_MAX"] == 2.0  # persisted

    # The new DEPTH_MAX is a mission limit at once: 2.5 m is now too deep.
    link.exchange(gcs.missions.upload(voc.encode([voc.Waypoint(depth=2.5)]), link.now))
    link.run(lambda: not gcs.missions.busy)
    [refused] = [e for e in gcs.missions.take_events() if isinstance(e, MissionDone)]
    # (the STATUSTEXT with the reason may be lost on this link; the ACK code is retried until heard)
    assert not refused.ok and refused.code == mav.MAV_MISSION_INVALID_PARAM7

    link.exchange(gcs.missions.upload(voc.encode(voc.paper_trajectory()), link.now))
    link.run(lambda: not gcs.missions.busy)
    [done] = [e for e in gcs.missions.take_events() if isinstance(e, MissionDone)]
    assert done.ok and len(vehicle.missions.waypoints) == 3

    link.run(lambda: vehicle.gcs_link.connected and gcs.link.connected, t_max=link.now + 10)
    assert any(isinstance(e, PeerFound) for e in gcs.events)
    assert gcs.link.last_heartbeat().custom_mode == Mode.MANUAL

    # An attacker without the key is ignored and counted.
    intruder = Encoder(255, 190).pack(mav.MAVLink_param_set_message(1, 1, b"DEPTH_MAX", 200.0, 9))
    assert link.vehicle.intake.feed(intruder) == []
    assert link.vehicle.intake.stats.bad_signature == 1 and vehicle.params.values["DEPTH_MAX"] == 2.0
