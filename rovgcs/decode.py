"""MAVLink messages → :class:`~rovgcs.state.VehicleState`, plot samples and inspector statistics.

Pure functions of the messages (no socket, no clock of its own): the live link's worker thread calls
them and posts the results. Dispatch is on the message id, with pymavlink's named constants.

What the vehicle sends, and where it lands (DESIGN.md, "Interoperability choices"):

* HEARTBEAT → armed, mode (ArduSub custom mode), system status (CRITICAL/EMERGENCY = failsafe);
* LOCAL_POSITION_NED.z → depth (positive down), vz → depth rate; each one closes a plot sample;
* VFR_HUD.alt = −depth, used only by a vehicle that sends no LOCAL_POSITION_NED;
* POSITION_TARGET_LOCAL_NED.z → reference depth;
* SERVO_OUTPUT_RAW → thrust per vertical thruster, as a fraction of full scale around 1500 µs;
* NAMED_VALUE_FLOAT THETA_HAT, SIGMA_HAT, U_A, U_M, U_PID, FORCE → the controller's internals;
* MISSION_CURRENT → mission progress; STATUSTEXT (chunks joined) → the message log; SYS_STATUS →
  depth-sensor health; SCALED_PRESSURE2.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.mavlink.statustext import StatusTextJoiner
from autopilot.vocabulary.modes import MAV_MODE_FLAG_SAFETY_ARMED
from autopilot.vocabulary.telemetry import NAMED_VALUES, PWM_STOP, PWM_SWING
from rovgcs.state import InspectorRow, Sample, VehicleState

#: SERVO_OUTPUT_RAW channels of the vertical thrusters (1-based), in the order of THR_T1, THR_T2.
THRUSTER_CHANNELS = (1, 2)

#: The vehicle's NAMED_VALUE_FLOAT names (its telemetry module) → VehicleState fields, in order.
_NAMED_FIELDS = dict(NAMED_VALUES)

MAV_TYPE_GCS = mavlink.MAV_TYPE_GCS


@dataclass(frozen=True)
class StatusText:
    """A STATUSTEXT line with the MAV_SEVERITY (0 emergency … 7 debug)."""

    time: float
    severity: int
    text: str


def pwm_to_fraction(pwm: float) -> float:
    """Thruster command as a fraction of full scale (−1 … 1); 0 (channel unused) gives NaN."""
    if pwm <= 0:
        return math.nan
    return max(-1.0, min(1.0, (pwm - PWM_STOP) / PWM_SWING))


def _text(value: Any) -> str:
    if isinstance(value, bytes):
        value = value.decode("utf-8", "replace")
    return str(value).rstrip("\x00").strip()


class TelemetryDecoder:
    """Folds the vehicle's messages into one :class:`VehicleState` and yields plot samples."""

    def __init__(self, thruster_channels: tuple[int, ...] = THRUSTER_CHANNELS) -> None:
        self.state = VehicleState()
        self.thruster_channels = thruster_channels
        self._has_local_position = False
        self._texts = StatusTextJoiner()
        self._handlers: dict[int, Callable[[Any], Sample | StatusText | None]] = {
            mavlink.MAVLINK_MSG_ID_HEARTBEAT: self._heartbeat,
            mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self._local_position,
            mavlink.MAVLINK_MSG_ID_VFR_HUD: self._vfr_hud,
            mavlink.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: self._target,
            mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: self._servos,
            mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: self._named_value,
            mavlink.MAVLINK_MSG_ID_ATTITUDE: self._attitude,
            mavlink.MAVLINK_MSG_ID_SYS_STATUS: self._sys_status,
            mavlink.MAVLINK_MSG_ID_SCALED_PRESSURE2: self._pressure,
            mavlink.MAVLINK_MSG_ID_MISSION_CURRENT: self._mission_current,
            mavlink.MAVLINK_MSG_ID_STATUSTEXT: self._statustext,
        }

    def apply(self, msg: Any) -> Sample | StatusText | None:
        """Update the state from one message; return a plot sample or a status line when it makes one."""
        handler = self._handlers.get(msg.get_msgId())
        return handler(msg) if handler is not None else None

    # --- handlers ----------------------------------------------------------------------------

    def _heartbeat(self, msg: Any) -> None:
        if msg.type == MAV_TYPE_GCS:
            return None  # another ground station on the link, not the vehicle
        s = self.state
        s.armed = bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED)
        s.custom_mode = int(msg.custom_mode)
        s.system_status = int(msg.system_status)
        return None

    def _sample(self) -> Sample:
        s = self.state
        return Sample(s.time, s.depth, s.reference, s.thrust, s.theta_hat, s.sigma_hat, s.force)

    def _local_position(self, msg: Any) -> Sample:
        self._has_local_position = True
        s = self.state
        s.time = msg.time_boot_ms / 1000.0
        s.depth = float(msg.z)
        s.depth_rate = float(msg.vz)
        return self._sample()

    def _vfr_hud(self, msg: Any) -> None:
        if not self._has_local_position:
            self.state.depth = -float(msg.alt)
        return None

    def _target(self, msg: Any) -> None:
        self.state.reference = float(msg.z)
        return None

    def _servos(self, msg: Any) -> None:
        self.state.thrust = tuple(pwm_to_fraction(getattr(msg, f"servo{c}_raw")) for c in self.thruster_channels)
        return None

    def _named_value(self, msg: Any) -> None:
        name = _text(msg.name)
        attr = _NAMED_FIELDS.get(name)
        if attr is not None:
            setattr(self.state, attr, float(msg.value))
        else:
            self.state.extra[name] = float(msg.value)
        return None

    def _attitude(self, msg: Any) -> None:
        self.state.roll = float(msg.roll)
        self.state.pitch = float(msg.pitch)
        return None

    def _sys_status(self, msg: Any) -> None:
        # UINT16_MAX means "not measured".
        self.state.battery_v = math.nan if msg.voltage_battery == 0xFFFF else msg.voltage_battery / 1000.0
        sensor = mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
        if msg.onboard_control_sensors_present & sensor:
            self.state.depth_sensor_ok = bool(msg.onboard_control_sensors_health & sensor)
        return None

    def _pressure(self, msg: Any) -> None:
        self.state.pressure_hpa = float(msg.press_abs)
        self.state.water_temp_c = msg.temperature / 100.0
        return None

    def _mission_current(self, msg: Any) -> None:
        self.state.mission_seq = int(msg.seq)
        total = getattr(msg, "total", 0)
        # MAVLink 2 extension: UINT16_MAX or 0 when the vehicle does not say.
        if total and total != 0xFFFF:
            self.state.mission_total = int(total)
        return None

    def _statustext(self, msg: Any) -> StatusText | None:
        text = self._texts.feed(msg)  # long texts come in 50-character chunks
        if text is None:
            return None
        return StatusText(self.state.time, int(msg.severity), text.strip())


def format_field(value: Any) -> str:
    """A message field as the inspector shows it (floats to 6 significant digits, arrays shortened)."""
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (bytes, str)):
        return _text(value)
    if isinstance(value, (list, tuple)):
        shown = ", ".join(format_field(v) for v in value[:8])
        return f"[{shown}{', …' if len(value) > 8 else ''}]"
    return str(value)


class MessageStats:
    """Counts every message type seen and its rate between two snapshots; keeps its last fields."""

    def __init__(self) -> None:
        self._count: dict[str, int] = {}
        self._last: dict[str, Any] = {}
        self._counted_at_snapshot: dict[str, int] = {}
        self._rates: dict[str, float] = {}
        self._snapshot_time: float | None = None

    #: Messages that carry a name of their own: one inspector row per name ("NAMED_VALUE_FLOAT THETA_HAT").
    NAMED = frozenset({mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT, mavlink.MAVLINK_MSG_ID_NAMED_VALUE_INT})

    def add(self, msg: Any) -> None:
        name = msg.get_type()
        if msg.get_msgId() in self.NAMED:
            name = f"{name} {_text(msg.name)}"
        self._count[name] = self._count.get(name, 0) + 1
        self._last[name] = msg

    @property
    def total(self) -> int:
        return sum(self._count.values())

    def snapshot(self, now: float) -> tuple[InspectorRow, ...]:
        """Rows sorted by name, with each rate measured since the previous snapshot."""
        if self._snapshot_time is not None and now > self._snapshot_time:
            dt = now - self._snapshot_time
            self._rates = {n: (c - self._counted_at_snapshot.get(n, 0)) / dt for n, c in self._count.items()}
        self._snapshot_time = now
        self._counted_at_snapshot = dict(self._count)
        rows = []
        for name in sorted(self._count):
            fields = tuple((k, format_field(v)) for k, v in self._last[name].to_dict().items()
                           if k != "mavpackettype")
            rows.append(InspectorRow(name, self._count[name], self._rates.get(name, 0.0), fields))
        return tuple(rows)
