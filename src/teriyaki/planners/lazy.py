"""Lazy greedy best-first search with the FF heuristic and preferred operators: lama-first without
its landmark heuristic, on the shared simulator.

Lazy: a successor is queued with its parent's h and evaluated only when it is taken out, so a state
with thousands of applicable actions (childsnack) costs one FF evaluation, not thousands. Two queues,
as in Fast Downward: all successors, and successors by a preferred (helpful) action; they alternate,
and every time h improves the preferred queue gets `boost` extra turns. States whose relaxed goal is
unreachable are dead ends and are pruned.
"""

from __future__ import annotations

import heapq
import itertools
import time

from ..pddl import GroundAction, Task
from .base import Deadline, SearchResult
from .relaxed import FF, INF


def lazy_ff(task: Task, state: int | None = None, time_limit: float | None = None,
            boost: int = 1000) -> SearchResult:
    t0 = time.perf_counter()
    deadline = Deadline(time_limit)
    ff = FF(task)
    start = task.init if state is None else state
    parent: dict[int, tuple[int, GroundAction] | None] = {start: None}
    counter = itertools.count()
    queues: tuple[list, list] = ([(0.0, next(counter), start)], [])
    closed: set[int] = set()
    best_h, bonus, turn, expanded = INF, 0, 0, 0
    goal = task.goal
    while queues[0] or queues[1]:
        # Preferred queue on odd turns and while boosted; whichever is non-empty otherwise.
        use = 1 if queues[1] and (bonus > 0 or turn % 2 or not queues[0]) else 0
        turn += 1
        bonus = max(0, bonus - use)
        _, _, s = heapq.heappop(queues[use])
        if s in closed:
            continue
        closed.add(s)
        if goal.holds(s):
            return SearchResult(_path(parent, s), expanded, len(parent), time.perf_counter() - t0,
                                {"best_h": best_h})
        h, helpful = ff.evaluate(s)
        if h == INF:
            continue
        if h < best_h:
            best_h, bonus = h, bonus + boost
        expanded += 1
        if expanded & 63 == 0:
            deadline.check()
        for a in task.applicable_actions(s):
            t = task.apply(s, a)
            if t in parent:
                continue
            parent[t] = (s, a)
            entry = (h, next(counter), t)
            heapq.heappush(queues[0], entry)
            if a.id in helpful:
                heapq.heappush(queues[1], entry)
    return SearchResult(None, expanded, len(parent), time.perf_counter() - t0, {"best_h": best_h})


def _path(parent: dict[int, tuple[int, GroundAction] | None], s: int) -> list[GroundAction]:
    plan = []
    while (link := parent[s]) is not None:
        s, a = link
        plan.append(a)
    plan.reverse()
    return plan
