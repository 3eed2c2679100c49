"""Grounding with static-fact pruning.

A predicate that no effect changes is *static*: its true facts are known from `:init` alone. We use the
static atoms of a conjunctive condition as a database join to enumerate only the bindings that can ever
satisfy it. That is what makes the joint_bar MACRO domain cheap: its `forall (?js ?a5 ?a6 ?a7 ?a8)`
effects would be 3 x 24^4 tuples if enumerated, but the chain `angle-before a5 a6, a6 a7, a7 a8` admits
24, and the join finds exactly those.

Ground formulas are nested tuples, hashable so that equal effect conditions merge:
    ("true",) ("false",) ("atom", i) ("not", g) ("and", (g, ...)) ("or", (g, ...))
with `i` the index of a fluent atom; static atoms and equalities are decided while grounding.
"""

from __future__ import annotations

import itertools
from collections import defaultdict
from collections.abc import Callable, Iterator
from typing import Protocol

from .lifted import And, Atom, Eq, Formula, Not, Or, Quantified


class BindingSource(Protocol):
    """Where bindings come from once static joins leave too many (reachability.ReachableJoin)."""

    def join(self, variables: tuple[tuple[str, str], ...], condition: Formula,
             fixed: dict[str, str]) -> Iterator[dict[str, str]]: ...

REACHABILITY_AFTER = 20_000  # static bindings of one schema (or effect) beyond which only reachable ones are kept
GTRUE = ("true",)
GFALSE = ("false",)
Binding = dict[str, str]


def conjuncts(f: Formula) -> list[Formula]:
    """Top-level conjuncts of a formula (flattening nested `and`)."""
    if isinstance(f, And):
        return [c for a in f.args for c in conjuncts(a)]
    return [f]


class StaticIndex:
    """The static facts, indexed by predicate and by which argument positions are known."""

    def __init__(self, facts: set[tuple[str, ...]]) -> None:
        self.facts = facts
        self._by_pred: dict[str, list[tuple[str, ...]]] = defaultdict(list)
        for f in sorted(facts):  # sorted: grounding order (action ids) must not depend on hash seeds
            self._by_pred[f[0]].append(f[1:])
        self._cache: dict[tuple[str, tuple[int, ...]], dict[tuple[str, ...], list[tuple[str, ...]]]] = {}

    def match(self, pred: str, known: tuple[tuple[int, str], ...]) -> list[tuple[str, ...]]:
        """The argument tuples of static `pred` facts that agree with `known` ((position, object) pairs)."""
        positions = tuple(p for p, _ in known)
        key = (pred, positions)
        table = self._cache.get(key)
        if table is None:
            table = defaultdict(list)
            for args in self._by_pred.get(pred, ()):
                table[tuple(args[p] for p in positions)].append(args)
            self._cache[key] = table
        return table.get(tuple(v for _, v in known), [])


class Grounder:
    """Enumerates the bindings of a schema's parameters that satisfy its static (and init-only) preconditions, joining
    those atoms first."""

    def __init__(self, static_preds: set[str], static: StaticIndex, objects_of_type: dict[str, list[str]],
                 atom_id: Callable[[tuple[str, ...]], int], init_only: set[int] | None = None,
                 join: StaticIndex | None = None, reachable: BindingSource | None = None) -> None:
        self.static_preds = static_preds
        self.static = static
        # Fluent atoms (by id) that only the initial state can make true (init_only.py), joined like static
        # atoms against `join`: the static facts plus the initial facts of their predicates.
        self.init_only = init_only or set()
        self.join = join or static
        self.objects_of_type = objects_of_type
        self.typed_sets = {t: set(objs) for t, objs in objects_of_type.items()}
        self.atom_id = atom_id
        # Where static joins leave more than REACHABILITY_AFTER bindings, the relaxed-reachable ones instead
        # (reachability.py): the grounding then depends on the initial state (`reachable.used`).
        self.reachable = reachable

    # ------------------------------------------------------------ bindings
    def bindings(self, variables: tuple[tuple[str, str], ...], condition: Formula,
                 fixed: Binding) -> Iterator[Binding]:
        """Every binding of `variables` (extending `fixed`) consistent with the static (and init-only) atoms
        that the condition requires positively at top level, its positive equalities, and the variables' types.
        A top-level disjunction is split (as Fast Downward splits actions into their disjuncts), so that each
        disjunct's atoms and equalities join too (folding: `(or (and (= ?d up) (= ?x1 ?x2) (inc ?y1 ?y2)) ...)`)."""
        parts = conjuncts(condition)
        split = next((c for c in parts if isinstance(c, Or)), None)
        if split is not None:
            rest = tuple(c for c in parts if c is not split)
            names = [v for v, _ in variables]
            seen: set[tuple] = set()
            for d in split.args:
                for b in self.bindings(variables, And(rest + tuple(conjuncts(d))), fixed):
                    key = tuple(b.get(v) for v in names)
                    if key not in seen:
                        seen.add(key)
                        yield b
            return
        yield from self._conjunctive_bindings(variables, parts, condition, fixed)

    def _conjunctive_bindings(self, variables: tuple[tuple[str, str], ...], parts: list[Formula],
                              condition: Formula, fixed: Binding) -> Iterator[Binding]:
        var_types = dict(variables)
        atoms = [c for c in parts if isinstance(c, Atom)
                 and (c.pred in self.static_preds or id(c) in self.init_only) and any(a in var_types for a in c.args)]
        start, aliases = self._equalities([c for c in parts if isinstance(c, Eq)], var_types, fixed)
        if start is None:
            return  # the equalities contradict the types or each other
        if aliases:
            atoms = [Atom(a.pred, tuple(aliases.get(x, x) for x in a.args)) for a in atoms]
            var_types = {v: t for v, t in var_types.items() if v not in aliases}
        found = self._join(atoms, start, var_types)
        if aliases:
            found = self._with_aliases(found, aliases, dict(variables))
        if self.reachable is None:
            yield from found
            return
        first: list[Binding] = []
        for b in found:
            if len(first) == REACHABILITY_AFTER:
                break
            first.append(b)
        else:
            yield from first  # few: every static binding, as without reachability (the order stays the same)
            return
        yield from self.reachable.join(variables, condition, fixed)

    def _equalities(self, eqs: list[Eq], var_types: dict[str, str],
                    fixed: Binding) -> tuple[Binding | None, dict[str, str]]:
        """The binding the positive equalities force (a variable equal to an object or a bound variable), and the
        variables equal to another free one (alias -> representative); None if they cannot hold."""
        binding, aliases = dict(fixed), {}

        def value(x: str) -> str:
            x = aliases.get(x, x)
            return binding.get(x, x)

        for e in eqs:
            left, right = value(e.left), value(e.right)
            free_l, free_r = left in var_types and left not in binding, right in var_types and right not in binding
            if free_l and free_r:
                if left != right:
                    aliases = {k: (left if v == right else v) for k, v in aliases.items()}
                    aliases[right] = left
            elif free_l or free_r:
                var, obj = (left, right) if free_l else (right, left)
                if obj.startswith("?") or obj not in self.typed_sets.get(var_types[var], ()):
                    return None, {}
                binding[var] = obj
            elif left != right:
                return None, {}
        for a, rep in aliases.items():
            if rep in binding:  # bound after the alias was made
                binding[a] = binding[rep]
        return binding, {a: r for a, r in aliases.items() if a not in binding}

    def _with_aliases(self, found: Iterator[Binding], aliases: dict[str, str],
                      var_types: dict[str, str]) -> Iterator[Binding]:
        for b in found:
            ok = True
            for a, rep in aliases.items():
                b[a] = b[rep]
                ok = ok and b[a] in self.typed_sets.get(var_types[a], ())
            if ok:
                yield b

    def join_atoms(self, atoms: list[Atom], binding: Binding, var_types: dict[str, str]) -> Iterator[Binding]:
        """Every binding of `var_types`' variables extending `binding` under which all `atoms` are facts of the join
        index (their variables' types respected); variables in no atom range over their type's objects."""
        return self._join(atoms, dict(binding), var_types)

    def _join(self, atoms: list[Atom], binding: Binding, var_types: dict[str, str]) -> Iterator[Binding]:
        if not atoms:
            free = [v for v in var_types if v not in binding]
            domains = [self.objects_of_type.get(var_types[v], []) for v in free]
            for values in itertools.product(*domains):
                yield {**binding, **dict(zip(free, values))}
            return
        # Most constrained atom first: the one with the most arguments already known.
        best = max(range(len(atoms)), key=lambda i: sum(a in binding or a[0] != "?" for a in atoms[i].args))
        atom, rest = atoms[best], atoms[:best] + atoms[best + 1:]
        known = tuple((p, binding.get(a, a)) for p, a in enumerate(atom.args) if a in binding or a[0] != "?")
        for args in self.join.match(atom.pred, known):
            new = dict(binding)
            ok = True
            for a, value in zip(atom.args, args):
                if a[0] != "?":
                    continue
                bound = new.get(a)
                if bound is None:
                    t = var_types.get(a)
                    if t is not None and value not in self.typed_sets.get(t, ()):
                        ok = False
                        break
                    new[a] = value
                elif bound != value:
                    ok = False
                    break
            if ok:
                yield from self._join(rest, new, var_types)

    # ------------------------------------------------------------ formulas
    def ground(self, f: Formula, b: Binding) -> tuple:
        """Ground `f` under binding `b`, deciding static atoms and equalities now."""
        if isinstance(f, Atom):
            args = tuple(b.get(a, a) for a in f.args)
            if f.pred in self.static_preds:
                return GTRUE if (f.pred, *args) in self.static.facts else GFALSE
            return ("atom", self.atom_id((f.pred, *args)))
        if isinstance(f, Eq):
            return GTRUE if b.get(f.left, f.left) == b.get(f.right, f.right) else GFALSE
        if isinstance(f, Not):
            return negate(self.ground(f.arg, b))
        if isinstance(f, And):
            return _and(self.ground(a, b) for a in f.args)
        if isinstance(f, Or):
            return _or(self.ground(a, b) for a in f.args)
        if isinstance(f, Quantified):
            names = [v for v, _ in f.variables]
            domains = [self.objects_of_type.get(t, []) for _, t in f.variables]
            parts = (self.ground(f.body, {**b, **dict(zip(names, vals))}) for vals in itertools.product(*domains))
            return _and(parts) if f.universal else _or(parts)
        raise TypeError(f"not a formula: {f!r}")

    def holds(self, f: Formula, b: Binding, fluent: Callable[[tuple[str, ...]], bool]) -> bool:
        """Whether `f` holds under `b`, `fluent` telling which fluent atoms are true: `evaluate(self.ground(f, b), s)`
        in one pass that stops at the first part that decides, interning no atom (the lazy task's axioms test nested
        quantifiers over every object per binding: philosophers' `blocked`)."""
        if isinstance(f, Atom):
            atom = (f.pred, *(b.get(a, a) for a in f.args))
            return atom in self.static.facts if f.pred in self.static_preds else fluent(atom)
        if isinstance(f, Eq):
            return b.get(f.left, f.left) == b.get(f.right, f.right)
        if isinstance(f, Not):
            return not self.holds(f.arg, b, fluent)
        if isinstance(f, And):
            return all(self.holds(a, b, fluent) for a in f.args)
        if isinstance(f, Or):
            return any(self.holds(a, b, fluent) for a in f.args)
        if isinstance(f, Quantified):
            names = [v for v, _ in f.variables]
            domains = [self.objects_of_type.get(t, []) for _, t in f.variables]
            parts = (self.holds(f.body, {**b, **dict(zip(names, vals))}, fluent)
                     for vals in itertools.product(*domains))
            return all(parts) if f.universal else any(parts)
        raise TypeError(f"not a formula: {f!r}")


def _and(parts) -> tuple:
    out = []
    for g in parts:
        if g == GFALSE:
            return GFALSE
        if g == GTRUE:
            continue
        out.extend(g[1] if g[0] == "and" else (g,))
    if not out:
        return GTRUE
    return out[0] if len(out) == 1 else ("and", tuple(dict.fromkeys(out)))


def _or(parts) -> tuple:
    out = []
    for g in parts:
        if g == GTRUE:
            return GTRUE
        if g == GFALSE:
            continue
        out.extend(g[1] if g[0] == "or" else (g,))
    if not out:
        return GFALSE
    return out[0] if len(out) == 1 else ("or", tuple(dict.fromkeys(out)))


def negate(g: tuple) -> tuple:
    """The negation of a ground formula in negation normal form (De Morgan: `not` only on atoms), so that
    `(not (exists (?p) (and (part ?p) (not (done ?p)))))` grounds to a conjunction of atoms, which conditions keep
    as a bit mask and the relaxed heuristics see (assembly's goal hangs on one)."""
    kind = g[0]
    if kind == "true":
        return GFALSE
    if kind == "false":
        return GTRUE
    if kind == "not":
        return g[1]
    if kind == "and":
        return _or(negate(x) for x in g[1])
    if kind == "or":
        return _and(negate(x) for x in g[1])
    return ("not", g)


def evaluate(g: tuple, state: int) -> bool:
    """Truth of a ground formula in a state (a bit set over fluent atoms)."""
    kind = g[0]
    if kind == "atom":
        return bool(state >> g[1] & 1)
    if kind == "and":
        return all(evaluate(x, state) for x in g[1])
    if kind == "or":
        return any(evaluate(x, state) for x in g[1])
    if kind == "not":
        return not evaluate(g[1], state)
    return kind == "true"
