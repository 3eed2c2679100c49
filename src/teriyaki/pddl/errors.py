"""Errors for bad input: always one line naming the file, the line and the problem."""

from __future__ import annotations

import re
from pathlib import Path


class TeriyakiError(Exception):
    """Base class for every error caused by the user's input (the CLI prints it and exits 2)."""


class PDDLError(TeriyakiError):
    """A PDDL file that cannot be read, with the file and (when known) the line."""

    def __init__(self, message: str, file: str | Path | None = None, line: int | None = None) -> None:
        self.message = " ".join(str(message).split())  # one line, whatever the source said
        self.file = str(file) if file is not None else None
        self.line = line
        super().__init__(str(self))

    def __str__(self) -> str:
        where = self.file or "<input>"
        if self.line is not None:
            where += f":{self.line}"
        return f"{where}: {self.message}"


class PlanError(PDDLError):
    """A plan file that cannot be read."""


def line_of(text: str, token: str, start: int = 0) -> int | None:
    """1-based line of the first whole-token occurrence of `token` in `text` (None if absent).

    The `pddl` library reports semantic errors without positions; we find the offending
    name in the source so that the user still gets a line number.
    """
    pattern = r"(?<![\w\-?])" + re.escape(token) + r"(?![\w\-])"
    m = re.search(pattern, text[start:], flags=re.IGNORECASE)
    if m is None:
        return None
    return text.count("\n", 0, start + m.start()) + 1
