"""The line at the top of every screen: link health live, playback position in replay."""

from __future__ import annotations

from typing import TYPE_CHECKING

from textual.message import Message

from rovgcs import messages as m
from rovgcs.widgets.readout import Readout

if TYPE_CHECKING:
    from rovgcs.app import GcsApp


def playback_line(p: m.PlaybackChanged, description: str) -> str:
    state = "▶ playing" if p.playing else "⏸ paused"
    return f"REPLAY {description}  {p.position:7.1f} / {p.duration:.1f} s  ×{p.speed:g}  {state}"


class LinkBar(Readout):
    """Heartbeat age, loss and rate of the link (red when lost), or the replay's position."""

    app: GcsApp

    def on_mount(self) -> None:
        app = self.app
        self._render_link()
        app.events.subscribe(self, self._on_event)

    def _render_link(self) -> None:
        health = self.app.model.link
        self.show(health.summary())
        self.set_class(health.heartbeat_age is not None and not health.connected, "lost")
        self.set_class(health.connected, "ok")

    def _on_event(self, message: Message) -> None:
        if isinstance(message, m.LinkChanged):
            self._render_link()
        elif isinstance(message, m.PlaybackChanged):
            self.show(playback_line(message, self.app.source.description))
            self.set_class(False, "lost")
            self.set_class(True, "ok")
