"""Symbolic planners, all on the shared simulator, in a registry of plain functions (pyperplan style).

Each takes `(task, state=None, time_limit=None)` and returns a `SearchResult`; `state` lets SPEM and
the neural planner's fallback plan from any state, not only the initial one.
"""

from __future__ import annotations

from collections.abc import Callable

from ..pddl import Task
from .base import Deadline, NoPlan, PlannerCancelled, PlannerTimeout, SearchResult, cancel_scope
from .bfs import bfs
from .gbfs import gbfs


def _ff(task: Task, state: int | None = None, time_limit: float | None = None, **kw) -> SearchResult:
    """lazy_ff, then its plan without the actions it does not need (greedy action elimination: never costlier,
    within what is left of the time limit)."""
    from .lazy import lazy_ff  # numpy (~0.1 s to import): only when ff is used, not on every cold start
    from .postprocess import eliminate_redundant

    result = lazy_ff(task, state, time_limit, **kw)
    if result.plan:
        left = None if time_limit is None else max(0.0, time_limit - result.seconds)
        before = len(result.plan)
        result.plan = eliminate_redundant(task, result.plan, state, time_limit=left)
        result.stats["removed"] = before - len(result.plan)
    return result


def _fd(task: Task, state: int | None = None, time_limit: float | None = None, optimal: bool = False) -> SearchResult:
    from .external import fast_downward

    if state is not None and state != task.init:
        raise NoPlan("the Fast Downward adapter plans from the problem's initial state only")
    return fast_downward(task, time_limit, optimal=optimal)


def _fd_opt(task: Task, state: int | None = None, time_limit: float | None = None) -> SearchResult:
    return _fd(task, state, time_limit, optimal=True)


PLANNERS: dict[str, Callable[..., SearchResult]] = {"bfs": bfs, "gbfs": gbfs, "ff": _ff, "fd": _fd,
                                                   "fd-opt": _fd_opt}

__all__ = ["PLANNERS", "Deadline", "NoPlan", "PlannerCancelled", "PlannerTimeout", "SearchResult", "bfs",
           "cancel_scope", "gbfs"]
