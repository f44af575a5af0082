"""The pilot's key presses wait until the app has handled them, not until the process is idle.

Textual's pilot, after each key, waits until the *process* has used almost no CPU for 20 ms, at
most 1 s (``textual._wait.wait_for_idle``, twice per key). While a vehicle talks to the GCS the
process is never idle (the peer vehicle's thread, the link's reader, the preview workers, the
telemetry the app draws), so every key cost the full 2 s: about 220 s of the GCS tests, measured.

Here the same two waits end when what the key set off in the app has been handled: every message
pump of the app and of its current screen's widgets has processed what was queued (each one runs
a callback queued behind its messages, as the pilot's own ``_wait_for_screen`` does), and two such
rounds in a row leave every queue empty (a handler that was still running has finished and posted
nothing more). Still at least 20 ms and at most textual's 1 s. What a key sets off outside the
app's loop (a reply from the vehicle, a worker thread's result) was never covered by this wait:
the tests wait for it with ``wait_for`` on what the operator would see.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import Iterator

import pytest
import textual._context
import textual._wait
import textual.app
import textual.pilot
from textual.message_pump import MessagePump

GRANULARITY = 1 / 50  # s: textual's SLEEP_GRANULARITY, the shortest wait after a key


def _pumps(app: textual.app.App[object]) -> list[MessagePump]:
    try:
        return [app, *app.screen.walk_children(with_self=True)]
    except Exception:  # no screen (the app is closing): the app alone
        return [app]


async def _one_round(pumps: list[MessagePump], timeout: float) -> None:
    """Until each pump has run a callback queued behind everything it holds now (at most ``timeout``)."""
    done = asyncio.Event()
    left = 0

    def one_done() -> None:
        nonlocal left
        left -= 1
        if left == 0:
            done.set()

    for pump in pumps:
        if pump.call_later(one_done):
            left += 1
    if left:
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(done.wait(), max(timeout, 0.0))


async def app_settled(min_sleep: float = GRANULARITY, max_sleep: float = 1.0) -> None:
    """Until the active app has handled what it was sent (at least ``min_sleep``, at most ``max_sleep`` s)."""
    try:
        app = textual._context.active_app.get()
    except LookupError:  # not under App.run_test / run(auto_pilot=...): textual's own rule
        await textual._wait.wait_for_idle(min_sleep, max_sleep)
        return
    deadline = time.monotonic() + max_sleep
    await asyncio.sleep(max(min_sleep, GRANULARITY))  # the driver posts the key from another task
    empty_rounds = 0
    while empty_rounds < 2 and time.monotonic() < deadline:
        await _one_round(_pumps(app), deadline - time.monotonic())
        empty = not any(p.message_queue_size for p in _pumps(app))
        empty_rounds = empty_rounds + 1 if empty else 0


@pytest.fixture(autouse=True)
def keys_wait_for_the_app(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    # raising=True (the default): a Textual without these names fails here, loudly, instead of going slow.
    monkeypatch.setattr(textual.app, "wait_for_idle", app_settled)
    monkeypatch.setattr(textual.pilot, "wait_for_idle", app_settled)
    yield
