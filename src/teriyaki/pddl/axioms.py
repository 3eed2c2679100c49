"""Derived predicates (PDDL 2.2 axioms): ground rules and their evaluation after every action.

A derived atom is true in a state exactly when some rule derives it from the state's basic atoms and the
derived atoms of lower strata (the least fixpoint per stratum, negation only over lower strata: the
semantics of PDDL 2.2, Thiebaux, Hoffmann & Nebel 2005, and of Fast Downward). Derived atoms are bits of
the state like any other fluent atom, so preconditions, goals, the validator and the learned models read
them without knowing they are derived; `Task.apply` recomputes them after each action.

Evaluation is a work list per stratum: each rule is tried once, and again only when an atom its condition
mentions has just been derived (a rule is watched by the atoms of its condition).
"""

from __future__ import annotations

from collections.abc import Callable

from .actions import Condition
from .errors import PDDLError
from .grounding import GFALSE, Grounder, conjuncts
from .lifted import And, Atom, Axiom, DomainModel, Eq, Formula, Not, Or, Quantified


def strata(domain: DomainModel) -> dict[str, int]:
    """The stratum of each derived predicate: at least that of every derived predicate its rules use, and one more
    than that of every one they use under a negation. A cycle through a negation is a one-line PDDLError."""
    derived = {a.pred for a in domain.axioms}
    level = dict.fromkeys(derived, 0)
    edges = [(a.pred, q, negative) for a in domain.axioms for q, negative in _uses(a.body, False) if q in derived]
    for _ in range(len(derived) + 1):
        changed = False
        for p, q, negative in edges:
            need = level[q] + (1 if negative else 0)
            if level[p] < need:
                level[p], changed = need, True
        if not changed:
            return level
    raise PDDLError("derived predicates are not stratifiable (a cycle goes through a negation)", domain.file)


def _uses(f: Formula, negative: bool) -> list[tuple[str, bool]]:
    if isinstance(f, Atom):
        return [(f.pred, negative)]
    if isinstance(f, Eq):
        return []
    if isinstance(f, Not):
        return _uses(f.arg, not negative)
    if isinstance(f, Quantified):
        return _uses(f.body, negative)
    if isinstance(f, (And, Or)):
        return [u for x in f.args for u in _uses(x, negative)]
    return []


class AxiomEvaluator:
    """The ground rules of a task's axioms, by stratum; `derive(state)` sets exactly the derived atoms that hold."""

    def __init__(self, domain: DomainModel, grounder: Grounder, atom_id: Callable[[tuple[str, ...]], int],
                 atoms: list[tuple[str, ...]]) -> None:
        levels = strata(domain)
        self.derived_mask = 0
        ordered: dict[int, list[tuple[int, Condition]]] = {}
        derived = {a.pred for a in domain.axioms}
        for i, atom in enumerate(atoms):  # derived atoms the actions mention (true only where a rule derives them)
            if atom[0] in derived:
                self.derived_mask |= 1 << i
        for axiom in domain.axioms:
            seen: set[tuple[int, tuple]] = set()
            for variables, body_formula in rule_bodies(axiom.parameters, axiom.body):
                for b in grounder.bindings(variables, body_formula, {}):
                    body = grounder.ground(body_formula, b)
                    head = atom_id((axiom.pred, *(b[v] for v, _ in axiom.parameters)))
                    self.derived_mask |= 1 << head
                    if body != GFALSE and (head, body) not in seen:
                        seen.add((head, body))
                        ordered.setdefault(levels[axiom.pred], []).append((head, Condition(body)))
        self.strata = [_Stratum(ordered[k]) for k in sorted(ordered)]

    def rules(self) -> list[tuple[int, Condition]]:
        """Every ground rule as (derived atom, condition), stratum by stratum (for the relaxed heuristics)."""
        return [(h.bit_length() - 1, c) for st in self.strata for h, c in zip(st.heads, st.conds)]

    def derive(self, state: int) -> int:
        """`state` with its derived atoms recomputed from its basic atoms."""
        s = state & ~self.derived_mask
        for stratum in self.strata:
            s = stratum.close(s)
        return s


class _Stratum:
    def __init__(self, rules: list[tuple[int, Condition]]) -> None:
        self.heads = [1 << h for h, _ in rules]
        self.conds = [c for _, c in rules]
        self.watchers: dict[int, list[int]] = {}
        for i, (_, c) in enumerate(rules):
            for atom in _condition_atoms(c):
                self.watchers.setdefault(atom, []).append(i)

    def close(self, s: int) -> int:
        heads, conds, watchers = self.heads, self.conds, self.watchers
        todo = list(range(len(heads)))
        while todo:
            i = todo.pop()
            bit = heads[i]
            if not s & bit and conds[i].holds(s):
                s |= bit
                todo.extend(watchers.get(bit.bit_length() - 1, ()))
        return s


def _condition_atoms(c: Condition) -> list[int]:
    """The atoms whose truth a condition reads (positive literals and those inside its general part)."""
    out = []
    m = c.pos
    while m:
        low = m & -m
        out.append(low.bit_length() - 1)
        m ^= low
    stack = [c.rest] if c.rest is not None else []
    while stack:
        g = stack.pop()
        if g[0] == "atom":
            out.append(g[1])
        elif g[0] == "not":
            stack.append(g[1])
        elif g[0] in ("and", "or"):
            stack.extend(g[1])
    return out


MAX_RULE_BODIES = 64  # rule bodies per axiom from splitting disjunctions; beyond, the rest stays a formula


def rule_bodies(parameters: tuple[tuple[str, str], ...], body: Formula) -> list[tuple[tuple[tuple[str, str], ...],
                                                                                     Formula]]:
    """An axiom as simple rules: `head(x) <- exists y: B(x, y)` becomes `head(x) <- B(x, y)` over x and y, and
    `head <- A and (B or C)` the two rules `head <- A and B`, `head <- A and C` (a derived atom holds where any of
    its rules' bodies does). The grounder then joins each body's static atoms instead of expanding quantifiers over
    every object (optical-telegraphs p31: 53.8 s -> 3.7 s to ground). A variable name already in use stays
    quantified; past MAX_RULE_BODIES, disjunctions stay formulas."""
    out: list[tuple[tuple[tuple[str, str], ...], Formula]] = []
    todo = [(list(parameters), list(conjuncts(body)), [])]
    while todo:
        variables, queue, kept = todo.pop()
        while queue:
            c = queue.pop(0)
            names = {v for v, _ in variables}
            if isinstance(c, Quantified) and not c.universal and not names & {v for v, _ in c.variables}:
                variables = variables + list(c.variables)
                queue.extend(conjuncts(c.body))
            elif isinstance(c, Or) and len(out) + len(todo) + len(c.args) <= MAX_RULE_BODIES:
                for d in c.args[1:]:
                    todo.append((list(variables), queue + conjuncts(d), list(kept)))
                queue.extend(conjuncts(c.args[0]))
            else:
                kept.append(c)
        out.append((tuple(variables), And(tuple(kept)) if len(kept) != 1 else kept[0]))
    return out


def axiom_predicates(axioms: tuple[Axiom, ...]) -> set[str]:
    """The derived predicates of a domain."""
    return {a.pred for a in axioms}
