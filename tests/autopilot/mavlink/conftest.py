"""Test harness: real pymavlink frames between clock-free machines, with optional loss.

Every message goes through an Encoder (MAVLink 2 framing, sequence numbers) and a FrameIntake
(pymavlink's parser), so the machines see exactly what a socket would give them.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import pytest

from autopilot.mavlink.intake import FrameIntake
from autopilot.mavlink.signing import Signing
from autopilot.mavlink.wire import Encoder, Message

Handler = Callable[[Message, float], list[Message]]

#: Wall-clock time of simulated time 0 (for signing timestamps): 2024-01-01.
UNIX_EPOCH = 1_704_067_200.0
Poller = Callable[[float], list[Message]]


@dataclass
class Side:
    """One end of the link: how it handles a message and what its timers send."""

    handle: Handler
    poll: Poller
    sysid: int
    compid: int
    signing: Signing | None = None
    encoder: Encoder = field(init=False)
    intake: FrameIntake = field(init=False)
    received: list[Message] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.encoder = Encoder(self.sysid, self.compid, signing=self.signing)
        self.intake = FrameIntake(signing=self.signing)


class Duplex:
    """A vehicle and a GCS joined by a zero-latency link that drops each frame with ``loss``."""

    def __init__(self, vehicle: Side, gcs: Side, loss: float = 0.0, seed: int = 1,
                 drop: Callable[[Message, Side], bool] | None = None) -> None:
        self.vehicle, self.gcs = vehicle, gcs
        self.loss = loss
        #: drop(msg, destination) -> True to lose that frame on purpose
        self.drop = drop
        self.rng = random.Random(seed)
        self.dropped = 0
        self.carried = 0
        self.now = 0.0

    def _carry(self, msgs: Iterable[Message], src: Side, dst: Side) -> list[Message]:
        replies: list[Message] = []
        for m in msgs:
            frame = src.encoder.pack(m, UNIX_EPOCH + self.now)
            if self.rng.random() < self.loss or (self.drop is not None and self.drop(m, dst)):
                self.dropped += 1
                continue
            self.carried += 1
            for decoded in dst.intake.feed(frame, UNIX_EPOCH + self.now):
                dst.received.append(decoded)
                replies.extend(dst.handle(decoded, self.now))
        return replies

    def exchange(self, from_gcs: Iterable[Message] = (), from_vehicle: Iterable[Message] = ()) -> None:
        """Deliver messages and every reply they cause, until the link is quiet."""
        to_vehicle, to_gcs = list(from_gcs), list(from_vehicle)
        for _ in range(100_000):
            if not to_vehicle and not to_gcs:
                return
            to_gcs.extend(self._carry(to_vehicle, self.gcs, self.vehicle))
            to_vehicle = []
            to_vehicle.extend(self._carry(to_gcs, self.vehicle, self.gcs))
            to_gcs = []
        raise AssertionError("the machines never stopped talking")

    def run(self, until: Callable[[], bool], dt: float = 0.01, t_max: float = 120.0) -> float:
        """Advance simulated time in ``dt`` steps, polling both sides, until ``until()`` or ``t_max``."""
        while not until():
            if self.now > t_max:
                raise AssertionError(f"not done after {t_max} simulated seconds")
            self.now += dt
            self.exchange(self.gcs.poll(self.now), self.vehicle.poll(self.now))
        return self.now


@pytest.fixture
def duplex() -> Callable[..., Duplex]:
    def make(vehicle: object, gcs: object, loss: float = 0.0, seed: int = 1,
             vehicle_ids: tuple[int, int] = (1, 1), gcs_ids: tuple[int, int] = (255, 190),
             drop: Callable[[Message, Side], bool] | None = None,
             signing: tuple[Signing | None, Signing | None] = (None, None)) -> Duplex:
        v = Side(vehicle.handle, vehicle.poll, *vehicle_ids, signing=signing[0])  # type: ignore[attr-defined]
        g = Side(gcs.handle, gcs.poll, *gcs_ids, signing=signing[1])  # type: ignore[attr-defined]
        return Duplex(v, g, loss, seed, drop)

    return make


@pytest.fixture
def carry() -> Callable[..., list[Message]]:
    """Encode messages as sender (sysid, compid) and decode them as a receiver would."""
    encoders: dict[tuple[int, int], Encoder] = {}
    intake = FrameIntake()

    def _carry(msgs: Iterable[Message], sysid: int = 255, compid: int = 190) -> list[Message]:
        enc = encoders.setdefault((sysid, compid), Encoder(sysid, compid))
        out: list[Message] = []
        for m in msgs:
            out.extend(intake.feed(enc.pack(m)))
        return out

    return _carry
