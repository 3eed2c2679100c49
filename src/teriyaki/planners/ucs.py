"""Uniform-cost search (Dijkstra): cheapest plans where actions cost different amounts.

`bfs` hands a task over to it when the task has a metric and its actions' costs differ; with unit costs
breadth-first layers are the same search, faster. Ties are broken by insertion order, so the plan is a
deterministic function of the task and the start state.
"""

from __future__ import annotations

import heapq
import time

from ..pddl import GroundAction, Task
from .base import Deadline, SearchResult


def has_varied_costs(task: Task) -> bool:
    """Whether the task counts costs (a metric) and they are not all equal: only then is cost not plan length."""
    return task.metric and len({a.cost for a in task.actions}) > 1


def ucs(task: Task, state: int | None = None, time_limit: float | None = None) -> SearchResult:
    """A cheapest plan from `state` (default: the initial state), or None if the goal is unreachable."""
    t0 = time.perf_counter()
    deadline = Deadline(time_limit)
    start = task.init if state is None else state
    best = {start: 0.0}
    parent: dict[int, tuple[int, GroundAction]] = {}
    queue = [(0.0, 0, start)]
    pushed, expanded = 1, 0
    while queue:
        g, _, s = heapq.heappop(queue)
        if g > best[s]:
            continue  # a stale entry
        if task.is_goal(s):
            plan = []
            while s in parent:
                s, a = parent[s]
                plan.append(a)
            plan.reverse()
            return SearchResult(plan, expanded, len(best), time.perf_counter() - t0, {"cost": g})
        expanded += 1
        if expanded & 255 == 0:
            deadline.check()
        for a, t in task.successors(s):
            cost = g + a.cost
            if cost < best.get(t, float("inf")):
                best[t] = cost
                parent[t] = (s, a)
                heapq.heappush(queue, (cost, pushed, t))
                pushed += 1
    return SearchResult(None, expanded, len(best), time.perf_counter() - t0)
