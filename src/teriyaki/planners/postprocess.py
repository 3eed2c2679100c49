"""Plan post-processing on the shared simulator: drop actions a plan does not need.

Greedy action elimination (Nakhost & Mueller 2010): for each action in turn, remove it together with
every later action that is no longer applicable without it; keep the shorter plan if it still reaches
the goal. A learned policy's plans (and a greedy search's) carry detours this removes in milliseconds;
the result is still a plan of the same task, checked step by step by `apply`.
"""

from __future__ import annotations

import time

from ..pddl import GroundAction, Task


def eliminate_redundant(task: Task, plan: list[GroundAction], state: int | None = None,
                        time_limit: float | None = None) -> list[GroundAction]:
    """`plan` with every action removed whose removal (with its dependants) still reaches the goal."""
    deadline = None if time_limit is None else time.perf_counter() + time_limit
    plan = list(plan)
    before = [task.init if state is None else state]  # before[i]: the state in which plan[i] runs
    for a in plan:
        before.append(task.apply(before[-1], a))
    i = 0
    while i < len(plan):
        if deadline is not None and time.perf_counter() > deadline:
            break
        shorter = _without(task, plan, i, before[i])
        if shorter is None:
            i += 1
            continue
        plan = shorter  # retry the same position: another action now sits there
        del before[i + 1:]
        for a in plan[i:]:
            before.append(task.apply(before[-1], a))
    return plan


def _without(task: Task, plan: list[GroundAction], i: int, s: int) -> list[GroundAction] | None:
    """`plan` without action i and the later actions that depended on it, if that still reaches the goal."""
    kept = plan[:i]
    for a in plan[i + 1:]:
        if task.is_applicable(s, a):
            kept.append(a)
            s = task.apply(s, a)
    return kept if task.is_goal(s) else None
