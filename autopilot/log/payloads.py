"""Builders of the payloads whose shape is not a flat row of numbers (topics in vocabulary.topics).

Pure functions: they take plain values (or a pymavlink message, duck-typed) and return the dict that
``RunLogger.log`` expects. The controller tick and the SITL truth are flat dicts of the fields
declared in the vocabulary and need no builder.
"""

from __future__ import annotations

import base64
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict
from typing import Any, Protocol

from autopilot.vocabulary.mission import MissionItem, Waypoint
from autopilot.vocabulary.topics import LogLevel, log_level_from_mav_severity


def foxglove_time(time_ns: int) -> dict[str, int]:
    """Foxglove's ``time``: {sec, nsec} from integer nanoseconds since the epoch."""
    sec, nsec = divmod(int(time_ns), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def log_record(message: str, level: LogLevel | int = LogLevel.INFO, name: str = "autopilot",
               file: str = "", line: int = 0, time_ns: int | None = None) -> dict[str, Any]:
    """A ``/log`` payload (``foxglove.Log``); ``time_ns`` defaults to now (epoch)."""
    return {
        "timestamp": foxglove_time(time.time_ns() if time_ns is None else time_ns),
        "level": int(level),
        "message": str(message),
        "name": name,
        "file": file,
        "line": int(line),
    }


def statustext_record(severity: int, text: str, name: str = "autopilot",
                      time_ns: int | None = None) -> dict[str, Any]:
    """A ``/log`` payload for a STATUSTEXT (MAV_SEVERITY mapped to the Foxglove level)."""
    return log_record(text, log_level_from_mav_severity(severity), name, time_ns=time_ns)


def params_record(values: Mapping[str, float], version: int, changed: Iterable[str] | None = None,
                  source: str = "") -> dict[str, Any]:
    """A ``/params`` payload: the whole set, its version, what changed (default: everything)."""
    full = {name: float(v) for name, v in values.items()}
    return {
        "version": int(version),
        "values": full,
        "changed": sorted(full) if changed is None else list(changed),
        "source": source,
    }


def mission_record(waypoints: Sequence[Waypoint], items: Sequence[MissionItem] = (),
                   source: str = "") -> dict[str, Any]:
    """A ``/mission`` payload: decoded legs and the raw mission items."""
    return {
        "waypoints": [{"depth": float(w.depth), "rate": float(w.rate), "hold": float(w.hold)}
                      for w in waypoints],
        "items": [asdict(it) for it in items],
        "source": source,
    }


class MavlinkMessage(Protocol):
    """What :func:`mavlink_record` uses of a pymavlink message."""

    def get_type(self) -> str: ...
    def get_msgId(self) -> int: ...
    def get_srcSystem(self) -> int: ...
    def get_srcComponent(self) -> int: ...
    def get_seq(self) -> int: ...
    def get_msgbuf(self) -> bytes | bytearray: ...
    def to_dict(self) -> dict[str, Any]: ...


def mavlink_record(msg: MavlinkMessage, link: str = "", raw: bytes | None = None) -> dict[str, Any]:
    """A ``/mavlink/in`` or ``/mavlink/out`` payload from a pymavlink message.

    ``raw`` is the frame as it was on the wire when the caller has it (else the message's buffer).
    Byte-string fields (rare: e.g. raw data arrays) are kept as base64 by the encoder.
    """
    fields = msg.to_dict()
    fields.pop("mavpackettype", None)
    frame = raw if raw is not None else msg.get_msgbuf()
    return {
        "msg_type": msg.get_type(),
        "msg_id": int(msg.get_msgId()),
        "sysid": int(msg.get_srcSystem()),
        "compid": int(msg.get_srcComponent()),
        "seq": int(msg.get_seq()),
        "link": link,
        "fields": fields,
        "raw": base64.b64encode(bytes(frame or b"")).decode("ascii"),
    }


def tick_record(tick: int, t_sim: float, dt: float, inputs: Any, outputs: Any, *, mode: int, armed: bool,
                params_version: int) -> dict[str, Any]:
    """A ``/controller/tick`` payload from the controller's ``ControlInputs`` and ``ControlOutputs``.

    The one place where the core's attribute names meet the log's field names (``depth`` is logged
    as ``depth_meas``). Values are passed through unconverted, so the log holds exactly what the
    controller saw and produced; only the flags are made int/bool for the schema.
    """
    o = outputs
    return {
        "tick": int(tick), "t_sim": t_sim, "dt": dt,
        "depth_meas": inputs.depth, "ref": inputs.ref, "ref_rate": inputs.ref_rate,
        "roll": inputs.roll, "pitch": inputs.pitch, "active": bool(inputs.active),
        "mode": int(mode), "armed": bool(armed), "params_version": int(params_version),
        "z_obs": o.z_obs, "w_obs": o.w_obs, "z_hat": o.z_hat, "w_hat": o.w_hat,
        "theta_hat": o.theta_hat, "sigma_hat": o.sigma_hat, "u_a": o.u_a, "u_m": o.u_m, "u_pid": o.u_pid,
        "force_cmd": o.force_cmd, "force": o.force, "volts1": o.volts1, "volts2": o.volts2,
        "saturated": int(o.saturated),
        "pid_integral": o.pid_integral, "pid_d_filt": o.pid_d_filt, "xfer_bump": o.xfer_bump,
    }
