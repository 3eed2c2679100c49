"""What the relational policy is taught at each state: the teacher's one action, or every optimal action.

One teacher action per state teaches the teacher's tie-breaking too: a state with three equally short
continuations is labelled with one of them, and the other two are pushed down as if they were mistakes.
Where the state space is small enough for a full breadth-first search from the initial state (4- and
5-link joint_bar), `optimal_labels` replaces each pair's plan by bfs's canonical shortest plan and labels
every step with *all* the actions that stay on some shortest path; the loss then maximises the
probability of the whole set (`train.batch_losses`). A pair whose search runs past its time limit keeps
its teacher plan and single labels, so the option is safe on any data set.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from dataclasses import dataclass

from ...pddl import GroundAction
from ...planners.base import PlannerTimeout
from ...planners.bfs import optimal_actions
from ..pairs import Pair


@dataclass
class LabelledPlan:
    """The plan a pair is trained on and, per step, the actions that count as right (None: the plan's own)."""

    plan: list[GroundAction]
    choices: list[list[GroundAction]] | None = None


def teacher_labels(pairs: list[Pair]) -> list[LabelledPlan]:
    """Each pair's own plan, one right action per step."""
    return [LabelledPlan(p.plan) for p in pairs]


_PAIRS: list[Pair] = []  # read by forked workers (inherited, never pickled)


def optimal_labels(pairs: list[Pair], time_limit: float = 10.0,
                   workers: int | None = None) -> tuple[list[LabelledPlan], dict]:
    """Every optimal action per step (see the module's doc), and counts: how many pairs were relabelled,
    how many of those had a teacher plan longer than the optimum, how many kept their teacher's labels."""
    global _PAIRS
    workers = max(1, min(workers or os.cpu_count() or 1, len(pairs)))
    _PAIRS = pairs
    try:
        if workers == 1:
            found = [_search(i, time_limit) for i in range(len(pairs))]
        else:
            with multiprocessing.get_context("fork").Pool(workers) as pool:
                found = pool.starmap(_search, [(i, time_limit) for i in range(len(pairs))], chunksize=8)
    finally:
        _PAIRS = []
    out, stats = [], {"pairs": len(pairs), "relabelled": 0, "teacher_longer": 0, "kept_teacher": 0,
                      "steps": 0, "optimal_actions_per_step": 0.0}
    for p, ids in zip(pairs, found):
        if ids is None:
            out.append(LabelledPlan(p.plan))
            stats["kept_teacher"] += 1
            continue
        labelled = _rebuild(p, ids)
        out.append(labelled)
        stats["relabelled"] += 1
        stats["teacher_longer"] += len(p.plan) > len(labelled.plan)
        stats["steps"] += len(labelled.plan)
        stats["optimal_actions_per_step"] += sum(len(c) for c in labelled.choices or [])
    stats["optimal_actions_per_step"] = round(stats["optimal_actions_per_step"] / max(1, stats["steps"]), 3)
    return out, stats


def _search(i: int, time_limit: float) -> list[list[int]] | None:
    """Action ids of every optimal choice per step of pair `i`, or None (timeout, unreachable goal)."""
    task = _PAIRS[i].task
    try:
        found = optimal_actions(task, time_limit=time_limit)
    except PlannerTimeout:
        return None
    except MemoryError:
        print(f"relational labels: pair {_PAIRS[i].id}: out of memory, teacher's labels kept", file=sys.stderr)
        return None
    finally:
        task.successor_cache_clear()
    if found is None:
        return None
    return [[a.id for a in good] for good in found[1]]


def _rebuild(pair: Pair, ids: list[list[int]]) -> LabelledPlan:
    """Ground actions of `pair`'s task from the ids a worker sent back (the first of each step is the plan's)."""
    task, s = pair.task, pair.task.init
    plan, choices = [], []
    for step in ids:
        by_id = {a.id: a for a in task.applicable_actions(s)}
        good = [by_id[i] for i in step]
        plan.append(good[0])
        choices.append(good)
        s = task.apply(s, good[0])
    return LabelledPlan(plan, choices)
