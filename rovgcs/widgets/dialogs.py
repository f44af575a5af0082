"""Modal dialogs: a yes/no confirmation and a one-line prompt with validation."""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from typing import ClassVar

from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import Button, Input, Label, Static


class ConfirmScreen(ModalScreen[bool]):
    """Ask a yes/no question; ``y`` / Enter on Yes confirms, ``n`` / Escape declines."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("y", "answer(True)", "Yes"),
        Binding("n,escape", "answer(False)", "No"),
    ]

    def __init__(self, question: str, detail: str = "") -> None:
        super().__init__()
        self.question = question
        self.detail = detail

    def compose(self) -> ComposeResult:
        with Vertical(id="dialog"):
            yield Label(self.question, id="question")
            if self.detail:
                yield Static(self.detail, id="detail")
            with Horizontal(id="buttons"):
                yield Button("Yes (y)", id="yes", variant="warning")
                yield Button("No (n)", id="no", variant="primary")

    def on_mount(self) -> None:
        self.query_one("#no", Button).focus()  # the safe answer is the default

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss(event.button.id == "yes")

    def action_answer(self, answer: bool) -> None:
        self.dismiss(answer)


class PromptScreen(ModalScreen[str | None]):
    """Ask for one line of text; ``check`` returns an error to show, or None to accept.

    ``preview`` (optional) turns the text being typed into a few lines shown under the input, e.g.
    the stability margins a proposed gain would give.
    """

    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "cancel", "Cancel")]

    def __init__(self, prompt: str, value: str = "", check: Callable[[str], str | None] | None = None,
                 detail: str = "", preview: Callable[[str], str] | None = None) -> None:
        super().__init__()
        self.prompt = prompt
        self.value = value
        self.check = check
        self.detail = detail
        self.preview = preview

    def compose(self) -> ComposeResult:
        with Vertical(id="dialog"):
            yield Label(self.prompt, id="question")
            if self.detail:
                yield Static(self.detail, id="detail")
            yield Input(self.value, id="answer")
            yield Static("", id="error")
            if self.preview is not None:
                yield Static("", id="preview")

    def on_mount(self) -> None:
        if self.preview is not None:
            self._start_preview(self.value)

    def on_input_changed(self, event: Input.Changed) -> None:
        event.stop()
        self.query_one("#error", Static).update("")
        if self.preview is not None:
            self.query_one("#preview", Static).update("…")
            self._start_preview(event.value)

    def _start_preview(self, text: str) -> None:
        # The preview may take a while (a frequency response): compute it in a thread, latest text only.
        self.run_worker(lambda: self._compute_preview(text), thread=True, exclusive=True, group="preview",
                        exit_on_error=False)

    def _compute_preview(self, text: str) -> None:
        assert self.preview is not None
        try:
            result = self.preview(text)
        except Exception as exc:  # a preview that fails must not take the dialog down
            result = f"preview failed: {exc}"
        with contextlib.suppress(RuntimeError):  # the app closed meanwhile
            self.app.call_from_thread(self._show_preview, text, result)

    def _show_preview(self, text: str, result: str) -> None:
        if self.is_attached and self.query_one("#answer", Input).value == text:
            self.query_one("#preview", Static).update(result)

    def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        text = event.value
        error = self.check(text) if self.check is not None else None
        if error:
            self.query_one("#error", Static).update(error)
            return
        self.dismiss(text)

    def action_cancel(self) -> None:
        self.dismiss(None)
