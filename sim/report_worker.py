"""The process that draws ``rov-sim report``'s figure while the log is being read.

Importing matplotlib and its first drawing (fonts, the mathtext parser) cost about 1.2 s, as
much as reading an hour of log; one process would do them one after the other. :class:`ReportWorker`
starts a child process first thing; it imports matplotlib, warms it up and lays out the empty
Fig. 8 axes (:class:`sim.report.Fig8`) on the second core while the parent reads the log. The
parent sends the thinned curves as soon as it has them (a few thousand points a line, not the
trace), computes the metrics meanwhile, then sends the titles and the PNG's path; the child
draws, writes the file and answers. Measured in docs/logs.md.

Linux forks the child (it starts with numpy and the parent's modules already imported); other
systems spawn it. Where no core is free for it (:func:`core_is_free`), a child cannot be started,
or the child dies, the figure is drawn in the calling process instead: the same file, later.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import select
import signal
import sys
import threading
import time
import traceback
from collections.abc import Mapping, Sequence
from multiprocessing.connection import Connection
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from sim.report import Curves

#: How long the parent waits for the child to draw and write the PNG once it has everything.
DRAW_TIMEOUT_S = 120.0
#: How long the child waits for its copy's panel (c) (one draw: about 0.3 s) before drawing it itself.
LOWER_TIMEOUT_S = 30.0


def _context(method: str | None = None) -> Any:
    if method is None:
        method = "fork" if sys.platform.startswith("linux") else "spawn"
    return multiprocessing.get_context(method)


def _lean_matplotlib() -> None:
    """Import matplotlib without the keyword documentation of every artist's ``set()`` (a process that only draws).

    matplotlib builds it at import, for ``help()``: for each of its ~100 Artist classes it
    inspects every setter and formats a table (``matplotlib.artist.kwdoc``), 30–40 % of the
    import (0.3 s here). A drawing process has no use for it; only its docstrings differ (``set()``
    still takes every property). Done where the internals are as expected (matplotlib 3.x), and
    only in the child or the ``rov-sim report`` process itself: a program that imports matplotlib
    for anything else, or calls the report from Python, gets it untouched.
    tests/sim/test_report.py checks that the child's PNG equals, pixel for pixel, one drawn here.
    """
    if "matplotlib.artist" in sys.modules:  # (imported already: too late, and not ours to change)
        return
    try:
        import matplotlib.artist as artist
    except ImportError:  # pragma: no cover - matplotlib is a dependency
        return
    if callable(getattr(artist, "kwdoc", None)) and \
            hasattr(artist.Artist, "_update_set_signature_and_docstring"):
        artist.kwdoc = _no_kwdoc
        artist.Artist._update_set_signature_and_docstring = classmethod(lambda cls: None)


def _no_kwdoc(artist: Any) -> str:
    return ""


def _serve(conn: Connection, parent_end: Connection | None) -> None:
    """The child: warm matplotlib up, lay out the axes, then draw what the parent sends."""
    if parent_end is not None:
        parent_end.close()  # (forked: so that the parent's exit is seen as end of file)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # ^C is the parent's to handle; it ends this process
    try:
        _lean_matplotlib()
        from sim import report

        report.warm_up()
        fig = report.Fig8()
        curves, controller, events = conn.recv()
        fig.curves(curves, controller, events)
        with LowerPart.start(fig) as lower:  # panel (c), drawn meanwhile on the other core
            fig.draw(panels=None if lower is None else (0, 1))  # while the parent computes the metrics
            name, metrics, path = conn.recv()
            fig.titles(name, controller, metrics)
            joined = lower is not None and fig.join(lower.rows(fig))  # (if not, save() draws it all)
        fig.save(Path(path))
    except EOFError:  # the parent gave up (bad input, interrupted): nothing to draw
        return
    except OSError as exc:
        _answer(conn, ("oserror", exc.errno, exc.strerror or str(exc), exc.filename))
    except BaseException:
        _answer(conn, ("error", traceback.format_exc()))
    else:
        _answer(conn, ("done", "child and its copy" if joined else "child"))
    finally:
        conn.close()


class LowerPart:
    """Panel (c) of a Fig. 8 figure, drawn by a forked copy of the drawing process while it draws (a) and (b).

    The figure is the same objects in both processes (fork): the copy draws (c) alone, sends the
    rows below :meth:`sim.report.Fig8.join_row` through a pipe, and exits; the drawing process
    joins them to its own (:meth:`sim.report.Fig8.join`). Measured: (a)-(b) and (c) take 60 % and
    40 % of a whole draw. The copy's work is bounded (one draw of data it already holds), and
    it exits on its own even if the drawing process is killed (its pipe breaks).
    """

    def __init__(self, pid: int, fd: int) -> None:
        self._pid: int | None = pid
        self._fd = fd

    @classmethod
    def start(cls, fig: Any) -> contextlib.AbstractContextManager[LowerPart | None]:
        """A copy drawing ``fig``'s panel (c), or None where processes cannot be forked (not Linux)."""
        if not sys.platform.startswith("linux"):  # (fork is Linux's start method here; elsewhere unsafe)
            return contextlib.nullcontext()
        try:
            read_fd, write_fd = os.pipe()
        except OSError:  # (no descriptors to be had: this one draws everything)
            return contextlib.nullcontext()
        try:
            pid = os.fork()
        except OSError:  # (no process to be had)
            os.close(read_fd)
            os.close(write_fd)
            return contextlib.nullcontext()
        if pid == 0:  # pragma: no cover - the copy (coverage does not follow forks); checked by its pixels
            os.close(read_fd)
            _draw_lower(fig, write_fd)
        os.close(write_fd)
        return cls(pid, read_fd)

    def rows(self, fig: Any, timeout_s: float | None = None) -> Any:
        """The copy's rows, or None if it drew above the join or did not finish within ``timeout_s``.

        The copy has ended either way (killed if it was late: a stopped copy must not outlive
        this process). ``timeout_s``: default :data:`LOWER_TIMEOUT_S`.
        """
        import numpy as np

        shape = fig.pixels()[fig.join_row():].shape
        size = int(np.prod(shape))
        deadline = time.monotonic() + (LOWER_TIMEOUT_S if timeout_s is None else timeout_s)
        data = bytearray()
        late = False
        try:
            while len(data) <= size:  # (to the end of the pipe, and not beyond what fits)
                left = deadline - time.monotonic()
                if left <= 0 or not select.select([self._fd], [], [], left)[0]:
                    late = True
                    break
                piece = os.read(self._fd, min(1 << 20, size + 1 - len(data)))
                if not piece:
                    break
                data += piece
        finally:
            os.close(self._fd)
            self._reap(kill=late)
        if late or len(data) != size:
            return None
        return np.frombuffer(bytes(data), dtype=np.uint8).reshape(shape)

    def _reap(self, *, kill: bool) -> None:
        if self._pid is None:
            return
        if kill:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self._pid, signal.SIGKILL)
        with contextlib.suppress(ChildProcessError):  # (reaped already: SIGCHLD ignored)
            os.waitpid(self._pid, 0)
        self._pid = None

    def __enter__(self) -> LowerPart:
        return self

    def __exit__(self, *exc: object) -> None:
        if self._pid is not None:  # (not collected: the drawing process is giving up)
            with contextlib.suppress(OSError):
                os.close(self._fd)
            self._reap(kill=True)


def _draw_lower(fig: Any, fd: int) -> None:  # pragma: no cover - runs in the forked copy
    status = 1
    try:
        fig.draw(panels=(2,))
        lower = fig.lower_part()
        with open(fd, "wb", closefd=True) as pipe:
            if lower is not None:  # (else nothing: the drawing process draws the whole figure)
                pipe.write(memoryview(lower).cast("B"))
        status = 0
    finally:
        os._exit(status)  # no atexit handlers, no flushing of the drawing process's buffers


def _answer(conn: Connection, message: tuple[Any, ...]) -> None:
    with contextlib.suppress(OSError):  # (the parent is gone: no one to tell)
        conn.send(message)


def core_is_free(cores: int, others: float) -> bool:
    """Whether a second process would run beside this one rather than take turns with it.

    The child only pays on a core of its own: on a busy machine the two processes share the
    cores the others leave and, competing for the caches, cost 0.5–0.7 s more CPU in all than
    one process drawing after reading (docs/logs.md). ``others``: how many processes run beside
    this one (:func:`others_running`). Free: at least two cores, and more than one and a half
    of them left by the others.
    """
    return cores >= 2 and others < cores - 1.5


def others_running(samples: int = 10, interval_s: float = 0.002) -> float:
    """Processes running beside this one now: the mean of ``samples`` counts, ``interval_s`` apart.

    Linux's ``procs_running`` (/proc/stat, this process excluded), counted over 20 ms: a process
    that computes is counted in nearly every sample, one that waits on I/O or sleeps in as many
    as it runs, so the mean is how many cores the others take. The load average (elsewhere) lags
    by a minute both ways: it said "busy" for a minute after a benchmark's own previous command,
    and "free" a minute after the others had started.
    """
    counts: list[float] = []
    for k in range(max(1, samples)):
        if k:
            time.sleep(interval_s)
        try:
            with open("/proc/stat", encoding="ascii") as fh:
                counts.extend(float(line.split()[1]) - 1.0 for line in fh if line.startswith("procs_running "))
        except OSError:  # not Linux: the load average is what there is
            break
    if not counts:
        try:
            return max(os.getloadavg()[0] - 1.0, 0.0)
        except (AttributeError, OSError):  # pragma: no cover - no load average (Windows)
            return 0.0
    return max(sum(counts) / len(counts), 0.0)


class ReportWorker:
    """``with ReportWorker.start() as w: ...; w.curves(...); w.finish(...)``: the Fig. 8 PNG of a report.

    :meth:`curves` and :meth:`finish` also work when no child could be started (``w.child`` is
    None): the figure is then drawn here, in :meth:`finish`.
    """

    def __init__(self, child: Any = None, conn: Connection | None = None, *, lean: bool = False) -> None:
        self.child = child
        self._lean = lean
        self._conn = conn
        self._curves: tuple[Curves, str, list[tuple[float, str]]] | None = None
        self._answered = False
        #: Who drew the figure written: "child", "child and its copy" (:class:`LowerPart`) or "here".
        self.drawn_by = ""
        self._sending: threading.Thread | None = None

    @classmethod
    def start(cls, *, cores: int | None = None, others: float | None = None, method: str | None = None,
              lean: bool = False) -> ReportWorker:
        """A worker with a child process when a core is free for it (:func:`core_is_free`), else without.

        ``cores``: the cores this process may use (default: all available); ``others``: processes
        running beside this one (default: :func:`others_running`); ``method``: how the child is started
        (multiprocessing's start method; default fork on Linux, spawn elsewhere); ``lean``: this
        process draws nothing else, so a figure drawn here (no child) may import matplotlib as the
        child does (:func:`_lean_matplotlib`).
        """
        if cores is None:
            from autopilot.cores import available_cores

            cores = available_cores()
        if others is None:
            others = others_running()
        if not core_is_free(cores, others):
            return cls(lean=lean)
        ctx = _context(method)
        ours, theirs = ctx.Pipe()
        forked = ctx.get_start_method() == "fork"
        child = ctx.Process(target=_serve, args=(theirs, ours if forked else None), daemon=True,
                            name="rov-sim report: drawing")
        try:
            child.start()
        except OSError:  # no process to be had (limits): draw here
            ours.close()
            theirs.close()
            return cls(lean=lean)
        theirs.close()
        return cls(child, ours, lean=lean)

    def curves(self, curves: Curves, controller: str, events: Sequence[tuple[float, str]]) -> None:
        """The lines to draw; the child starts on them at once."""
        self._curves = (curves, controller, list(events))
        if self._conn is not None:
            # Sent from a thread: the pipe holds 64 kB and the child reads only once matplotlib
            # is ready, and the caller has the metrics to compute meanwhile.
            self._sending = threading.Thread(target=self._send, args=(self._conn, self._curves), daemon=True,
                                             name="rov-sim report: curves")
            self._sending.start()

    @staticmethod
    def _send(conn: Connection, message: tuple[Any, ...]) -> None:
        with contextlib.suppress(OSError):  # (the child is gone: finish() sees it and draws here)
            conn.send(message)

    def finish(self, name: str, metrics: Mapping[str, Any], path: Path) -> Path:
        """The titles and the file: returns ``path`` once written; raises OSError if it cannot be."""
        if self._curves is None:
            raise RuntimeError("curves() first")
        if self._conn is not None:
            answer = self._ask((name, dict(metrics), str(path)))
            if answer is not None and answer[0] == "done":
                self.drawn_by = str(answer[1])
                return path
            if answer is not None and answer[0] == "oserror":
                raise OSError(answer[1], answer[2], answer[3])
            # Anything else (the child died, hung, or failed otherwise): drawn here, where a
            # failure that is not the child's own shows with its traceback.
        if self._lean:
            _lean_matplotlib()
        from sim import report  # the same figure, drawn here

        curves, controller, events = self._curves
        fig = report.Fig8()
        fig.curves(curves, controller, events)
        fig.titles(name, controller, metrics)
        self.drawn_by = "here"
        return fig.save(path)

    def _ask(self, message: tuple[Any, ...]) -> tuple[Any, ...] | None:
        assert self._conn is not None
        if self._sending is not None:
            self._sending.join(DRAW_TIMEOUT_S)
            if self._sending.is_alive():  # the child reads nothing: give up on it (no second writer)
                self._stop()
                return None
        try:
            self._conn.send(message)
            if self._conn.poll(DRAW_TIMEOUT_S):
                answer: tuple[Any, ...] = self._conn.recv()
                self._answered = True
                return answer
        except (OSError, EOFError):
            pass
        self._stop()
        return None

    def _stop(self) -> None:
        if self.child is not None:
            if self.child.is_alive():
                self.child.terminate()
                self.child.join(2.0)
            if self.child.is_alive():  # stopped, or deaf to SIGTERM
                self.child.kill()
            self.child.join()
            self.child = None
        if self._sending is not None:  # (the child's end is closed now: a blocked send fails and ends)
            self._sending.join(2.0)
            self._sending = None
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    def close(self) -> None:
        """End the child (at once if it has not finished): nothing of it is left running."""
        if self.child is not None and self._answered:
            self.child.join(5.0)  # it has answered: it is exiting on its own
        self._stop()

    def __enter__(self) -> ReportWorker:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
