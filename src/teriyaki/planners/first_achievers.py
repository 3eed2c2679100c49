"""The possible first achievers of a landmark (Richter, Helmert & Westphal 2008; FD's lm_rhw): the operators that
add one of its facts and whose preconditions the delete relaxation reaches without making any of them true.

Why: a disjunctive landmark comes from a precondition predicate that every achiever shares, and all achievers are
too many. In depot a crate is lifted by `lift` (from a surface at the place) or `unload` (from a truck); `lift` at
the goal's place needs the crate there first, which needs it lifted there first, so only `unload` can come first,
and "the crate in some truck" is a landmark. With all achievers the shared predicates are none (depot p14: 0
disjunctive landmarks, FD 6; the landmark count in the initial state 15, FD 22).
"""

from __future__ import annotations

import time


class FirstAchievers:
    """`of(facts)` -> the possible first achievers of a landmark (one fact or a disjunction), or None once
    `deadline` has passed (the caller then takes every achiever: one relaxed exploration per landmark costs
    as much as the task has operators)."""

    def __init__(self, pre_lists: list[list[int]], adds: list[list[int]], init_facts: list[int],
                 deadline: float) -> None:
        self.pre_lists, self.adds, self.init, self.deadline = pre_lists, adds, init_facts, deadline
        self.needs = [len(set(pre)) for pre in pre_lists]
        self.users: dict[int, list[int]] = {}
        self.adders: dict[int, list[int]] = {}
        for op, pre in enumerate(pre_lists):
            for q in set(pre):
                self.users.setdefault(q, []).append(op)
        for op, added in enumerate(adds):
            for p in added:
                self.adders.setdefault(p, []).append(op)
        self.free = [op for op, n in enumerate(self.needs) if n == 0]

    def of(self, facts: set[int]) -> list[int] | None:
        """The operators adding a fact of `facts` whose preconditions are reachable without those operators."""
        if time.perf_counter() > self.deadline:
            return None
        achievers = sorted({op for f in facts for op in self.adders.get(f, ())})
        banned = set(achievers)
        reached = set(self.init) - facts
        need, users, adds = self.needs[:], self.users, self.adds
        todo = list(reached)
        for op in self.free:
            if op not in banned:
                for p in adds[op]:
                    if p not in reached:
                        reached.add(p)
                        todo.append(p)
        while todo:
            q = todo.pop()
            for op in users.get(q, ()):
                need[op] -= 1
                if need[op] == 0 and op not in banned:
                    for p in adds[op]:
                        if p not in reached:
                            reached.add(p)
                            todo.append(p)
        return [op for op in achievers if reached.issuperset(self.pre_lists[op])]
