"""Lazy greedy best-first search with the FF heuristic and preferred operators: lama-first without
its landmark heuristic, on the shared simulator.

Lazy: a successor is queued with its parent's h and evaluated only when it is taken out, so a state
with thousands of applicable actions (childsnack) costs one FF evaluation, not thousands. Two queues,
as in Fast Downward: all successors, and successors by a preferred (helpful) action; they alternate,
and every time h improves the preferred queue gets `boost` extra turns. States whose relaxed goal is
unreachable are dead ends and are pruned.

`preferred`, a second source of preferred operators from outside (the learned policy's best actions:
planners never import the model, the caller passes a function), fills a third queue that takes its turn
and its boost like FF's; it is asked only while the time spent in it stays within `preferred_share` of the
search's time, since one policy call costs 1-300 ms where an FF evaluation costs 0.05-2 ms.

`value`, a second heuristic from outside (the learned value head: estimated steps to the goal), orders one
more queue of all successors, lazily as FF's (by the parent's value), taking its turn in the round robin
but not the boost (FD's alternation over two heuristics' open lists); asked within `value_share` of the time.
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections.abc import Callable, Collection

from ..pddl import GroundAction, Task
from .base import Deadline, PlannerTimeout, SearchResult
from .compiled_ff import make_ff
from .relaxed import INF


def lazy_ff(task: Task, state: int | None = None, time_limit: float | None = None, boost: int = 1000,
            preferred: Callable[[int, list[GroundAction]], Collection[int]] | None = None,
            preferred_share: float = 0.5, value: Callable[[int], float] | None = None,
            value_share: float = 0.5) -> SearchResult:
    """Lazy greedy best-first search with FF and preferred operators (FD's lazy_greedy([ff], preferred=[ff]) with
    `boost`): a plan, not an optimal one. `preferred(state, applicable)` -> ids of more preferred actions;
    `value(state)` -> a second heuristic's estimate (lower is better) for a queue of its own."""
    t0 = time.perf_counter()
    deadline = Deadline(time_limit)
    ff = make_ff(task)  # the compiled kernel where it was built, else numpy (same results)
    start = task.init if state is None else state
    # Queue entries are (h of the parent, tie, parent state, action): a successor state is computed only when
    # its entry is taken out, as in Fast Downward's lazy search (rovers: ~170 generated per expansion).
    counter = itertools.count()
    queues: list[list] = [[(0.0, next(counter), None, None)], []] + ([[]] if preferred is not None else [])
    boosted = len(queues)  # queues 1 .. boosted-1 take the boost; the value queue (if any) comes after them
    if value is not None:
        queues.append([])
    closed: dict[int, tuple[int, GroundAction] | None] = {}  # state -> how it was reached
    best_h, bonus, turn, expanded, generated = INF, 0, 0, 0, 1
    outside_s, outside_calls = 0.0, 0  # time in and calls of `preferred`
    value_s, value_calls = 0.0, 0  # of `value`
    goal, apply, applicable, push, pop = task.goal, task.apply, task.applicable_actions, heapq.heappush, heapq.heappop

    def stats() -> dict:
        return {"best_h": best_h, "kernel": ff.kernel, "preferred_calls": outside_calls,
                "preferred_s": round(outside_s, 3), "value_calls": value_calls, "value_s": round(value_s, 3)}

    try:
        while any(queues):
            use = _next_queue(queues, bonus, turn, boosted)
            turn += 1
            bonus = max(0, bonus - (0 < use < boosted))
            _, _, p, a = pop(queues[use])
            s = start if p is None else apply(p, a)
            if s in closed:
                continue
            closed[s] = None if p is None else (p, a)
            if goal.holds(s):
                return SearchResult(_path(closed, s), expanded, generated, time.perf_counter() - t0, stats())
            h, helpful = ff.evaluate(s)
            if h == INF:
                continue
            if h < best_h:
                best_h, bonus = h, bonus + boost
            expanded += 1
            if expanded & 15 == 0:
                deadline.check()
            actions = applicable(s)
            liked: Collection[int] = ()
            if preferred is not None and outside_s <= preferred_share * (time.perf_counter() - t0):
                t1 = time.perf_counter()
                liked = preferred(s, actions)
                outside_s += time.perf_counter() - t1
                outside_calls += 1
            v = None
            if value is not None and value_s <= value_share * (time.perf_counter() - t0):
                t1 = time.perf_counter()
                v = value(s)
                value_s += time.perf_counter() - t1
                value_calls += 1
            for a in actions:
                entry = (h, next(counter), s, a)
                push(queues[0], entry)
                if a.id in helpful:
                    push(queues[1], entry)
                if a.id in liked:
                    push(queues[2], entry)
                if v is not None:
                    push(queues[-1], (v, entry[1], s, a))
                generated += 1
    except PlannerTimeout as e:
        e.stats = {"expanded": expanded, "generated": generated, "seconds": time.perf_counter() - t0, **stats()}
        raise
    return SearchResult(None, expanded, generated, time.perf_counter() - t0, stats())


def _next_queue(queues: list[list], bonus: int, turn: int, boosted: int | None = None) -> int:
    """Round robin over the non-empty queues; while boosted, over the non-empty preferred ones (1 up to
    `boosted`, default all). With two queues this is FD's alternation: the preferred queue on odd turns and while
    boosted."""
    if bonus > 0:
        ready_boosted = [q for q in range(1, boosted or len(queues)) if queues[q]]
        if ready_boosted:
            return ready_boosted[turn % len(ready_boosted)]
    ready = [q for q in range(len(queues)) if queues[q]]
    return ready[turn % len(ready)]


def _path(parent: dict[int, tuple[int, GroundAction] | None], s: int) -> list[GroundAction]:
    plan = []
    while (link := parent[s]) is not None:
        s, a = link
        plan.append(a)
    plan.reverse()
    return plan
