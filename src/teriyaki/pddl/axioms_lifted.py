"""Derived predicates evaluated per state without grounding the rules: the lazy task's axioms.

`axioms.AxiomEvaluator` grounds every rule of every axiom once and then evaluates the ground rules in each state;
grounding them is most of the cost of reading an axiom task (psr-large: up to 41 s). A plan's check visits a few
states, so here each state's derived atoms are computed bottom-up from the state's true atoms, as a Datalog
program: per stratum, every rule body (`axioms.rule_bodies`: existentials made rule variables, disjunctions split)
is joined over the true facts of its positive atoms (static, basic and derived so far), and the binding's whole
body is then evaluated in the state as the grounded evaluator evaluates it (`Grounder.ground`, `evaluate`); a rule
is joined again in the next round only if a predicate it reads gained atoms in the last one, until nothing new is
derived. Same semantics as the grounded rules (the least fixpoint per stratum, negation over lower strata only).
"""

from __future__ import annotations

from collections import defaultdict
from typing import TYPE_CHECKING

from .axioms import _uses, rule_bodies, strata
from .grounding import Grounder, conjuncts, evaluate
from .lifted import Atom, Formula
from .task import atom_ids

if TYPE_CHECKING:
    from .lazy import LazyTask


class _Rule:
    __slots__ = ("pred", "head", "variables", "atoms", "body", "reads")

    def __init__(self, pred: str, head: tuple[str, ...], variables: tuple[tuple[str, str], ...], body: Formula,
                 reads: set[str]) -> None:
        self.pred, self.head, self.variables, self.body, self.reads = pred, head, variables, body, reads
        self.atoms = [c for c in conjuncts(body) if isinstance(c, Atom)]


class LiftedAxioms:
    """The axioms of a lazy task, by stratum; `derive(state)` sets exactly the derived atoms that hold."""

    def __init__(self, task: LazyTask) -> None:
        self.task = task
        levels = strata(task.domain)
        self.derived = set(levels)
        by_level: dict[int, list[_Rule]] = defaultdict(list)
        for axiom in task.domain.axioms:
            head = tuple(v for v, _ in axiom.parameters)
            for variables, body in rule_bodies(axiom.parameters, axiom.body):
                reads = {p for p, _ in _uses(body, False)}
                by_level[levels[axiom.pred]].append(_Rule(axiom.pred, head, variables, body, reads))
        self.strata = [by_level[k] for k in sorted(by_level)]
        self._static = task.grounder.static
        self._facts: dict[str, set[tuple[str, ...]]] = {}
        self._index: dict[tuple[str, tuple[int, ...]], dict[tuple[str, ...], list[tuple[str, ...]]]] = {}
        # joins over the static facts and the state's true facts (`match`), types as the task's grounder knows them
        self._join = Grounder(task.static_predicates, task.grounder.static, task.objects_of_type, task.atom_id,
                              join=self)  # type: ignore[arg-type]
        self._mask, self._scanned = 0, 0  # the derived atoms of the table, up to atom `_scanned`

    @property
    def derived_mask(self) -> int:
        """The bits of every derived atom in the task's atom table so far."""
        atoms = self.task.atoms
        for i in range(self._scanned, len(atoms)):
            if atoms[i][0] in self.derived:
                self._mask |= 1 << i
        self._scanned = len(atoms)
        return self._mask

    def derive(self, state: int) -> int:
        """`state` with its derived atoms recomputed from its basic atoms."""
        s = state & ~self.derived_mask
        atoms, atom_id, ground = self.task.atoms, self.task.atom_id, self.task.grounder.ground
        self._facts = defaultdict(set)
        for i in atom_ids(s):
            self._facts[atoms[i][0]].add(atoms[i][1:])
        self._index = {}
        for rules in self.strata:
            todo = rules
            while todo:
                grew: set[str] = set()
                for rule in todo:
                    known = self._facts[rule.pred]
                    for b in self._join.join_atoms(rule.atoms, {}, dict(rule.variables)):
                        args = tuple(b.get(x, x) for x in rule.head)
                        if args in known or not evaluate(ground(rule.body, b), s):
                            continue
                        s |= 1 << atom_id((rule.pred, *args))
                        self._add(rule.pred, args)
                        grew.add(rule.pred)
                todo = [r for r in rules if r.reads & grew]
        return s

    # ------------------------------------------------------------ the join's index (Grounder.join.match)
    def match(self, pred: str, known: tuple[tuple[int, str], ...]) -> list[tuple[str, ...]]:
        """The argument tuples of true `pred` facts (static, or in the state being derived) that agree with `known`
        ((position, object) pairs)."""
        if pred in self.task.static_predicates:
            return self._static.match(pred, known)
        positions = tuple(p for p, _ in known)
        table = self._index.get((pred, positions))
        if table is None:
            table = self._index[(pred, positions)] = defaultdict(list)
            for args in self._facts.get(pred, ()):
                table[tuple(args[p] for p in positions)].append(args)
        return table.get(tuple(v for _, v in known), [])

    def _add(self, pred: str, args: tuple[str, ...]) -> None:
        self._facts[pred].add(args)
        for (p, positions), table in self._index.items():
            if p == pred:
                table[tuple(args[i] for i in positions)].append(args)
