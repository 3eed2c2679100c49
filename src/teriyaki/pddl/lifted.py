"""The lifted PDDL model every other module walks: atoms, connectives, quantifiers, flat effects, action
schemas with their costs, derived predicates (axioms), domains and problems (small and immutable;
`read_domain.py` and `read_problem.py` build them).

Names are lower case (PDDL is case-insensitive). A type is a declared name or a union written
`(either a b)`: `type_members` splits it, so no registry of unions is needed."""

from __future__ import annotations

from dataclasses import dataclass, field

SUPPORTED_REQUIREMENTS = frozenset(
    {
        "strips", "typing", "equality", "negative-preconditions", "disjunctive-preconditions",
        "conditional-effects", "universal-preconditions", "existential-preconditions",
        "quantified-preconditions", "adl", "derived-predicates", "action-costs",
    }
)


def type_members(t: str) -> tuple[str, ...]:
    """The types a type name stands for: itself, or the members of `(either a b ...)`."""
    return tuple(t[8:-1].split()) if t.startswith("(either ") else (t,)


def either(types: list[str]) -> str:
    """The name of the union of `types` (one type: its own name)."""
    members = sorted(dict.fromkeys(types))
    return members[0] if len(members) == 1 else "(either " + " ".join(members) + ")"


# ---------------------------------------------------------------- formulas (lifted)
# Terms are plain strings; variables keep their leading "?".


@dataclass(frozen=True)
class Atom:
    """A predicate applied to objects or variables (`?x`)."""

    pred: str
    args: tuple[str, ...]

    def __str__(self) -> str:
        return f"({' '.join((self.pred, *self.args))})"


@dataclass(frozen=True)
class Eq:
    """`(= a b)` between objects or variables."""

    left: str
    right: str

    def __str__(self) -> str:
        return f"(= {self.left} {self.right})"


@dataclass(frozen=True)
class Not:
    """Negation of a formula."""

    arg: Formula

    def __str__(self) -> str:
        return f"(not {self.arg})"


@dataclass(frozen=True)
class And:
    """Conjunction of formulas."""

    args: tuple[Formula, ...]

    def __str__(self) -> str:
        return "(and " + " ".join(map(str, self.args)) + ")"


@dataclass(frozen=True)
class Or:
    """Disjunction of formulas."""

    args: tuple[Formula, ...]

    def __str__(self) -> str:
        return "(or " + " ".join(map(str, self.args)) + ")"


@dataclass(frozen=True)
class Quantified:
    """`forall` (universal=True) or `exists` over typed variables."""

    universal: bool
    variables: tuple[tuple[str, str], ...]  # (?var, type)
    body: Formula

    def __str__(self) -> str:
        vs = " ".join(f"{v} - {t}" for v, t in self.variables)
        return f"({'forall' if self.universal else 'exists'} ({vs}) {self.body})"


Formula = Atom | Eq | Not | And | Or | Quantified
TRUE = And(())


@dataclass(frozen=True)
class Effect:
    """One literal effect, flattened from nested `forall` / `when`:
    for every binding of `variables`, if `condition` holds in the pre-state, add/delete `atom`."""

    variables: tuple[tuple[str, str], ...]
    condition: Formula
    atom: Atom
    is_add: bool


# A cost term of an action: a number, or a static function of objects and parameters ("road-length", ("?a", "?b")).
CostTerm = float | int | tuple[str, tuple[str, ...]]


@dataclass(frozen=True)
class ActionSchema:
    """A lifted action: typed parameters, precondition, effects, and the terms its `(increase (total-cost) ...)`
    effects add (empty: cost 0 where the task has a metric, 1 where it has none)."""

    name: str
    parameters: tuple[tuple[str, str], ...]
    precondition: Formula
    effects: tuple[Effect, ...]
    cost: tuple[CostTerm, ...] = ()


@dataclass(frozen=True)
class Axiom:
    """A derived-predicate rule `(:derived (pred ?x ...) body)`: the atom holds wherever the body does."""

    pred: str
    parameters: tuple[tuple[str, str], ...]
    body: Formula


@dataclass
class DomainModel:
    """A parsed domain: types, constants, predicates and action schemas, with its source text and file."""

    name: str
    requirements: frozenset[str]
    types: dict[str, str | None]  # type -> parent (None for the root)
    predicates: dict[str, tuple[str, ...]]  # name -> argument types
    constants: dict[str, str]  # object -> type
    actions: dict[str, ActionSchema]
    file: str | None = None
    text: str = field(default="", repr=False)
    axioms: tuple[Axiom, ...] = ()
    functions: dict[str, tuple[str, ...]] = field(default_factory=dict)  # numeric function -> argument types
    warnings: tuple[str, ...] = ()  # what was read anyway (requirements used but not declared, ...)
    # Ground actions depend only on the objects and static facts, so problems that share them
    # (a generated data set, the paper's test set) share one grounding. Filled by `Task`.
    grounding_cache: dict = field(default_factory=dict, repr=False, compare=False)


@dataclass
class ProblemModel:
    """A parsed problem: typed objects, initial facts and goal formula, with its source text and file."""

    name: str
    domain_name: str
    objects: dict[str, str]  # object -> type, in source order
    init: frozenset[Atom]
    goal: Formula
    file: str | None = None
    text: str = field(default="", repr=False)
    functions: dict[tuple[str, ...], float] = field(default_factory=dict)  # (f, obj, ...) -> value from :init
    metric: bool = False  # `(:metric minimize (total-cost))`: costs count, not steps
