"""Fact landmarks of the delete relaxation and LAMA's landmark-count heuristic over them.

Why: the FF heuristic has wide plateaus where moving back and forth costs the same relaxed plan (visit-all: h
stays 143 for hundreds of thousands of states on a 12x12 grid); LAMA escapes them with a second queue ordered by
the number of landmarks (facts every plan must make true) not yet reached on the path. Measured in
docs/pddl_suite.md.

Landmarks are found by label propagation over the relaxed operators (Zhu & Givan 2003; FD's `lm_zg`): the label
of an atom is the set of atoms that every relaxed path from the initial state to it passes through,
    label(p) = {p} | intersection over p's achievers a of (union of label(q) over a's preconditions q),
to the fixpoint; the landmarks of the task are the union of its goal atoms' labels. Sets are Python ints (bit
sets over atoms), so a union or an intersection is one C-level operation.

The heuristic (Richter & Westphal 2010, without orderings): a landmark is accepted once it is true in a state on
the path; h = landmarks not accepted + accepted goal atoms that are false now (needed again).
"""

from __future__ import annotations

import time
from collections import deque

from ..pddl import Task
from .relaxation import relaxed_task


class LandmarkCount:
    """`accepted(parent_accepted, state)` and `h(accepted, state)` for one task; `landmarks` is the bit set over
    the relaxation's facts (`relaxation.py`: "not p" facts included, so a negative goal is a landmark too)."""

    def __init__(self, task: Task, seconds: float = 5.0) -> None:
        self.relaxed = rt = relaxed_task(task)
        self.goal = sum(1 << g for g in set(rt.goal))
        self.landmarks = _zhu_givan(rt.extend(task.init), rt.pre_lists, rt.adds, self.goal,
                                    time.perf_counter() + seconds)

    def accepted(self, parent: int | None, state: int) -> int:
        """The landmarks accepted in `state` reached from a state with `parent` accepted (None: the start)."""
        return (parent or 0) | (self.landmarks & self.relaxed.extend(state))

    def h(self, accepted: int, state: int) -> int:
        """Landmarks still to reach plus goal facts reached before but false now."""
        facts = self.relaxed.extend(state)
        return (self.landmarks & ~accepted).bit_count() + (self.goal & accepted & ~facts).bit_count()


def _zhu_givan(init: int, pre_lists: list[list[int]], adds: list[list[int]], goal: int, deadline: float) -> int:
    """The union of the goal atoms' landmark labels (goal atoms alone if the deadline passes first)."""
    n_ops = len(pre_lists)
    label: dict[int, int] = {}
    m = init
    while m:
        low = m & -m
        label[low.bit_length() - 1] = low
        m ^= low
    users: dict[int, list[int]] = {}
    for op, pre in enumerate(pre_lists):
        for q in pre:
            users.setdefault(q, []).append(op)
    todo = deque(op for op in range(n_ops) if all(q in label for q in pre_lists[op]))
    queued = set(todo)
    steps = 0
    while todo:
        steps += 1
        if steps & 1023 == 0 and time.perf_counter() > deadline:
            return goal
        op = todo.popleft()
        queued.discard(op)
        through = 0
        for q in pre_lists[op]:
            through |= label[q]
        for p in adds[op]:
            new = through | (1 << p)
            old = label.get(p)
            if old is None:
                label[p] = new
            else:
                new &= old
                if new == old:
                    continue
                label[p] = new
            for user in users.get(p, ()):
                if user not in queued and all(q in label for q in pre_lists[user]):
                    todo.append(user)
                    queued.add(user)
    out = 0
    m = goal
    while m:
        low = m & -m
        g = low.bit_length() - 1
        out |= label.get(g, low)
        m ^= low
    return out
