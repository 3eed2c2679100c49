"""The ground task and THE simulator: `applicable_actions`, `is_applicable`, `apply`, `is_goal`.

`TaskSemantics` holds the simulator and what a task is before grounding; `Task` grounds every action on top of it,
`lazy.LazyTask` only the actions it is asked about (a plan's check). Both run the same `is_applicable` and `apply`.

A state is a Python int used as a bit set over the task's fluent atoms: compact, hashable, and
set operations are single machine-level big-int operations. Everything in teriyaki that needs PDDL
semantics (validator, planners, decoder mask, SPEM) calls these methods; there is no other copy.

Semantics (PDDL 2.1 / ADL): every effect condition is evaluated in the pre-state, then deletes are
applied before adds (an atom both deleted and added ends up true).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import gc
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, NewType

from .actions import ActionGrounder, Condition, GroundAction, SuccessorGenerator
from .ground_cache import cache_key, load_grounding, save_grounding
from .grounding import Grounder, StaticIndex, conjuncts, evaluate
from .init_only import init_only_atoms, init_only_predicates
from .lifted import ActionSchema, And, Atom, DomainModel, Eq, Formula, Not, ProblemModel, type_members
from .syntax import load_domain, load_problem

if TYPE_CHECKING:
    from typing import Self

    from .axioms import AxiomEvaluator

State = NewType("State", int)
_SUCCESSOR_CACHE_LIMIT = 2_000_000  # states; ~0.5 GB for joint_bar, whose whole space is ~3e5 states


NOT = "not"  # a goal literal's marker in executors' goal facts: PDDL reserves the word, no predicate has the name


class TaskSemantics:
    """What a task is before any action is grounded, and the simulator every task shares: the objects and their
    types, the static facts, the atom table a state's bits index, and `is_applicable` / `apply` / `is_goal` with
    the explanations the validator and SPEM print. `Task` grounds every action on top of it; `lazy.LazyTask`
    instantiates only the actions it is asked about."""

    atoms: list[tuple[str, ...]]
    atom_index: dict[tuple[str, ...], int]
    grounder: Grounder
    goal: Condition

    def _read_task(self, domain: DomainModel, problem: ProblemModel) -> None:
        self.domain, self.problem = domain, problem
        self.objects: dict[str, str] = {**domain.constants, **problem.objects}
        self.objects_of_type = _objects_of_type(self.objects, domain.types)
        changed = {e.atom.pred for a in domain.actions.values() for e in a.effects}
        self.derived_predicates = {a.pred for a in domain.axioms}
        self.static_predicates = set(domain.predicates) - changed - self.derived_predicates
        self.static_facts = {(a.pred, *a.args) for a in problem.init if a.pred in self.static_predicates}
        # Costs count where the problem asks for them (`:metric minimize (total-cost)`), as in FD and VAL.
        self.metric = problem.metric

    def atom_id(self, atom: tuple[str, ...]) -> int:
        """The index of a fluent atom (added to the table if new); a state's bit `i` is atom `i`."""
        return _intern(self.atoms, self.atom_index, atom)

    def with_goal(self, facts: Iterable[tuple[str, ...]]) -> Self:
        """The same task with another (conjunctive) goal; grounding and caches are shared. A fact `("not", p, x...)`
        asks for `(p x...)` to be false (`goal_literals`)."""
        other = copy.copy(self)
        goal = And(tuple(Not(Atom(f[1], tuple(f[2:]))) if f[0] == NOT else Atom(f[0], tuple(f[1:]))
                         for f in sorted(facts)))
        other.problem = dataclasses.replace(self.problem, goal=goal)
        other.goal = Condition(self.grounder.ground(goal, {}))
        return other

    # ------------------------------------------------------------ the simulator
    @staticmethod
    def is_applicable(state: int, action: GroundAction) -> bool:
        """Whether `action`'s precondition holds in `state`."""
        return action.pre.holds(state)

    @staticmethod
    def apply(state: int, action: GroundAction) -> State:
        """Successor state; assumes `action` is applicable (check with `is_applicable`)."""
        add, delete = action.add, action.delete
        hits = state & action._trigger_mask
        while hits:
            bit = hits & -hits
            hits ^= bit
            for ce in action._triggered[bit]:
                if ce.cond.holds(state):
                    add |= ce.add
                    delete |= ce.delete
        for ce in action._always:
            if ce.cond.holds(state):
                add |= ce.add
                delete |= ce.delete
        return State((state & ~delete) | add)

    def derive(self, basic: int) -> State:
        """The state with `basic`'s basic atoms and the derived atoms they imply (here: none)."""
        return State(basic)

    def _apply_and_derive(self, state: int, action: GroundAction) -> State:
        """`apply` where the domain has derived predicates (each task sets it so): the successor, then its derived
        atoms, as the task's own `derive` computes them."""
        return self.derive(TaskSemantics.apply(state, action))

    def is_goal(self, state: int) -> bool:
        """Whether the goal holds in `state`."""
        return self.goal.holds(state)

    # ------------------------------------------------------------ conversions
    def goal_literals(self) -> frozenset[tuple[str, ...]]:
        """The goal's literals as facts, what an executor's goal is (`with_goal` reads them back): its atoms, and
        `("not", p, x...)` for each atom it asks to be false ("all lights off"). A goal beyond literals (a
        disjunction, a quantifier) gives its top-level atoms only."""
        return frozenset(self.facts(self.goal.pos)) | {(NOT, *f) for f in self.facts(self.goal.neg)}

    def facts(self, state: int) -> list[tuple[str, ...]]:
        """The fluent atoms true in `state`, as (predicate, arg, ...) tuples, in atom order."""
        out, i = [], 0
        while state:
            if state & 1:
                out.append(self.atoms[i])
            state >>= 1
            i += 1
        return out

    def state_from_facts(self, facts: Iterable[tuple[str, ...]]) -> State:
        """The state in which exactly these fluent facts hold (static facts are checked, not stored; derived atoms
        are recomputed from the others)."""
        s = 0
        for f in facts:
            if f[0] in self.static_predicates:
                continue
            s |= 1 << self.atom_id(tuple(f))
        return self.derive(s)

    def holds(self, state: int, atom: tuple[str, ...]) -> bool:
        """Whether fact `atom` (static or fluent) holds in `state`."""
        if atom[0] in self.static_predicates:
            return atom in self.static_facts
        i = self.atom_index.get(atom)
        return i is not None and bool(state >> i & 1)

    # ------------------------------------------------------------ explanations (validator, SPEM logs)
    def unsatisfied(self, f: Formula, binding: dict[str, str], state: int) -> list[str]:
        """The literals of `f` (under `binding`) that are false in `state`, ground and printable."""
        out = []
        for c in conjuncts(f):
            if not self._true(c, binding, state):
                out.append(_show(c, binding))
        return out

    def _true(self, f: Formula, b: dict[str, str], state: int) -> bool:
        return evaluate(self.grounder.ground(f, b), state)

    def goal_unsatisfied(self, state: int) -> list[str]:
        """The goal's conditions that do not hold in `state`, as text (for the validator's and SPEM's messages)."""
        return self.unsatisfied(self.problem.goal, {}, state)


class Task(TaskSemantics):
    """A grounded planning task (domain + problem)."""

    def __init__(self, domain: DomainModel, problem: ProblemModel) -> None:
        self._read_task(domain, problem)
        self.init_only = init_only_atoms(domain, self.static_predicates | self.derived_predicates)
        init_dependent = init_only_predicates(domain, self.init_only)
        self.init_only_facts = frozenset((a.pred, *a.args) for a in problem.init if a.pred in init_dependent)
        costs = tuple(sorted(problem.functions.items())) if problem.metric else None
        key = (tuple(self.objects.items()), frozenset(self.static_facts), self.init_only_facts, costs)
        # A grounding pruned by reachability (large tasks only, grounding.REACHABILITY_AFTER) holds for its own
        # initial state only: it is shared under the key and that state's fluent facts.
        self.fluent_init = frozenset((a.pred, *a.args) for a in problem.init if a.pred not in self.static_predicates)
        cache = domain.grounding_cache
        shared = cache.get(key)
        if shared is not None and shared.init is not None and shared.init != self.fluent_init:
            shared = cache.get((key, self.fluent_init))
        if shared is None:
            if len(cache) >= 16:
                cache.clear()
            with gc_paused():  # grounding allocates ~10^5 objects, none of them cyclic garbage: the
                shared = _GroundActions(self, key)  # collector's passes cost 1/3
            cache[key if shared.init is None or key not in cache else (key, self.fluent_init)] = shared
        self.actions: list[GroundAction] = shared.actions
        self.action_index = shared.action_index
        self._generator = shared.generator
        self._successors = shared.successor_cache
        self.axioms: AxiomEvaluator | None = shared.axioms
        if self.axioms is not None:  # derived atoms are recomputed after every action
            self.apply = self._apply_and_derive  # type: ignore[method-assign]
        # Problem-specific atoms (init/goal facts no action mentions) extend a copy of the shared table.
        self.atoms: list[tuple[str, ...]] = list(shared.atoms)
        self.atom_index: dict[tuple[str, ...], int] = dict(shared.atom_index)
        self.grounder = Grounder(self.static_predicates, shared.static_index, self.objects_of_type, self.atom_id)
        init = sum(1 << self.atom_id((a.pred, *a.args))  # the same order as sorting every fact, filtered first
                   for a in sorted((a for a in problem.init if a.pred not in self.static_predicates), key=str))
        self.init = State(self.axioms.derive(init) if self.axioms else init)
        self.goal = Condition(self.grounder.ground(problem.goal, {}))

    @classmethod
    def from_files(cls, domain: str | Path | DomainModel, problem: str | Path) -> Task:
        """The task of a domain (file or parsed model) and a problem file."""
        d = domain if isinstance(domain, DomainModel) else load_domain(domain)
        return cls(d, load_problem(problem, d))

    # ------------------------------------------------------------ the simulator
    def applicable_actions(self, state: int) -> list[GroundAction]:
        """The ground actions whose preconditions hold in `state` (the one simulator every user shares)."""
        return self._generator.applicable(state)

    def basic_successor(self, state: int, action: GroundAction) -> int:
        """The successor's basic atoms only (derived ones cleared, not recomputed; `derive` completes it): a search
        skips a successor it has seen before paying for its axioms. Without axioms, the successor itself."""
        s = TaskSemantics.apply(state, action)
        return s & ~self.axioms.derived_mask if self.axioms is not None else s

    def derive(self, basic: int) -> State:
        """The state with `basic`'s basic atoms and the derived atoms they imply."""
        return State(self.axioms.derive(basic) if self.axioms is not None else basic)

    def successor_states(self, state: int) -> tuple[int, ...]:
        """Distinct successor states, in action order, memoised: problems that share objects and static
        facts share the cache (a data set or a test set explores one state space again and again)."""
        succ = self._successors.get(state)
        if succ is None:
            if len(self._successors) >= _SUCCESSOR_CACHE_LIMIT:
                self._successors.clear()
            apply = self.apply
            succ = self._successors[state] = tuple(dict.fromkeys(apply(state, a) for a in
                                                                 self._generator.applicable(state)))
        return succ

    def successor_cache_clear(self) -> None:
        """Forget the cached successors (memory for long searches)."""
        self._successors.clear()

    def successors(self, state: int) -> Iterator[tuple[GroundAction, State]]:
        """(action, next state) for every action applicable in `state`."""
        for a in self._generator.applicable(state):
            yield a, self.apply(state, a)

    def find_action(self, name: str, args: tuple[str, ...]) -> GroundAction | None:
        """The ground action `(name args)`, or None if the task has none such (not grounded: its static precondition is
        false)."""
        return self.action_index.get((name, tuple(args)))


@contextlib.contextmanager
def gc_paused() -> Iterator[None]:
    """No cyclic garbage collection inside: for building large tables of long-lived objects, where each pass
    walks them all and frees nothing."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _intern(atoms: list[tuple[str, ...]], index: dict[tuple[str, ...], int], atom: tuple[str, ...]) -> int:
    """The index of `atom` in the atom table, appending it if new."""
    i = index.get(atom)
    if i is None:
        i = index[atom] = len(atoms)
        atoms.append(atom)
    return i


def _show(f: Formula, b: dict[str, str]) -> str:
    if isinstance(f, Atom):
        return str(Atom(f.pred, tuple(b.get(a, a) for a in f.args)))
    if isinstance(f, Eq):
        return str(Eq(b.get(f.left, f.left), b.get(f.right, f.right)))
    if isinstance(f, Not):
        return f"(not {_show(f.arg, b)})"
    text = str(f)
    for var, val in sorted(b.items(), key=lambda kv: -len(kv[0])):
        text = text.replace(var, val)
    return text


def _objects_of_type(objects: dict[str, str], types: dict[str, str | None]) -> dict[str, list[str]]:
    """The objects of every type, its subtypes' included; every object is an `object`; an object or type of type
    `(either a b)` belongs to a and b (and their ancestors), and a union named in a declaration lists its members'."""
    out: dict[str, list[str]] = {t: [] for t in types}
    out["object"] = []
    for o, t in objects.items():
        seen: set[str] = set()
        stack = [t]
        while stack:
            u = stack.pop()
            if u is None or u in seen:
                continue
            seen.add(u)
            out.setdefault(u, []).append(o)
            if u.startswith("(either "):
                stack.extend(type_members(u))
            elif u != "object":
                stack.append(types.get(u) or "object")
        if "object" not in seen:
            out["object"].append(o)
    for u in types:  # a union the domain names holds its members' objects
        if u.startswith("(either "):
            out[u] = list(dict.fromkeys(o for m in type_members(u) for o in out.get(m, ())))
    return out


def _cost_function(task: TaskSemantics) -> Callable[[ActionSchema, dict[str, str]], float | None] | None:
    """A ground action's cost: with a metric, the sum of its schema's total-cost terms (static function values
    from :init; none: 0); without one, 1 (plan length), as Fast Downward and VAL count. None where a term has no
    value in :init: such an action is not grounded (VAL could not count it; elevators' `travel-slow` is defined
    only for the floor pairs a slow lift serves)."""
    if not task.metric:
        return None
    values = task.problem.functions

    def cost_of(schema: ActionSchema, binding: dict[str, str]) -> float | None:
        total: float = 0
        for term in schema.cost:
            if isinstance(term, tuple):
                value = values.get((term[0], *(binding.get(a, a) for a in term[1])))
                if value is None:
                    return None
                total += value
            else:
                total += term
        return total

    return cost_of


class _GroundActions:
    """The ground actions of a domain over given objects and static facts, with their atom table."""

    def __init__(self, task: Task, key: tuple) -> None:
        self.static_index = StaticIndex(task.static_facts)
        self.init: frozenset | None = None  # the initial facts this grounding holds for (None: every state)
        axioms = task.domain.axioms
        stem = cache_key(task.domain.text, key) if task.domain.text and not axioms else None
        stored = load_grounding(stem) if stem else None
        if stored is not None:  # grounded by an earlier process
            self.atoms, self.actions = stored
            self.atom_index: dict[tuple[str, ...], int] = {a: i for i, a in enumerate(self.atoms)}
        else:
            from .reachability import ReachableJoin  # noqa: PLC0415 (a cold start on a cached grounding skips it)

            t0 = time.perf_counter()
            self.atoms, self.atom_index, self.actions = [], {}, []
            join = StaticIndex(task.static_facts | task.init_only_facts) if task.init_only_facts else None
            reachable = ReachableJoin(task.domain, task.static_predicates, task.static_facts, set(task.fluent_init),
                                      task.objects_of_type)
            grounder = Grounder(task.static_predicates, self.static_index, task.objects_of_type, self.atom_id,
                                task.init_only, join, reachable)
            actions = ActionGrounder(grounder, self.atom_id, _cost_function(task))
            static = []  # the ranges of actions of schemas grounded on static joins alone
            for schema in task.domain.actions.values():
                start, joins = len(self.actions), reachable.joins
                actions.ground(schema, self.actions)
                if reachable.joins == joins:
                    static.append((start, len(self.actions)))
            if reachable.used:
                self.init = task.fluent_init
                self.actions = reachable.prune(self.actions, static, self.atoms)
            elif stem:
                save_grounding(stem, self.atoms, self.actions, time.perf_counter() - t0)
        self.axioms = None
        if axioms:  # rules over the same atom table (derived atoms are fluents like the others)
            from .axioms import AxiomEvaluator  # noqa: PLC0415 (only domains with derived predicates need it)

            grounder = Grounder(task.static_predicates, self.static_index, task.objects_of_type, self.atom_id)
            self.axioms = AxiomEvaluator(task.domain, grounder, self.atom_id, list(self.atoms))
        self.action_index = {(a.name, a.args): a for a in self.actions}
        self.generator = SuccessorGenerator(self.actions, len(self.atoms))
        self.successor_cache: dict[int, tuple[int, ...]] = {}

    def atom_id(self, atom: tuple[str, ...]) -> int:
        i = self.atom_index.get(atom)  # `_intern` written out: called once per atom of every ground action
        if i is None:
            i = self.atom_index[atom] = len(self.atoms)
            self.atoms.append(atom)
        return i


def atom_ids(mask: int) -> list[int]:
    """The atom indices set in a state or mask, ascending (one pass per set bit, not per atom; past 4096 bits
    through numpy, since each pass copies the int: psr-large's 182,488 atoms)."""
    if mask.bit_length() > 4096:
        import numpy as np  # noqa: PLC0415 (not at import: `validate`'s cold start)

        raw = np.frombuffer(mask.to_bytes((mask.bit_length() + 7) // 8, "little"), dtype=np.uint8)
        return np.flatnonzero(np.unpackbits(raw, bitorder="little")).tolist()
    out = []
    while mask:
        low = mask & -mask
        out.append(low.bit_length() - 1)
        mask ^= low
    return out
