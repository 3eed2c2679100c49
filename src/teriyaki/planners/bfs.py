"""Breadth-first search: optimal plans for unit cost (plan length); a task whose actions cost different amounts
(a metric) goes to uniform-cost search (`ucs.py`), so `bfs` is the optimal planner either way.

Layered BFS on the shared simulator's memoised successor states. Layers are Python sets, so the
inner loop is C-level set algebra. Among all optimal plans we return a canonical one: at every step
the first action (in grounding order) that stays on *some* optimal path. That makes the teacher a
deterministic function of (state, goal), which is what a learned policy can imitate best.
"""

from __future__ import annotations

import time

from ..pddl import GroundAction, Task
from .base import Deadline, SearchResult
from .ucs import has_varied_costs, ucs


def bfs(task: Task, state: int | None = None, time_limit: float | None = None) -> SearchResult:
    """Breadth-first search from `state` (default: the initial state): a shortest plan (a cheapest one where costs
    differ), or None if the goal is unreachable."""
    if has_varied_costs(task):
        return ucs(task, state, time_limit)
    t0 = time.perf_counter()
    start = task.init if state is None else state
    layers, expanded, generated = _layers_to_goal(task, start, Deadline(time_limit))
    if layers is None:
        return SearchResult(None, expanded, generated, time.perf_counter() - t0)
    if len(layers) == 1:
        return SearchResult([], 0, 1, time.perf_counter() - t0)
    plan, _ = _walk(task, layers, every=False)
    return SearchResult(plan, expanded, generated, time.perf_counter() - t0, {"depth": len(plan)})


def optimal_actions(task: Task, state: int | None = None,
                    time_limit: float | None = None) -> tuple[list[GroundAction], list[list[GroundAction]]] | None:
    """The canonical shortest plan from `state` and, for each of its steps, *every* action applicable there that
    stays on some shortest path (the step's action is among them): the labels of a policy that should learn
    optimality rather than one teacher's tie-breaking. None if the goal is unreachable."""
    start = task.init if state is None else state
    layers, _, _ = _layers_to_goal(task, start, Deadline(time_limit))
    if layers is None:
        return None
    return _walk(task, layers, every=True)


def _layers_to_goal(task: Task, start: int, deadline: Deadline) -> tuple[list[set[int]] | None, int, int]:
    """BFS layers from `start` up to the first one holding a goal state; that last layer is cut down to its goal
    states. (None, ...) if the goal is unreachable."""
    goal = task.goal
    if goal.holds(start):
        return [{start}], 0, 1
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
        goals = {s for s in nxt if goal.holds(s)}
        if goals:
            return [*layers, goals], expanded, len(seen)
        layers.append(nxt)
    return None, expanded, len(seen)


def _useful(task: Task, layers: list[set[int]]) -> list[set[int]]:
    """Per layer, the states from which the goal (the last layer) is reached optimally, marked backwards."""
    useful = [set() for _ in layers]
    useful[-1] = layers[-1]
    for k in range(len(layers) - 2, -1, -1):
        target = useful[k + 1]
        useful[k] = {s for s in layers[k] if not target.isdisjoint(task.successor_states(s))}
    return useful


def _walk(task: Task, layers: list[set[int]], every: bool) -> tuple[list[GroundAction], list[list[GroundAction]]]:
    """Forward from the start, the first action (in grounding order) that stays among the useful states; with
    `every`, also all such actions of each step."""
    useful = _useful(task, layers)
    plan, choices, s = [], [], next(iter(layers[0]))
    for k in range(1, len(layers)):
        options = (a for a in task.applicable_actions(s) if task.apply(s, a) in useful[k])
        good = list(options) if every else [next(options)]
        plan.append(good[0])
        choices.append(good)
        s = task.apply(s, good[0])
    return plan, choices
