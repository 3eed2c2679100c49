"""Plan files: read IPC (`0.00100: (a x y) [d]`), plain `(a x y)`, Probe's upper case, `;` comments."""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..atomic import atomic_write_text
from .errors import PlanError

_STEP = re.compile(r"^\s*(?:(?P<time>\d+(?:\.\d*)?)\s*:\s*)?\((?P<body>[^()]*)\)\s*(?:\[\s*\d+(?:\.\d*)?\s*\])?\s*$")


@dataclass(frozen=True)
class Step:
    """One plan step as written: action name and arguments (lower case) and its source line."""

    name: str
    args: tuple[str, ...]
    line: int = 0

    def __str__(self) -> str:
        return "(" + " ".join((self.name, *self.args)) + ")"


def parse_plan(text: str, file: str | Path | None = None) -> list[Step]:
    """Plan text in IPC format (`0.00100: (action args)`, `(action args)`, comments after `;`) as steps; a bad line is
    a one-line error with `file` and line."""
    steps = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split(";", 1)[0].strip()
        if not line:
            continue
        m = _STEP.match(line)
        if m is None:
            if line.count("(") != line.count(")"):
                raise PlanError(f"unbalanced parentheses in plan step: {line!r}", file, lineno)
            raise PlanError(f"not a plan step: {line!r} (expected '(action arg ...)' or 't: (action ...)')",
                            file, lineno)
        words = m.group("body").lower().split()
        if not words:
            raise PlanError("empty action '()'", file, lineno)
        steps.append(Step(words[0], tuple(words[1:]), lineno))
    return steps


def step_lines(text: str) -> str:
    """Only the lines of `text` that are plan steps (to read a plan out of a planner's chatter)."""
    return "\n".join(line for line in text.splitlines() if _STEP.match(line.split(";", 1)[0]))


def read_plan(path: str | Path) -> list[Step]:
    """The steps of a plan file (see `parse_plan`)."""
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise PlanError(f"cannot read plan: {e.strerror}", path) from None
    except UnicodeDecodeError:
        raise PlanError("not a text file", path) from None
    return parse_plan(text, path)


def ipc_line(index: int, step: object) -> str:
    """The IPC line for the `index`-th step (0-based): `0.00100: (a x y)`, then `1.00100: ...`.

    Steps are one time unit apart: VAL treats happenings closer than its epsilon (0.01) as concurrent."""
    return f"{index + 0.001:.5f}: {step}"


def format_plan(steps: Sequence[object], timestamps: bool = True) -> str:
    """Steps are anything whose str() is `(name arg ...)` (Step, GroundAction)."""
    lines = [ipc_line(i, s) if timestamps else str(s) for i, s in enumerate(steps)]
    return "".join(line + "\n" for line in lines)


def write_plan(path: str | Path, steps: Iterable[object], timestamps: bool = True) -> None:
    """Write `steps` to `path` in IPC format, atomically (temp file, then rename)."""
    atomic_write_text(path, format_plan(list(steps), timestamps))
