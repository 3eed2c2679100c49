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
from .base import Deadline, PlannerTimeout, SearchResult
from .compiled_ff import make_ff
from .relaxed import INF


def lazy_ff(task: Task, state: int | None = None, time_limit: float | None = None,
            boost: int = 1000) -> SearchResult:
    """Lazy greedy best-first search with FF and preferred operators (FD's lazy_greedy([ff], preferred=[ff]) with
    `boost`): a plan, not an optimal one."""
    t0 = time.perf_counter()
    deadline = Deadline(time_limit)
    ff = make_ff(task)  # the compiled kernel where it was built, else numpy (same results)
    start = task.init if state is None else state
    # Queue entries are (h of the parent, tie, parent state, action): a successor state is computed only when
    # its entry is taken out, as in Fast Downward's lazy search (rovers: ~170 generated per expansion).
    counter = itertools.count()
    queues: tuple[list, list] = ([(0.0, next(counter), None, None)], [])
    closed: dict[int, tuple[int, GroundAction] | None] = {}  # state -> how it was reached
    best_h, bonus, turn, expanded, generated = INF, 0, 0, 0, 1
    goal, apply, applicable, push, pop = task.goal, task.apply, task.applicable_actions, heapq.heappush, heapq.heappop
    try:
        while queues[0] or queues[1]:
            # Preferred queue on odd turns and while boosted; whichever is non-empty otherwise.
            use = 1 if queues[1] and (bonus > 0 or turn % 2 or not queues[0]) else 0
            turn += 1
            bonus = max(0, bonus - use)
            _, _, p, a = pop(queues[use])
            s = start if p is None else apply(p, a)
            if s in closed:
                continue
            closed[s] = None if p is None else (p, a)
            if goal.holds(s):
                return SearchResult(_path(closed, s), expanded, generated, time.perf_counter() - t0,
                                    {"best_h": best_h, "kernel": ff.kernel})
            h, helpful = ff.evaluate(s)
            if h == INF:
                continue
            if h < best_h:
                best_h, bonus = h, bonus + boost
            expanded += 1
            if expanded & 15 == 0:
                deadline.check()
            for a in applicable(s):
                entry = (h, next(counter), s, a)
                push(queues[0], entry)
                if a.id in helpful:
                    push(queues[1], entry)
                generated += 1
    except PlannerTimeout as e:
        e.stats = {"expanded": expanded, "generated": generated, "seconds": time.perf_counter() - t0,
                   "kernel": ff.kernel}
        raise
    return SearchResult(None, expanded, generated, time.perf_counter() - t0, {"best_h": best_h, "kernel": ff.kernel})


def _path(parent: dict[int, tuple[int, GroundAction] | None], s: int) -> list[GroundAction]:
    plan = []
    while (link := parent[s]) is not None:
        s, a = link
        plan.append(a)
    plan.reverse()
    return plan
