"""Helpers for the GCS's pilot tests: wait on the app without sleeping blindly, read widget text."""

from __future__ import annotations

import time
from collections.abc import Callable

from rich.text import Text
from textual.pilot import Pilot
from textual.widget import Widget
from textual.widgets import Input, Static

from rovgcs.widgets.plots import TimePlot
from rovgcs.widgets.readout import Readout


async def wait_for(pilot: Pilot, predicate: Callable[[], bool], timeout: float = 5.0, what: str = "") -> None:
    """Let the app run until ``predicate()`` holds; fail after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        await pilot.pause(0.05)
    assert predicate(), f"timed out after {timeout} s waiting for {what or predicate}"


async def answer(pilot: Pilot, text: str) -> None:
    """Put ``text`` in the open prompt (typing it key by key is slow in a busy process) and press Enter."""
    pilot.app.screen.query_one("#answer", Input).value = text
    await pilot.press("enter")


def text_of(widget: Widget) -> str:
    """The plain text a Static, a Readout or a plot shows (what the user reads)."""
    if isinstance(widget, Readout):
        return widget.plain
    if isinstance(widget, TimePlot):
        return widget.text
    if isinstance(widget, Static):
        content = widget.render()
        return content.plain if isinstance(content, Text) else str(content)
    return str(widget.render())
