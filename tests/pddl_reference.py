"""A small, independent PDDL interpreter for the property tests: plain sets of fact tuples, the lifted
formulas walked directly, no grounding, no bit sets, no caches. Slow by design; it shares nothing with
`teriyaki.pddl.task` but the lifted model that the parser produces.

Semantics (PDDL 2.1 / ADL, as the engine claims): every effect condition is evaluated in the pre-state,
deletes are applied before adds, so an atom both deleted and added ends up true.
"""

from __future__ import annotations

from collections.abc import Iterator
from itertools import product

from teriyaki.pddl.lifted import ActionSchema, And, Atom, DomainModel, Eq, Formula, Not, Or, ProblemModel, Quantified

Fact = tuple[str, ...]


class Reference:
    def __init__(self, domain: DomainModel, problem: ProblemModel) -> None:
        self.domain = domain
        self.objects = {**domain.constants, **problem.objects}
        self.init = frozenset((a.pred, *a.args) for a in problem.init)
        self.goal = problem.goal

    # ------------------------------------------------------------ types
    def is_a(self, obj: str, type_: str) -> bool:
        t: str | None = self.objects[obj]
        seen = set()
        while t is not None and t not in seen:
            if t == type_:
                return True
            seen.add(t)
            t = self.domain.types.get(t, "object") if t != "object" else None
        return type_ == "object"

    def of_type(self, type_: str) -> list[str]:
        return [o for o in self.objects if self.is_a(o, type_)]

    # ------------------------------------------------------------ formulas
    def holds(self, f: Formula, b: dict[str, str], facts: frozenset[Fact]) -> bool:
        if isinstance(f, Atom):
            return (f.pred, *(b.get(a, a) for a in f.args)) in facts
        if isinstance(f, Eq):
            return b.get(f.left, f.left) == b.get(f.right, f.right)
        if isinstance(f, Not):
            return not self.holds(f.arg, b, facts)
        if isinstance(f, And):
            return all(self.holds(g, b, facts) for g in f.args)
        if isinstance(f, Or):
            return any(self.holds(g, b, facts) for g in f.args)
        if isinstance(f, Quantified):
            values = (self.holds(f.body, {**b, **dict(zip([v for v, _ in f.variables], combo))}, facts)
                      for combo in product(*(self.of_type(t) for _, t in f.variables)))
            return all(values) if f.universal else any(values)
        raise TypeError(f"unknown formula {f!r}")

    def bindings(self, variables: tuple[tuple[str, str], ...], condition: Formula, b: dict[str, str],
                 facts: frozenset[Fact]) -> Iterator[dict[str, str]]:
        """Every binding of `variables` (extending `b`) under which `condition` holds: backtracking, one
        variable at a time, testing each conjunct as soon as all its variables are bound."""
        conjuncts = list(condition.args) if isinstance(condition, And) else [condition]
        names = [v for v, _ in variables]

        def free(f: Formula) -> set[str]:
            text = str(f)
            return {v for v in names if v in text.replace("(", " ").replace(")", " ").split()}

        needs = [(free(c), c) for c in conjuncts]

        def extend(i: int, cur: dict[str, str]) -> Iterator[dict[str, str]]:
            bound = set(names[:i])
            for vars_, c in needs:
                if vars_ <= bound and (i == 0 or names[i - 1] in vars_) and not self.holds(c, cur, facts):
                    return
            if i == len(names):
                yield dict(cur)
                return
            var, type_ = variables[i]
            for o in self.of_type(type_):
                cur[var] = o
                yield from extend(i + 1, cur)
            cur.pop(var, None)

        yield from extend(0, dict(b))

    # ------------------------------------------------------------ actions
    def applicable(self, schema: ActionSchema, args: tuple[str, ...], facts: frozenset[Fact]) -> bool:
        if len(args) != len(schema.parameters):
            return False
        if not all(self.is_a(o, t) for o, (_, t) in zip(args, schema.parameters)):
            return False
        return self.holds(schema.precondition, dict(zip([p for p, _ in schema.parameters], args)), facts)

    def applicable_actions(self, facts: frozenset[Fact]) -> set[tuple[str, tuple[str, ...]]]:
        out = set()
        for schema in self.domain.actions.values():
            for b in self.bindings(schema.parameters, schema.precondition, {}, facts):
                out.add((schema.name, tuple(b[p] for p, _ in schema.parameters)))
        return out

    def apply(self, schema: ActionSchema, args: tuple[str, ...], facts: frozenset[Fact]) -> frozenset[Fact]:
        b = dict(zip([p for p, _ in schema.parameters], args))
        adds, deletes = set(), set()
        for e in schema.effects:
            for b2 in self.bindings(e.variables, e.condition, b, facts) if e.variables else (
                    [b] if self.holds(e.condition, b, facts) else []):
                atom = (e.atom.pred, *(b2.get(a, a) for a in e.atom.args))
                (adds if e.is_add else deletes).add(atom)
        return frozenset((facts - deletes) | adds)

    def is_goal(self, facts: frozenset[Fact]) -> bool:
        return self.holds(self.goal, {}, facts)
