"""A block of text updated at the redraw rate without relayout.

``Static.update`` asks for a layout pass each time (its size may change), and a layout pass
re-renders the whole screen, scroll bars included: at 10 Hz that costs more than the plots. A
readout has a fixed size (from the CSS) and only repaints itself, and only when its text changed.
"""

from __future__ import annotations

from rich.text import Text
from textual.widget import Widget


class Readout(Widget):
    """Fixed-size text; :meth:`show` repaints only when the text differs."""

    DEFAULT_CSS = """
    Readout { height: 1; }
    """

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self._text: Text = Text()

    def show(self, text: Text | str) -> None:
        new = text if isinstance(text, Text) else Text(text)
        if new == self._text:
            return
        self._text = new
        self.refresh()

    @property
    def plain(self) -> str:
        return self._text.plain

    def render(self) -> Text:
        return self._text
