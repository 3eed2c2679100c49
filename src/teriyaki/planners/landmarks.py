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

The heuristic (Richter & Westphal 2010, necessary orders only): a landmark is accepted once it is true in a state on
the path; h = landmarks not accepted + accepted ones false now that are needed again: goal atoms, and landmarks
ordered before one still to reach (A is a precondition of every achiever of B, or of every possible first achiever of
B: `first_achievers.py`).
Its preferred operators (off by default, as in lama-first: `lazy.LM_PREFERRED` says what they gain and cost): the
applicable actions with an effect, whose condition holds now, that adds a fact landmark still to reach or needed again
(the disjunctive landmarks' achievers are left out: as preferred operators they send childsnack's trays round the
tables, no plan in 60 s, without them 2.3 s).

Disjunctive landmarks (RHW's, from the possible first achievers' shared precondition predicates, back-chained from
each one found) add what the label propagation cannot see where objects are interchangeable: childsnack's "some tray
at table 1" (lmcount 10 -> 13 in the initial state, as FD's lm_rhw); depot p14's "crate 1 in some truck" and "some
truck at depot 0" (the same 6 as FD's lm_rhw; lmcount 15 -> 21, FD 22).
"""

from __future__ import annotations

import time
from collections import deque

import numpy as np

from ..pddl import Task, atom_ids
from .first_achievers import FirstAchievers
from .relaxation import relaxed_task


class LandmarkCount:
    """`accepted(parent_accepted, state)` and `h(accepted, state)` for one task. Fact landmarks are a bit set over
    the relaxation's facts (`relaxation.py`: "not p" facts included, so a negative goal is a landmark too);
    disjunctive ones (one of a few facts must become true: some tray at table 1, childsnack) take the bits from
    `size` on in the accepted sets."""

    def __init__(self, task: Task, seconds: float = 5.0, first_achiever_orders: bool = False) -> None:
        self.relaxed = rt = relaxed_task(task)
        init = rt.extend(task.init)
        self.goal = sum(1 << g for g in set(rt.goal))
        self.landmarks, labels = _zhu_givan(init, rt.pre_lists, rt.adds, self.goal, time.perf_counter() + seconds)
        self.offset = rt.size
        # the operators that add a landmark false initially, found with sets (masks the size of the task, built
        # for each of psr-large's million operators, would take minutes), each with its landmark facts added
        lm, true = set(atom_ids(self.landmarks)), set(atom_ids(init))
        firsts = [(i, [p for p in adds if p in lm and p not in true]) for i, adds in enumerate(rt.adds)]
        firsts = [(i, added) for i, added in firsts if added]
        # landmark false initially -> its possible first achievers: the labels rule out most achievers that cannot
        # come first, and `finder`'s explorations the rest while its budget lasts (miconic hard p13: 125 of its 585
        # landmarks explored; 0.5-1.25 s in all, 2.2 s with an exploration per landmark, 0.19 s before either)
        finder = FirstAchievers(rt.pre_lists, rt.adds, atom_ids(init), time.perf_counter() + FIRST_ACHIEVER_SECONDS)
        achievers: dict[int, list[int]] = {}
        for op, added in firsts:
            for b in added:
                achievers.setdefault(b, []).append(op)
        every = {b: list(ops) for b, ops in achievers.items()}
        for b, ops in achievers.items():
            candidates = _first_achievers(b, ops, rt.pre_lists, labels) or ops
            achievers[b] = (finder.of({b}) if len(candidates) > 1 else None) or candidates
        self.disjunctive, disjunctive_before = _disjunctive(task, rt, achievers, lm, true, finder)
        self.all = self.landmarks | ((1 << len(self.disjunctive)) - 1) << self.offset
        # Necessary orders (A before B where A is a precondition of every achiever of B; with `first_achiever_orders`,
        # of every possible first achiever, FD's greedy-necessary ones): A, accepted but false now, is needed again
        # while some B it comes before is still to reach (parking: a curb cleared before a car can come to it).
        # landmark -> the landmarks it must come before. The greedy-necessary orders are more: measured with lazy_ff,
        # depot p12 with the landmark count's preferred operators 665 expansions (no plan in 30 s without them), but
        # logistics00's 14 tasks of 9-15 packages 2,024 expansions and 844 steps in all instead of 1,196 and 802.
        self.before = _necessary_orders(rt.pre_lists, achievers if first_achiever_orders else every, lm)
        for k, b in enumerate(disjunctive_before):
            self.before[self.offset + k] = b
        self._orders = _OrderCount(self.before, self.all)
        # action id -> (facts an effect needs, fact landmarks it adds), for the effects that add one at all
        self.achievers: dict[int, list[tuple[int, int]]] = {}
        for i, adds in enumerate(rt.adds):
            added = [p for p in adds if p in lm]
            if added and rt.owner[i] >= 0:
                self.achievers.setdefault(rt.owner[i], []).append((_mask(rt.pre_lists[i]), _mask(added)))

    def accepted(self, parent: int | None, state: int) -> int:
        """The landmarks accepted in `state` reached from a state with `parent` accepted (None: the start)."""
        facts = self.relaxed.extend(state)
        out = (parent or 0) | (self.landmarks & facts)
        for k, m in enumerate(self.disjunctive):
            if m & facts:
                out |= 1 << (self.offset + k)
        return out

    def h(self, accepted: int, state: int) -> int:
        """Landmarks still to reach plus accepted ones needed again: `_future(...).bit_count()`, counted without
        building the set (the two parts are disjoint: one accepted, one not)."""
        facts = self.relaxed.extend(state)
        missing = self.all & ~accepted
        again = self.goal & accepted & ~facts
        lost = self._lost(accepted, facts, again)
        return missing.bit_count() + again.bit_count() + (self._orders.needed(lost, missing) if lost else 0)

    def _future(self, accepted: int, facts: int) -> int:
        """Landmarks still to reach, and accepted ones false now that the goal or a landmark still to reach
        needs (needed again)."""
        missing = self.all & ~accepted
        again = self.goal & accepted & ~facts
        return missing | again | self._orders.before_missing(self._lost(accepted, facts, again), missing)

    def _lost(self, accepted: int, facts: int, again: int) -> int:
        """Accepted landmarks false in `facts`, those in `again` aside."""
        lost = accepted & ~facts & ~again & self.landmarks
        for k, m in enumerate(self.disjunctive):
            if not m & facts:
                lost |= accepted & (1 << (self.offset + k))
        return lost

    def preferred(self, accepted: int, state: int, action_ids: list[int]) -> set[int]:
        """The ids among `action_ids` (applicable in `state`) with an effect that fires now and adds a fact
        landmark not yet accepted or needed again (not the facts of disjunctive ones: measured, see the top)."""
        facts = self.relaxed.extend(state)
        future = self._future(accepted, facts)
        wanted = future & ((1 << self.offset) - 1)
        out = set()
        achievers = self.achievers
        for i in action_ids:
            for pre, added in achievers.get(i, ()):
                if added & wanted and pre & facts == pre:
                    out.add(i)
                    break
        return out


class _OrderCount:
    """How many of the `lost` landmarks come before some landmark in `missing` (by the orders `before`: landmark ->
    mask of those after it). Few lost ones are walked bit by bit; many go through numpy over the orders' edges
    (miconic hard p13: ~1,100 landmarks, 1,280 orders, hundreds lost and missing in every state; lazy_ff with
    landmarks 10.7 s bit by bit, 8.4 s so)."""

    WALK = 24  # lost landmarks up to which the bit walk is the cheaper

    def __init__(self, before: dict[int, int], all_bits: int) -> None:
        self.before = before
        edges = [(a, b) for a, bs in before.items() for b in atom_ids(bs)]
        self.nbytes = (all_bits.bit_length() + 7) // 8
        self.positions = np.array(sorted({x for e in edges for x in e}), dtype=np.int64)
        index = {int(x): i for i, x in enumerate(self.positions)}
        self.first = np.array([index[a] for a, _ in edges], dtype=np.int64)
        self.then = np.array([index[b] for _, b in edges], dtype=np.int64)

    def before_missing(self, lost: int, missing: int) -> int:
        """The landmarks of `lost` that come before some landmark in `missing`, walked bit by bit."""
        out, before = 0, self.before
        while lost:
            low = lost & -lost
            if before.get(low.bit_length() - 1, 0) & missing:
                out |= low
            lost ^= low
        return out

    def needed(self, lost: int, missing: int) -> int:
        """How many landmarks `before_missing` would return."""
        if lost.bit_count() <= self.WALK or not len(self.first):
            return self.before_missing(lost, missing).bit_count()
        hit = np.zeros(len(self.positions), dtype=bool)
        hit[self.first[self._bits(missing)[self.then]]] = True
        return int(np.count_nonzero(hit & self._bits(lost)))

    def _bits(self, x: int) -> np.ndarray:
        """x's bits at `positions`, as booleans."""
        raw = np.frombuffer(x.to_bytes(self.nbytes, "little"), dtype=np.uint8)
        return np.unpackbits(raw, bitorder="little")[self.positions].astype(bool)


MAX_DISJUNCTIVE = 4  # facts in a disjunctive landmark at most (FD's lm_rhw: fewer than 5)
MAX_DISJUNCTIVE_LANDMARKS = 1000  # back-chaining stops here
FIRST_ACHIEVER_SECONDS = 1.0  # for the relaxed explorations of the first achievers, then the labels' candidates count


def _disjunctive(task: Task, rt: object, achievers: dict[int, list[int]], lm: set[int], true: set[int],
                 finder: FirstAchievers) -> tuple[list[int], list[int]]:
    """Disjunctive landmarks by back-chaining (Richter, Helmert & Westphal 2008): where every possible first
    achiever of a landmark B needs some fact of predicate P, one of those facts must be reached first; and so on
    from each disjunctive landmark found. `achievers`: fact landmark false initially -> its first achievers.
    Returns the disjunctions (fact bit sets of 2..MAX_DISJUNCTIVE facts, none true initially, none a fact landmark)
    and, for each, the landmarks it comes before (fact bits, and `rt.size` + k for the k-th disjunction)."""
    pred = [a[0] for a in task.atoms] + ["not " + a[0] for a in task.atoms]  # fact id -> its predicate
    static = {f for f in true if not finder.adders.get(f)}  # never changes: no choice to make there
    found: dict[int, int] = {}  # disjunction -> the landmarks it comes before
    after: dict[int, list[int]] = {}  # disjunction -> the disjunctions it comes before
    todo: deque[tuple[int, list[int]]] = deque((1 << b, ops) for b, ops in achievers.items())
    chained = True
    while todo:
        target, ops = todo.popleft()
        groups_per_op = []
        for op in ops:
            groups: dict[str, set[int]] = {}
            for q in rt.pre_lists[op]:
                if q not in static:
                    groups.setdefault(pred[q], set()).add(q)
            groups_per_op.append(groups)
        if not groups_per_op:
            continue
        for p in set(groups_per_op[0]).intersection(*groups_per_op[1:]):
            facts = set().union(*(groups[p] for groups in groups_per_op))
            if not 2 <= len(facts) <= MAX_DISJUNCTIVE or facts & true or facts & lm:
                continue
            m = _mask(facts)
            new = m not in found
            if target in found:  # a disjunction before a disjunction
                after.setdefault(m, []).append(target)
                found.setdefault(m, 0)
            else:
                found[m] = found.get(m, 0) | target
            if new and chained and len(found) < MAX_DISJUNCTIVE_LANDMARKS:
                first = finder.of(facts)
                chained = first is not None  # the budget spent: no more back-chaining
                if first:
                    todo.append((m, first))
    masks = list(found)
    index = {m: k for k, m in enumerate(masks)}
    before = [found[m] | sum(1 << (rt.size + index[t]) for t in set(after.get(m, ()))) for m in masks]
    return masks, before


def _first_achievers(b: int, ops: list[int], pre_lists: list[list[int]], labels: dict[int, int] | None) -> list[int]:
    """The achievers of fact `b` among `ops` none of whose preconditions has `b` in its label (the facts every relaxed
    path to it needs as conditions on the way). A superset of `FirstAchievers.of({b})`, which also rules out what can
    be reached only by an action that adds b on the side (depot: a crate moved only by lifting it, which clears the
    crate below), at the cost of an exploration."""
    if labels is None:
        return []
    bit = 1 << b
    return [op for op in ops if all(q in labels and not labels[q] & bit for q in pre_lists[op])]


def _necessary_orders(pre_lists: list[list[int]], achievers: dict[int, list[int]],
                      lm: set[int]) -> dict[int, int]:
    """landmark A -> the landmarks B (false initially) that A is a precondition of every given achiever of."""
    before: dict[int, int] = {}
    for b, ops in achievers.items():
        need = lm.intersection(pre_lists[ops[0]])
        for op in ops[1:]:
            need.intersection_update(pre_lists[op])
        for a in need - {b}:
            before[a] = before.get(a, 0) | (1 << b)
    return before


def _mask(facts: object) -> int:
    out = 0
    for f in facts:
        out |= 1 << f
    return out


def _zhu_givan(init: int, pre_lists: list[list[int]], adds: list[list[int]], goal: int,
               deadline: float) -> tuple[int, dict[int, int] | None]:
    """The union of the goal atoms' landmark labels (goal atoms alone if the deadline passes first), and the labels:
    fact -> the facts every relaxed path to it makes true (None after the deadline)."""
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
            return goal, None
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
    return out, label
