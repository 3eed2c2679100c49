"""Breadth-first search: optimal plans for unit cost (plan length).

Layered BFS on the shared simulator's memoised successor states. Layers are Python sets, so the
inner loop is C-level set algebra. Among all optimal plans we return a canonical one: at every step
the first action (in grounding order) that stays on *some* optimal path. That makes the teacher a
deterministic function of (state, goal), which is what a learned policy can imitate best.
"""

from __future__ import annotations

import time

from ..pddl import GroundAction, Task
from .base import Deadline, SearchResult


def bfs(task: Task, state: int | None = None, time_limit: float | None = None) -> SearchResult:
    """Breadth-first search from `state` (default: the initial state): a shortest plan, or None if the goal is
    unreachable."""
    t0 = time.perf_counter()
    deadline = Deadline(time_limit)
    start = task.init if state is None else state
    goal = task.goal
    if goal.holds(start):
        return SearchResult([], 0, 1, time.perf_counter() - t0)
    layers: list[set[int]] = [{start}]
    seen = {start}
    succ = task.successor_states
    expanded = 0
    while layers[-1]:
        deadline.check()
        nxt: set[int] = set()
        for i, s in enumerate(layers[-1]):
            if i & 255 == 255:  # a layer of a large task takes seconds: a cancel or the limit must not wait for it
                deadline.check()
            nxt.update(succ(s))
        expanded += len(layers[-1])
        nxt -= seen
        seen |= nxt
        layers.append(nxt)
        goals = {s for s in nxt if goal.holds(s)}
        if goals:
            plan = _extract(task, layers, goals)
            return SearchResult(plan, expanded, len(seen), time.perf_counter() - t0, {"depth": len(plan)})
    return SearchResult(None, expanded, len(seen), time.perf_counter() - t0)


def _extract(task: Task, layers: list[set[int]], goals: set[int]) -> list[GroundAction]:
    # Mark, layer by layer backwards, the states from which the goal is reached optimally ...
    useful = [set() for _ in layers]
    useful[-1] = goals
    for k in range(len(layers) - 2, -1, -1):
        target = useful[k + 1]
        useful[k] = {s for s in layers[k] if not target.isdisjoint(task.successor_states(s))}
    # ... then walk forward taking the first action that stays among them.
    plan, s = [], next(iter(layers[0]))
    for k in range(1, len(layers)):
        for a in task.applicable_actions(s):
            t = task.apply(s, a)
            if t in useful[k]:
                plan.append(a)
                s = t
                break
    return plan
