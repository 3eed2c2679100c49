"""The delete relaxation every relaxed heuristic shares (FF's two kernels, the landmarks): its facts and unary
operators, built once per task.

Facts: the task's atoms, and for each atom some condition or the goal needs *false*, a fact "not p" (id n + p),
true where p is false and added by every action that deletes p: how Fast Downward's translation lets the
relaxation see negative conditions. Without it a goal of negative literals is invisible (quantum-layout: every
goal is `(not (rcnot g))`, h was 1 in every state). Derived atoms are left out of this (no action deletes them).

Operators: one per ground action and disjunct of its precondition, one more per conditional effect and disjunct
of its condition (the action's precondition included), one per ground axiom rule (owner AXIOM: no action to
prefer). Disjunctions are split up to MAX_DISJUNCTS per action; beyond, only the top-level literals count (a
relaxation still: h stays an estimate, and infinity still proves a dead end).
"""

from __future__ import annotations

import weakref

from ..pddl import Task, atom_ids
from ..pddl.task import gc_paused

AXIOM = -1  # the owner of a relaxed operator that stands for an axiom rule, not an action
MAX_DISJUNCTS = 8


class RelaxedTask:
    """`pre_lists`, `adds`, `owner` (one entry per operator), `size` facts, the goal's facts, `extend(state)`."""

    def __init__(self, task: Task) -> None:
        n = self.n = len(task.atoms)
        derived = task.axioms.derived_mask if task.axioms is not None else 0
        self.negmask = _negative_atoms(task) & ~derived
        self.size = 2 * n if self.negmask else n
        self.pre_lists: list[list[int]] = []
        self.adds: list[list[int]] = []
        self.owner: list[int] = []
        for a in task.actions:
            # a precondition's literals are already in its masks: only its general part needs the DNF walk
            # (ferry hard p13: 67,600 `sail` actions with one negative literal, 0.21 s walked, 0.15 s from the masks)
            bases = [list(a.pre_atoms)] if a.plain else [sorted(d) for d in self._condition(a.pre)]
            adds = list(a.add_atoms) + self._negations(a.del_atoms)
            for base in bases:
                self._op(base, adds, a.id)
                for ce in a.cond_effects:
                    ce_adds = atom_ids(ce.add) + self._negations(atom_ids(ce.delete))
                    for cond in self._condition(ce.cond):
                        self._op(sorted(set(base) | cond), ce_adds, a.id)
        covered = set(atom_ids(self.negmask))
        for head, pos, neg, rest in task.axioms.rules() if task.axioms is not None else ():
            base = set(pos) | {n + p for p in neg if p in covered}
            for atoms in [base] if rest is None else [base | d for d in self._disjuncts(rest)]:
                self._op(sorted(atoms), [head], AXIOM)
        self.goal = atom_ids(task.goal.pos) + [n + p for p in atom_ids(task.goal.neg & self.negmask)]
        self.goal_neg_unseen = task.goal.neg & ~self.negmask  # negative goals the facts do not cover (derived)

    def extend(self, state: int) -> int:
        """The relaxation's facts of `state`: its atoms, and "not p" for each covered atom p that is false."""
        return state | ((~state & self.negmask) << self.n) if self.negmask else state

    def _op(self, pre: list[int], adds: list[int], owner: int) -> None:
        self.pre_lists.append(pre)
        self.adds.append(adds)
        self.owner.append(owner)

    def _negations(self, deleted: tuple[int, ...] | list[int]) -> list[int]:
        m = self.negmask
        return [self.n + p for p in deleted if m >> p & 1]

    def _condition(self, c: object) -> list[set[int]]:
        """The facts a ground Condition needs, per disjunct (its masks, and its general part split)."""
        base = set(atom_ids(c.pos)) | {self.n + p for p in atom_ids(c.neg & self.negmask)}
        return [base] if c.rest is None else [base | d for d in self._disjuncts(c.rest)]

    def _disjuncts(self, g: tuple) -> list[set[int]]:
        """The facts of each disjunct of a ground formula (negation normal form: `not` only on atoms); one
        disjunct of the top-level literals where there would be more than MAX_DISJUNCTS."""
        out = self._dnf(g)
        if out is None:
            facts: set[int] = set()
            for x in g[1] if g[0] == "and" else (g,):
                if x[0] in ("atom", "not"):
                    facts |= self._dnf(x)[0]
            return [facts]
        return out or [set()]  # unsatisfiable: kept with no precondition (the grounder already dropped what it could)

    def _dnf(self, g: tuple) -> list[set[int]] | None:
        kind = g[0]
        if kind == "atom":
            return [{g[1]}]
        if kind == "not":
            inner = g[1]
            covered = inner[0] == "atom" and self.negmask >> inner[1] & 1
            return [{self.n + inner[1]}] if covered else [set()]
        if kind == "true":
            return [set()]
        if kind == "false":
            return []
        if kind == "or":
            out: list[set[int]] = []
            for x in g[1]:
                d = self._dnf(x)
                if d is None or len(out) + len(d) > MAX_DISJUNCTS:
                    return None
                out.extend(d)
            return out
        acc: list[set[int]] = [set()]  # "and"
        for x in g[1]:
            d = self._dnf(x)
            if d is None or len(acc) * len(d) > MAX_DISJUNCTS:
                return None
            acc = [a | b for a in acc for b in d]
        return acc


def _negative_atoms(task: Task) -> int:
    """The atoms that some precondition, effect condition or the goal needs false (a bit set)."""
    mask = task.goal.neg | _negated(task.goal.rest)
    for a in task.actions:
        if not a.plain:
            mask |= _negated(a.pre_formula)
        for ce in a.cond_effects:
            mask |= ce.cond.neg | _negated(ce.cond.rest)
    return mask


def _negated(g: tuple | None) -> int:
    mask, stack = 0, [g] if g is not None else []
    while stack:
        x = stack.pop()
        if x[0] == "not" and x[1][0] == "atom":
            mask |= 1 << x[1][1]
        elif x[0] in ("and", "or"):
            stack.extend(x[1])
        elif x[0] == "not":
            stack.append(x[1])
    return mask


_CACHE: weakref.WeakKeyDictionary[Task, RelaxedTask] = weakref.WeakKeyDictionary()


def relaxed_task(task: Task) -> RelaxedTask:
    """The relaxation of `task`, built once (the FF kernels and the landmarks share it)."""
    rt = _CACHE.get(task)
    if rt is None:
        with gc_paused():  # ferry hard p13: 2.1-3.9 s with the collector's passes, 1.1 s without
            rt = _CACHE[task] = RelaxedTask(task)
    return rt
