"""Precondition atoms that only the initial state can make true: they prune grounding like static atoms.

A fluent atom that no add effect can produce (no effect of its predicate whose argument types overlap the
atom's) is true in a reachable state only if it is true in `:init`: actions may delete it, never add it.
Spanner: `(at ?n ?l)` for a nut (only men move), so `tighten_nut` needs a nut where it starts, and grounds
to spanners x nuts instead of locations x spanners x nuts (hard p16: 3.4 million -> 45,000 actions). The
grounder joins such atoms against the initial facts, as it joins static atoms against the static facts.

Consequence: the ground actions depend on those initial facts, so they are part of the grounding cache's
key, and a state given from outside (`state_from_facts`) in which such an atom is true without being true
initially (a nut that moved, in a domain where nuts cannot move) has no action that needs it.
"""

from __future__ import annotations

from collections.abc import Iterator

from .grounding import conjuncts
from .lifted import Atom, DomainModel, Formula


def init_only_atoms(domain: DomainModel, static_preds: set[str]) -> set[int]:
    """`id()`s of the positive fluent atoms, in preconditions and effect conditions, that no add effect can
    produce (the objects of `domain`'s parsed schemas, so the set is valid for that object only)."""
    adds: dict[str, list[tuple[str, ...]]] = {}
    for schema in domain.actions.values():
        types = dict(schema.parameters)
        for e in schema.effects:
            if e.is_add:
                local = {**types, **dict(e.variables)}
                adds.setdefault(e.atom.pred, []).append(tuple(_type_of(a, local, domain) for a in e.atom.args))
    found: set[int] = set()
    for schema in domain.actions.values():
        params = dict(schema.parameters)
        conditions = [(schema.precondition, params)] + [(e.condition, {**params, **dict(e.variables)})
                                                        for e in schema.effects]
        for condition, types in conditions:
            for atom in _positive_atoms(condition):
                if atom.pred in static_preds:
                    continue
                pattern = tuple(_type_of(a, types, domain) for a in atom.args)
                if not any(all(_related(p, q, domain) for p, q in zip(pattern, add))
                           for add in adds.get(atom.pred, ())):
                    found.add(id(atom))
    return found


def init_only_predicates(domain: DomainModel, atoms: set[int]) -> set[str]:
    """The predicates of those atoms: their initial facts belong in the grounding cache's key."""
    return {a.pred for schema in domain.actions.values()
            for f in [schema.precondition, *(e.condition for e in schema.effects)]
            for a in _positive_atoms(f) if id(a) in atoms}


def _positive_atoms(f: Formula) -> Iterator[Atom]:
    """Atoms the grounder may join on: positive top-level conjuncts (as `Grounder.bindings` uses them)."""
    return (c for c in conjuncts(f) if isinstance(c, Atom))


def _type_of(arg: str, types: dict[str, str], domain: DomainModel) -> str:
    if arg.startswith("?"):
        return types.get(arg, "object")
    return domain.constants.get(arg, "object")


def _related(a: str, b: str, domain: DomainModel) -> bool:
    """Whether objects of type a can be objects of type b: one is the other's ancestor (or equal)."""
    return _is_under(a, b, domain) or _is_under(b, a, domain)


def _is_under(t: str, ancestor: str, domain: DomainModel) -> bool:
    seen = set()
    while t is not None and t not in seen:
        if t == ancestor or ancestor == "object":
            return True
        seen.add(t)
        t = domain.types.get(t, "object") if t != "object" else None
    return False
