"""Derived predicates evaluated per state without grounding the rules: the lazy task's axioms.

`axioms.AxiomEvaluator` grounds every rule of every axiom once and then evaluates the ground rules in each state;
grounding them is most of the cost of reading an axiom task (psr-large: up to 41 s). A plan's check visits a few
states, so here each state's derived atoms are computed bottom-up from the state's true atoms, as a Datalog
program, stratum by stratum (the least fixpoint per stratum, negation over lower strata only: the semantics of the
grounded rules). Every rule body (`axioms.rule_bodies`: existentials made rule variables, disjunctions split) is
joined once over the true facts of its positive atoms (static, basic, and derived so far); then each newly derived
atom triggers the rules with an atom of its predicate, that atom bound to it and the rest joined (semi-naive
evaluation: psr's `upstream` is a transitive closure, and joining the whole rule again per round cost 0.3 s a
state on psr-large p24). A binding's other conditions (equalities, negations, nested quantifiers) are evaluated in
the state by `Grounder.holds` (`Grounder.ground` and `evaluate` in one pass); a rule that reads a predicate
of its own stratum only inside such a condition is joined whole again whenever that predicate grows.
"""

from __future__ import annotations

import itertools
from collections import defaultdict

from .axioms import _uses, rule_bodies, strata
from .grounding import conjuncts
from .lifted import And, Atom, Eq, Formula
from .task import TaskSemantics, atom_ids

Binding = dict[str, str]


class _Rule:
    """head(args) <- atoms and rest, over typed variables; join plans compiled per trigger atom (-1: none)."""

    __slots__ = ("pred", "head", "types", "atoms", "rest", "fixed", "reads_inside", "plans")

    def __init__(self, pred: str, head: tuple[str, ...], variables: tuple[tuple[str, str], ...],
                 body: Formula) -> None:
        self.pred, self.head, self.types = pred, head, dict(variables)
        parts = conjuncts(body)
        self.atoms = [c for c in parts if isinstance(c, Atom)]
        # `(= ?v obj)` binds ?v before any join (psr: `(= ?sx side1)`); other conditions are tested per binding
        self.fixed = {}
        rest = []
        for c in parts:
            if isinstance(c, Atom):
                continue
            if isinstance(c, Eq) and (c.left in self.types) != (c.right in self.types):
                var, obj = (c.left, c.right) if c.left in self.types else (c.right, c.left)
                if not obj.startswith("?") and self.fixed.get(var, obj) == obj:
                    self.fixed[var] = obj
                    continue
            rest.append(c)
        self.rest: Formula | None = And(tuple(rest)) if rest else None
        self.reads_inside = {p for p, _ in _uses(self.rest, False)} if self.rest is not None else set()
        self.plans: dict[int, tuple] = {}

    def plan(self, first: int) -> tuple:
        """(steps, free variables) joining every atom but `first` once its variables (and the fixed ones) are bound:
        the atom with the most arguments known next; per step (pred, known positions, their terms, fresh variables by
        position)."""
        cached = self.plans.get(first)
        if cached is not None:
            return cached
        bound = set(self.fixed) | ({x for x in self.atoms[first].args if x in self.types} if first >= 0 else set())
        rest = [a for i, a in enumerate(self.atoms) if i != first]
        steps = []
        while rest:
            best = max(rest, key=lambda a: sum(1 for x in a.args if x in bound or x not in self.types))
            rest.remove(best)
            known = tuple(i for i, x in enumerate(best.args) if x in bound or x not in self.types)
            fresh = tuple((i, x) for i, x in enumerate(best.args) if i not in known)
            steps.append((best.pred, known, tuple(best.args[i] for i in known), fresh))
            bound.update(x for _, x in fresh)
        free = tuple(v for v in self.types if v not in bound)
        self.plans[first] = plan = (steps, free)
        return plan


class LiftedAxioms:
    """The axioms of a lazy task (`lazy.LazyTask`), by stratum; `derive(state)` sets exactly the derived atoms that
    hold."""

    def __init__(self, task: TaskSemantics) -> None:
        self.task = task
        levels = strata(task.domain)
        self.derived = set(levels)
        by_level: dict[int, list[_Rule]] = defaultdict(list)
        for axiom in task.domain.axioms:
            head = tuple(v for v, _ in axiom.parameters)
            for variables, body in rule_bodies(axiom.parameters, axiom.body):
                by_level[levels[axiom.pred]].append(_Rule(axiom.pred, head, variables, body))
        self.strata = []
        for k in sorted(by_level):
            rules = by_level[k]
            own = {r.pred for r in rules}
            triggers: dict[str, list[tuple[_Rule, int]]] = defaultdict(list)
            for r in rules:
                for i, a in enumerate(r.atoms):
                    if a.pred in own:
                        triggers[a.pred].append((r, i))
            self.strata.append((rules, triggers, [r for r in rules if r.reads_inside & own]))
        self._reads = {a.pred: set() for a in task.domain.axioms}  # derived predicate -> those its rules read
        for a in task.domain.axioms:
            self._reads[a.pred] |= {q for q, _ in _uses(a.body, False) if q in self.derived}
        self._restricted: dict[frozenset[str], list] = {}
        self._static = task.grounder.static
        self._typed = task.grounder.typed_sets
        self._facts: dict[str, set[tuple[str, ...]]] = {}
        self._index: dict[tuple[str, tuple[int, ...]], dict[tuple[str, ...], list[tuple[str, ...]]]] = {}
        self._mask, self._scanned = 0, 0  # the derived atoms of the table, up to atom `_scanned`
        self._state = 0  # the state being derived (`derive` sets it; the joins and `_fire` add to it)

    @property
    def derived_mask(self) -> int:
        """The bits of every derived atom in the task's atom table so far."""
        atoms = self.task.atoms
        for i in range(self._scanned, len(atoms)):
            if atoms[i][0] in self.derived:
                self._mask |= 1 << i
        self._scanned = len(atoms)
        return self._mask

    def needs(self, preds: set[str]) -> frozenset[str]:
        """The derived predicates among `preds` and every derived predicate they depend on."""
        out, todo = set(), [p for p in preds if p in self.derived]
        while todo:
            p = todo.pop()
            if p not in out:
                out.add(p)
                todo.extend(self._reads[p])
        return frozenset(out)

    def derive(self, state: int, only: frozenset[str] | None = None) -> int:
        """`state` with its derived atoms recomputed from its basic atoms; with `only`, just the atoms of those
        predicates (closed under dependency: `needs`), the others left false."""
        strata = self.strata
        if only is not None and only != self.derived:
            strata = self._restricted.get(only)
            if strata is None:
                strata = self._restricted[only] = [
                    ([r for r in rules if r.pred in only], {p: [t for t in ts if t[0].pred in only]
                                                            for p, ts in triggers.items()},
                     [r for r in rejoined if r.pred in only]) for rules, triggers, rejoined in self.strata]
        s = state & ~self.derived_mask
        atoms = self.task.atoms
        self._facts = defaultdict(set)
        for i in atom_ids(s):
            self._facts[atoms[i][0]].add(atoms[i][1:])
        self._index = {}
        self._state = s
        for rules, triggers, rejoined in strata:
            queue: list[tuple[str, tuple[str, ...]]] = []
            for rule in rules:
                self._fire(rule, -1, dict(rule.fixed), queue)
            while queue:
                grew = set()
                while queue:
                    pred, args = queue.pop()
                    grew.add(pred)
                    for rule, i in triggers.get(pred, ()):
                        b = self._unify(rule, rule.atoms[i].args, args)
                        if b is not None:
                            self._fire(rule, i, b, queue)
                for rule in rejoined:  # its own stratum read inside a condition: joined whole again
                    if rule.reads_inside & grew:
                        self._fire(rule, -1, dict(rule.fixed), queue)
        return self._state

    def _unify(self, rule: _Rule, terms: tuple[str, ...], args: tuple[str, ...]) -> Binding | None:
        b = dict(rule.fixed)
        for t, v in zip(terms, args):
            if t in rule.types:
                bound = b.get(t)
                if bound is None:
                    if v not in self._typed.get(rule.types[t], ()):
                        return None
                    b[t] = v
                elif bound != v:
                    return None
            elif t != v:
                return None
        return b

    def _fire(self, rule: _Rule, first: int, b: Binding, queue: list) -> None:
        """Derive the heads of every binding of `rule` that extends `b` (the trigger atom `first` bound)."""
        steps, free = rule.plan(first)
        known = self._facts[rule.pred]
        for full in self._join(rule, steps, 0, b):
            if free:
                domains = [self.task.objects_of_type.get(rule.types[v], ()) for v in free]
                bindings = ({**full, **dict(zip(free, values))} for values in itertools.product(*domains))
            else:
                bindings = iter((full,))
            for x in bindings:
                args = tuple(x.get(t, t) for t in rule.head)
                if args in known:
                    continue
                if rule.rest is not None and not self.task.grounder.holds(rule.rest, x, self._true):
                    continue
                self._state |= 1 << self.task.atom_id((rule.pred, *args))
                self._add(rule.pred, args)
                queue.append((rule.pred, args))

    def _join(self, rule: _Rule, steps: list, k: int, b: Binding):
        if k == len(steps):
            yield b
            return
        pred, known, terms, fresh = steps[k]
        if not fresh:  # every argument known: a test, not an enumeration
            values = tuple(b.get(t, t) for t in terms)
            if pred in self.task.static_predicates:
                true = (pred, *values) in self._static.facts
            else:
                facts = self._facts.get(pred)
                true = facts is not None and values in facts
            if true:
                yield from self._join(rule, steps, k + 1, b)
            return
        types, typed = rule.types, self._typed
        for args in self._match(pred, known, tuple(b.get(t, t) for t in terms)):
            new = b
            for i, var in fresh:
                v = args[i]
                bound = new.get(var)
                if bound is None:
                    if v not in typed.get(types[var], ()):
                        break
                    if new is b:
                        new = dict(b)
                    new[var] = v
                elif bound != v:
                    break
            else:
                yield from self._join(rule, steps, k + 1, new)

    # ------------------------------------------------------------ the facts true now, indexed by known positions
    def _true(self, atom: tuple[str, ...]) -> bool:
        facts = self._facts.get(atom[0])
        return facts is not None and atom[1:] in facts

    def _match(self, pred: str, positions: tuple[int, ...], values: tuple[str, ...]) -> list[tuple[str, ...]]:
        if pred in self.task.static_predicates:
            return self._static.match(pred, tuple(zip(positions, values)))
        table = self._index.get((pred, positions))
        if table is None:
            table = self._index[(pred, positions)] = defaultdict(list)
            for args in self._facts.get(pred, ()):
                table[tuple(args[p] for p in positions)].append(args)
        return table.get(values, [])

    def _add(self, pred: str, args: tuple[str, ...]) -> None:
        self._facts[pred].add(args)
        for (p, positions), table in self._index.items():
            if p == pred:
                table[tuple(args[i] for i in positions)].append(args)
