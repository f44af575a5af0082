"""A MAVLink peer on 127.0.0.1 for the GCS's live-link tests, until ``rov-autopilot --sitl`` exists.

It is a real MAVLink 2 endpoint on a real UDP socket, answering with the project's own vehicle-side
protocol machines (:class:`ParamServer`, :class:`MissionServer`), plus heartbeats, COMMAND_ACKs and
50 Hz telemetry of a first-order depth response. Only the vehicle's dynamics are stand-ins; the
end-to-end test against the real process replaces it once that process lands.
"""

from __future__ import annotations

import collections
import queue
import socket
import threading
import time
from collections.abc import Callable, Mapping

from autopilot.core.trajectory import Trajectory
from autopilot.mavlink.intake import FrameIntake
from autopilot.mavlink.mission_server import MissionServer
from autopilot.mavlink.params_server import ParamServer
from autopilot.mavlink.statustext import Severity, StatusTexts
from autopilot.mavlink.wire import Encoder, Message, mav
from autopilot.vocabulary.mission import MissionLimits
from autopilot.vocabulary.modes import (
    MAV_AUTOPILOT_ARDUPILOTMEGA,
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    MAV_MODE_FLAG_SAFETY_ARMED,
    MAV_TYPE_SUBMARINE,
    Mode,
)
from autopilot.vocabulary.params import PARAMS, ParamSpec

#: Telemetry rate for tests that are about something else: the pilot waits for an idle process after
#: every key, and 50 Hz of telemetry decoded in the same process keeps it busy.
QUIET_HZ = 2.0


class PeerVehicle:
    """Sends to ``udp 127.0.0.1:gcs_port`` from its own ephemeral port, like ``udpout`` does."""

    def __init__(self, gcs_port: int, *, rate_hz: float = 50.0, heartbeat_hz: float = 5.0,
                 drop: Callable[[Message], bool] | None = None,
                 param_table: Mapping[str, ParamSpec] = PARAMS) -> None:
        self.gcs = ("127.0.0.1", gcs_port)
        self.rate_hz = rate_hz
        self.heartbeat_hz = heartbeat_hz
        self.drop = drop
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.005)
        self.texts = StatusTexts()
        self.params = ParamServer(table=param_table, texts=self.texts)
        self.mission = MissionServer(limits=lambda: MissionLimits.from_params(dict(self.params.values)),
                                     texts=self.texts)
        self.encoder = Encoder(1, mav.MAV_COMP_ID_AUTOPILOT1)
        self.intake = FrameIntake()
        self.armed = False
        self.failsafe = False
        self.sensor_ok = True
        self.mode = Mode.MANUAL
        self.depth = 0.0
        self.reference = 0.0
        self.auto_start: float | None = None
        #: SYS_STATUS: loop overruns (errors_count1) and battery (volts, amps, %), None = no sensor (65535/-1).
        self.overruns = 0
        self.battery: tuple[float, float, int] | None = None
        self.load = 0.1
        self.received: list[Message] = []
        self.sent = 0
        #: When each message type (NAMED_VALUE_FLOAT: type and name) was last sent (monotonic, newest
        #: last): what the peer really sent, which a loaded machine makes less than the rate asked for.
        self.sent_at: dict[str, collections.deque[float]] = collections.defaultdict(
            lambda: collections.deque(maxlen=256))
        self.silent = threading.Event()  # set: send nothing (a lost link)
        self.outbox: queue.Queue[Message] = queue.Queue()  # sent by the peer's own thread (one encoder)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="peer vehicle", daemon=True)

    def __enter__(self) -> PeerVehicle:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.sock.close()

    def say(self, text: str, severity: Severity = Severity.INFO) -> None:
        """Queue a STATUSTEXT (from any thread)."""
        for msg in self.texts.make(text, severity):
            self.outbox.put(msg)

    def commands(self, msg_type: str) -> list[Message]:
        return [m for m in list(self.received) if m.get_type() == msg_type]

    def send(self, msgs: list[Message]) -> None:
        if self.silent.is_set():
            return
        for msg in msgs:
            frame = self.encoder.pack(msg)  # a dropped frame still uses its sequence number
            if self.drop is not None and self.drop(msg):
                continue
            self.sock.sendto(frame, self.gcs)
            self.sent += 1
            kind = msg.get_type()
            if kind == "NAMED_VALUE_FLOAT":  # one stream per name, as the GCS's inspector counts them
                name = msg.name.decode() if isinstance(msg.name, bytes) else msg.name
                kind = f"{kind} {name.rstrip(chr(0))}"
            self.sent_at[kind].append(time.monotonic())

    def _command(self, msg: Message, now: float) -> list[Message]:
        result = mav.MAV_RESULT_ACCEPTED
        out: list[Message] = []
        if msg.command == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            self.armed = msg.param1 == 1.0
            out += self.texts.make("Armed" if self.armed else "Disarmed", Severity.INFO)
        elif msg.command == mav.MAV_CMD_DO_SET_MODE:
            try:
                mode = Mode(int(msg.param2))
            except ValueError:
                result = mav.MAV_RESULT_DENIED
            else:
                if mode is Mode.AUTO and not self.mission.waypoints:
                    result = mav.MAV_RESULT_DENIED
                    out += self.texts.make("AUTO refused: no mission", Severity.WARNING)
                else:
                    self.mode = mode
                    self.auto_start = now if mode is Mode.AUTO else self.auto_start
        else:
            result = mav.MAV_RESULT_UNSUPPORTED
        return [*out, mav.MAVLink_command_ack_message(msg.command, result)]

    def _telemetry(self, now: float, boot: float) -> list[Message]:
        ms = int((now - boot) * 1000)
        if self.armed and self.mode is Mode.AUTO and self.mission.waypoints and self.auto_start is not None:
            traj = Trajectory(self.mission.waypoints)
            tau = now - self.auto_start
            self.reference = traj.sample(tau)[0]
            # MISSION_CURRENT follows the leg being flown, by item seq, as the vehicle reports it.
            leg = min(traj.leg_at(tau), len(traj.waypoints) - 1)
            self.mission.set_current(self.mission.leg_seqs[leg])
        if self.armed:
            self.depth += (self.reference - self.depth) * min(1.0, 2.0 / self.rate_hz)
        pwm = int(1500 + 400 * max(-1.0, min(1.0, 2.0 * (self.reference - self.depth))))
        named = [("THETA_HAT", 0.1), ("SIGMA_HAT", -1.2), ("U_A", 0.3), ("U_M", -0.2), ("U_PID", 0.05),
                 ("FORCE", 1.2)]
        return [
            mav.MAVLink_local_position_ned_message(ms, 0.0, 0.0, self.depth, 0.0, 0.0, 0.0),
            mav.MAVLink_position_target_local_ned_message(ms, mav.MAV_FRAME_LOCAL_NED, 0b110111111011,
                                                          0.0, 0.0, self.reference, 0, 0, 0, 0, 0, 0, 0, 0),
            mav.MAVLink_servo_output_raw_message(ms * 1000, 0, pwm, pwm, 0, 0, 0, 0, 0, 0),
            mav.MAVLink_attitude_message(ms, 0.01, -0.02, 0.0, 0.0, 0.0, 0.0),
            *(mav.MAVLink_named_value_float_message(ms, n.encode(), v) for n, v in named),
            mav.MAVLink_vfr_hud_message(0.0, 0.0, 0, 0, -self.depth, 0.0),
        ]

    def _heartbeat(self) -> Message:
        base = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        state = mav.MAV_STATE_ACTIVE if self.armed else mav.MAV_STATE_STANDBY
        if self.failsafe:
            state = mav.MAV_STATE_CRITICAL
        return mav.MAVLink_heartbeat_message(MAV_TYPE_SUBMARINE, MAV_AUTOPILOT_ARDUPILOTMEGA, base,
                                             int(self.mode), state, 3)

    def _sys_status(self) -> Message:
        sensor = mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
        volts, amps, remaining = (0xFFFF, -1, -1) if self.battery is None else (
            round(self.battery[0] * 1000), round(self.battery[1] * 100), self.battery[2])
        return mav.MAVLink_sys_status_message(sensor, sensor, sensor if self.sensor_ok else 0, round(self.load * 1000),
                                              volts, amps, remaining, 0, 0, self.overruns, 0, 0, 0)

    def _run(self) -> None:
        boot = time.monotonic()
        next_tel = next_hb = boot
        while not self._stop.is_set():
            now = time.monotonic()
            try:
                data = self.sock.recv(4096)
            except (TimeoutError, BlockingIOError):
                data = b""
            except OSError:
                return
            for msg in self.intake.feed(data) if data else ():
                self.received.append(msg)
                msg_id = msg.get_msgId()
                if msg_id in ParamServer.handles:
                    self.send(self.params.handle(msg, now))
                elif msg_id in MissionServer.handles:
                    self.send(self.mission.handle(msg, now))
                elif msg_id == mav.MAVLINK_MSG_ID_COMMAND_LONG:
                    self.send(self._command(msg, now))
                elif msg_id == mav.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED and self.mode is Mode.GUIDED:
                    self.reference = float(msg.z)  # like the vehicle: set-points count only in GUIDED
            self.send(self.params.poll(now) + self.mission.poll(now))
            # Held while silent, and sent first on the return (before the heartbeat that may be due).
            while not self.outbox.empty() and not self.silent.is_set():
                self.send([self.outbox.get_nowait()])
            if now >= next_hb:
                next_hb = now + 1.0 / self.heartbeat_hz
                self.send([self._heartbeat(), self.mission.current_message(), self._sys_status()])
            if now >= next_tel:
                next_tel += 1.0 / self.rate_hz
                if next_tel < now:  # fell behind (a loaded test machine): do not burst
                    next_tel = now + 1.0 / self.rate_hz
                self.send(self._telemetry(now, boot))


def wait_until(predicate: Callable[[], bool], timeout: float = 5.0) -> bool:
    """Poll ``predicate`` until true or ``timeout`` (s); for threads outside the app."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.01)
    return predicate()

