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
the path; h = landmarks not accepted + accepted ones false now that are needed again: goal atoms, and landmarks
necessarily ordered before one still to reach (A is a precondition of every achiever of B). Its preferred
operators (FD's lmcount, which lama-first asks for beside FF's): the applicable actions with an effect, whose
condition holds now, that adds a landmark still to reach or needed again.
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
        # action id -> (facts an effect needs, landmarks it adds), for the effects that add a landmark at all
        self.achievers: dict[int, list[tuple[int, int]]] = {}
        for pre, adds, owner in zip(rt.pre_lists, rt.adds, rt.owner):
            added = self.landmarks & sum(1 << p for p in set(adds))
            if added and owner >= 0:
                self.achievers.setdefault(owner, []).append((sum(1 << q for q in pre), added))

        # Necessary orders (A before B where A is a precondition of every achiever of B): A, accepted but false
        # now, is needed again while some B it comes before is still to reach (parking: a curb cleared before a
        # car can come to it). landmark -> the landmarks it must come before.
        self.before = _necessary_orders(self.landmarks, rt.extend(task.init), rt.pre_lists, rt.adds)

    def accepted(self, parent: int | None, state: int) -> int:
        """The landmarks accepted in `state` reached from a state with `parent` accepted (None: the start)."""
        return (parent or 0) | (self.landmarks & self.relaxed.extend(state))

    def h(self, accepted: int, state: int) -> int:
        """Landmarks still to reach plus goal facts reached before but false now."""
        return self._future(accepted, self.relaxed.extend(state)).bit_count()

    def _future(self, accepted: int, facts: int) -> int:
        """Landmarks still to reach, and accepted ones false now that the goal or a landmark still to reach
        needs (needed again)."""
        missing = self.landmarks & ~accepted
        again = self.goal & accepted & ~facts
        lost = accepted & ~facts & ~again & self.landmarks
        while lost:
            low = lost & -lost
            if self.before.get(low.bit_length() - 1, 0) & missing:
                again |= low
            lost ^= low
        return missing | again

    def preferred(self, accepted: int, state: int, action_ids: list[int]) -> set[int]:
        """The ids among `action_ids` (applicable in `state`) with an effect that fires now and adds a landmark
        not yet accepted or needed again."""
        facts = self.relaxed.extend(state)
        future = self._future(accepted, facts)
        out = set()
        achievers = self.achievers
        for i in action_ids:
            for pre, added in achievers.get(i, ()):
                if added & future and pre & facts == pre:
                    out.add(i)
                    break
        return out


def _necessary_orders(landmarks: int, init: int, pre_lists: list[list[int]], adds: list[list[int]]) -> dict[int, int]:
    """landmark A -> the landmarks B (false initially) that A is a precondition of every achiever of."""
    common: dict[int, int] = {}
    for pre, added in zip(pre_lists, adds):
        need = landmarks & sum(1 << q for q in set(pre))
        for b in added:
            if landmarks >> b & 1 and not init >> b & 1:
                common[b] = common.get(b, need) & need
    before: dict[int, int] = {}
    for b, need in common.items():
        need &= ~(1 << b)
        while need:
            low = need & -need
            a = low.bit_length() - 1
            before[a] = before.get(a, 0) | (1 << b)
            need ^= low
    return before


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
