"""What every planner returns, and the errors it may raise."""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Iterator
from contextvars import ContextVar
from dataclasses import dataclass, field

from ..pddl import GroundAction, TeriyakiError


class PlannerTimeout(TeriyakiError):
    """A planner ran past its time limit."""


class PlannerCancelled(TeriyakiError):
    """A planner stopped because its caller cancelled it (the cancel token of `cancel_scope` was set)."""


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

    @property
    def cost(self) -> float | None:
        """The plan's cost (its actions' costs under a metric, else its length); None without a plan."""
        return None if self.plan is None else sum(a.cost for a in self.plan)


# The cancel token of the code running now: set by a plan stream around each step, read by every search's
# Deadline, so that a cancel reaches a search however deep it runs without a parameter on every planner.
_CANCEL: ContextVar[threading.Event | None] = ContextVar("teriyaki_cancel", default=None)


@contextlib.contextmanager
def cancel_scope(token: threading.Event) -> Iterator[None]:
    """Searches started inside this block stop (PlannerCancelled) at their next check once `token` is set."""
    reset = _CANCEL.set(token)
    try:
        yield
    finally:
        _CANCEL.reset(reset)


def current_token() -> threading.Event | None:
    """The cancel token of the innermost `cancel_scope`, if any (for search loops that keep no Deadline)."""
    return _CANCEL.get()


class Deadline:
    """Wall-clock budget and the caller's cancel token, checked cheaply inside search loops."""

    __slots__ = ("at", "token")

    def __init__(self, seconds: float | None) -> None:
        self.at = time.perf_counter() + seconds if seconds else None
        self.token = current_token()

    def check(self) -> None:
        """Raise PlannerCancelled once cancelled, PlannerTimeout once the deadline has passed."""
        if self.token is not None and self.token.is_set():
            raise PlannerCancelled("cancelled")
        if self.at is not None and time.perf_counter() > self.at:
            raise PlannerTimeout("time limit reached")
