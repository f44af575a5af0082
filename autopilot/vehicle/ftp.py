"""MAVFTP without a file system: every request is answered at once, so clients fall back quickly.

MAVProxy (and QGroundControl) first try to fetch parameters over MAVFTP (``@PARAM/param.pck``). A
vehicle that ignores FILE_TRANSFER_PROTOCOL makes them wait for their FTP timeout — seconds —
before they use PARAM_REQUEST_LIST. This vehicle has no files to offer, so it NAKs every open,
read, list and write with ``FileNotFound`` (``UnknownCommand`` for other operations) and ACKs
session resets, which is what an ArduPilot board with no SD card does.

Payload layout (MAVLink FTP): seq u16, session u8, opcode u8, size u8, req_opcode u8,
burst_complete u8, padding u8, offset u32, data[239].
"""

from __future__ import annotations

import struct

from autopilot.mavlink.wire import Message, mav

_HEADER = struct.Struct("<HBBBBBBI")
OP_TERMINATE_SESSION = 1
OP_RESET_SESSIONS = 2
OP_ACK = 128
OP_NAK = 129
ERR_UNKNOWN_COMMAND = 7
ERR_FILE_NOT_FOUND = 10
#: List, open (read/write), read, burst read, create, write, remove, rename, CRC, list-with-time.
_FILE_OPS = frozenset({3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16})
PAYLOAD_LEN = 251


def reply(msg: Message) -> Message | None:
    """The answer to one FILE_TRANSFER_PROTOCOL request (None for a malformed one)."""
    payload = bytes(msg.payload)
    if len(payload) < _HEADER.size:
        return None
    seq, session, opcode, _size, _req, _burst, _pad, _offset = _HEADER.unpack_from(payload)
    if opcode in (OP_TERMINATE_SESSION, OP_RESET_SESSIONS):
        body = _HEADER.pack((seq + 1) % 65536, session, OP_ACK, 0, opcode, 0, 0, 0)
    else:
        err = ERR_FILE_NOT_FOUND if opcode in _FILE_OPS else ERR_UNKNOWN_COMMAND
        body = _HEADER.pack((seq + 1) % 65536, session, OP_NAK, 1, opcode, 0, 0, 0) + bytes([err])
    data = list(body.ljust(PAYLOAD_LEN, b"\0"))
    return mav.MAVLink_file_transfer_protocol_message(0, msg.get_srcSystem(), msg.get_srcComponent(), data)
