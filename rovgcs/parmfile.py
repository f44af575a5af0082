"""MAVProxy ``.parm`` files: one ``NAME VALUE`` per line, ``#`` comments.

Loading checks every line against the vocabulary (name known, value in bounds) and reports all
problems at once with their line numbers, so that a file is either used whole or not at all.
Saving is atomic (temporary file, fsync, rename).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from autopilot.vocabulary.params import PARAMS, ParamError, parse_value_for
from rovgcs.atomic import write_text_atomic


class ParmFileError(ValueError):
    """The file was refused; ``problems`` lists each bad line as ``file:line: reason``."""

    def __init__(self, problems: list[str]) -> None:
        super().__init__("; ".join(problems))
        self.problems = problems


def parse_parm(text: str, source: str = "<text>") -> dict[str, float]:
    """Parse ``.parm`` text into validated values; raise :class:`ParmFileError` listing every bad line."""
    values: dict[str, float] = {}
    problems: list[str] = []
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.replace(",", " ").split()
        if len(parts) != 2:
            problems.append(f"{source}:{n}: expected 'NAME VALUE', found {raw.strip()!r}")
            continue
        name, text_value = parts
        try:
            values[name] = parse_value_for(name, text_value)
        except ParamError as exc:
            problems.append(f"{source}:{n}: {exc}")
    if problems:
        raise ParmFileError(problems)
    return values


def load_parm(path: str | Path) -> dict[str, float]:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParmFileError([f"{path}: {exc.strerror or exc}"]) from None
    return parse_parm(text, str(path))


def format_parm(values: Mapping[str, float]) -> str:
    """Values as ``.parm`` text, sorted by name, integers without a decimal point."""
    lines = []
    for name in sorted(values):
        spec = PARAMS.get(name)
        v = values[name]
        text = str(int(v)) if spec is not None and spec.is_integer else f"{v:.9g}"
        lines.append(f"{name:<16} {text}")
    return "\n".join(lines) + "\n"


def save_parm(path: str | Path, values: Mapping[str, float]) -> None:
    write_text_atomic(path, format_parm(values))
