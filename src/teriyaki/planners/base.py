"""What every planner returns, and the errors it may raise."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from ..pddl import GroundAction, TeriyakiError


class PlannerTimeout(TeriyakiError):
    """A planner ran past its time limit."""


class NoPlan(TeriyakiError):
    """A planner cannot plan this request (e.g. from a state it does not support), or gave up without a plan."""


@dataclass
class SearchResult:
    """What a symbolic planner returns: the plan (None if none exists or none was found), search counters, seconds and
    planner-specific stats."""

    plan: list[GroundAction] | None  # None: proven unsolvable (or gave up, see `complete`)
    expanded: int = 0
    generated: int = 0
    seconds: float = 0.0
    stats: dict = field(default_factory=dict)


class Deadline:
    """Wall-clock budget checked cheaply inside search loops."""

    __slots__ = ("at",)

    def __init__(self, seconds: float | None) -> None:
        self.at = time.perf_counter() + seconds if seconds else None

    def check(self) -> None:
        """Raise PlannerTimeout once the deadline has passed."""
        if self.at is not None and time.perf_counter() > self.at:
            raise PlannerTimeout("time limit reached")
