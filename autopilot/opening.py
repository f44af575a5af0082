"""Opening a log for a command: the failures a user can cause, as one line each.

``rov-autopilot replay`` and ``rov-sim report`` / ``export`` open logs the same way. No such file, a
directory, a file that is not MCAP, a read error: each is a :class:`UsageError` (one line on
stderr, exit status 2), never a traceback. The log package is imported on first use, not with this
module, so that a command answers a usage error before paying for it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from autopilot.log.index import LogIndex
    from autopilot.log.progress import Progress
    from autopilot.log.reader import Run


class UsageError(Exception):
    """Bad arguments or input: one line on stderr, exit status 2."""


def index_of(path: Path) -> LogIndex:
    """The file's index (summary, or a linear scan of a cut file)."""
    from autopilot.log.reader import NotMcapError, check_file, read_index

    try:
        check_file(path)
        return read_index(path)
    except FileNotFoundError:
        raise UsageError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise UsageError(f"{path}: is a directory, not a log") from None
    except NotMcapError as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f"{path}: cannot read: {exc.strerror or exc}") from None


def load_indexed(path: Path, index: LogIndex, topics: Sequence[str] | None,
                 progress: Progress | None = None, workers: int | None = None) -> Run:
    """:func:`autopilot.log.reader.load_indexed`, a read error being a :class:`UsageError`."""
    from autopilot.log.reader import load_indexed as read

    try:
        return read(path, index, topics, progress=progress, workers=workers)
    except OSError as exc:
        raise UsageError(f"{path}: cannot read: {exc.strerror or exc}") from None


def load(path: Path, topics: Sequence[str] | None = None, progress: Progress | None = None,
         workers: int | None = None) -> Run:
    """``load_run`` with the failures a user can cause turned into :class:`UsageError`."""
    return load_indexed(path, index_of(path), topics, progress, workers)
