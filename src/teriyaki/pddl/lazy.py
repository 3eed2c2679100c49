"""The task without its grounding: ground actions instantiated one at a time, when they are named.

Checking a plan needs only the actions the plan names, as VAL instantiates them; grounding every action first
costs what the task's whole grounding costs (caldera, folding, labyrinth: 6 s to over 120 s where VAL takes 0.1 s).
`LazyTask` answers "is `(name args)` applicable in this state, and what is its successor" by grounding that one
binding with the code that grounds a whole schema (`ActionGrounder.instantiate`, one source of semantics), over an
atom table that grows as actions and derived atoms name new atoms (an atom not in the table is false in every state
built so far). Derived predicates are evaluated per state over its true atoms (`axioms_lifted.LiftedAxioms`).

Used where actions arrive by name: `validate`, `/v1/validate`, `plan --backend openai`'s per-action check (whose
fallback grounds the task only once it is needed: `grounded`, `to_grounded`). Search, the decoder's mask and whatever
needs every applicable action use `Task`.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

from .actions import ActionGrounder, Condition, GroundAction, LiftedPreAction
from .grounding import Grounder, StaticIndex
from .lifted import DomainModel, Formula, ProblemModel
from .syntax import load_domain, load_problem
from .task import State, Task, TaskSemantics, _cost_function


class LazyTask(TaskSemantics):
    """A planning task whose ground actions are made on demand (`find_action`); the simulator is `Task`'s."""

    def __init__(self, domain: DomainModel, problem: ProblemModel) -> None:
        self._read_task(domain, problem)
        self.atoms: list[tuple[str, ...]] = []
        self.atom_index: dict[tuple[str, ...], int] = {}
        self.grounder = Grounder(self.static_predicates, _PerPredicateIndex(self.static_facts), self.objects_of_type,
                                 self.atom_id)
        self._instantiate = ActionGrounder(self.grounder, self.atom_id, _cost_function(self)).instantiate  # type: ignore[arg-type]
        self._found: dict[tuple[str, tuple[str, ...]], GroundAction | None] = {}
        self._grounded: Task | None = None
        self.axioms = None
        self._action_preds: frozenset[str] | None = None  # the derived predicates a state carries (None: all)
        if domain.axioms:
            from .axioms import _uses  # noqa: PLC0415 (only domains with derived predicates need these)
            from .axioms_lifted import LiftedAxioms  # noqa: PLC0415

            self.axioms = LiftedAxioms(self)
            self.apply = self._apply_and_derive  # type: ignore[method-assign]
            # What actions read (preconditions, effect conditions) is derived in every state; what only the goal reads
            # (psr's `fed` and the `upstream` closure it needs) when a state is completed for the goal or shown.
            read = {p for a in domain.actions.values() for f in (a.precondition, *(e.condition for e in a.effects))
                    for p, _ in _uses(f, False)}
            needed = self.axioms.needs(read)
            self._action_preds = needed if needed != self.axioms.derived else None
        init = 0
        for a in sorted((a for a in problem.init if a.pred not in self.static_predicates), key=str):
            init |= 1 << self.atom_id((a.pred, *a.args))
        self.init = self.derive(init)
        self.goal = Condition(self.grounder.ground(problem.goal, {}))

    @classmethod
    def from_files(cls, domain: str | Path | DomainModel, problem: str | Path) -> LazyTask:
        """The lazy task of a domain (file or parsed model) and a problem file."""
        d = domain if isinstance(domain, DomainModel) else load_domain(domain)
        return cls(d, load_problem(problem, d))

    def find_action(self, name: str, args: tuple[str, ...]) -> GroundAction | None:
        """The ground action `(name args)`, made now if it was not asked for before, its precondition left lifted
        (`is_applicable` tests it); None where the task has none such: an unknown name, a wrong arity, an argument
        not of its parameter's type or an undefined cost (as `Task.find_action`, whose grounding leaves those out;
        an action whose precondition the static facts make false is there, and never applicable)."""
        key = (name, tuple(args))
        if key in self._found:
            return self._found[key]
        action = None
        schema = self.domain.actions.get(name)
        typed = self.grounder.typed_sets
        if schema is not None and len(args) == len(schema.parameters) and all(
                a in typed.get(t, ()) for a, (_, t) in zip(args, schema.parameters)):
            binding = {v: a for (v, _), a in zip(schema.parameters, args)}
            action = self._instantiate(schema, binding, len(self._found), lifted_pre=True)
        self._found[key] = action
        return action

    def is_applicable(self, state: int, action: GroundAction) -> bool:  # type: ignore[override]
        """Whether `action`'s precondition holds in `state`: a lazy action's tested lifted, in one short-circuit pass
        (`Grounder.holds`), any other by its ground condition."""
        if not isinstance(action, LiftedPreAction):
            return action.pre.holds(state)
        index = self.atom_index

        def true(atom: tuple[str, ...]) -> bool:
            i = index.get(atom)
            return i is not None and bool(state >> i & 1)

        return self.grounder.holds(action.schema.precondition, action.binding, true)

    def derive(self, basic: int) -> State:
        """The state with `basic`'s basic atoms and the derived atoms that actions read (all of them where the goal
        reads no other: `complete` adds the rest)."""
        return State(self.axioms.derive(basic, self._action_preds) if self.axioms is not None else basic)

    def complete(self, state: int) -> State:
        """`state` with every derived atom that holds in it (a lazy state carries only those actions read)."""
        return State(state if self._action_preds is None else self.axioms.derive(state))

    # ------------------------------------------------------------ what reads a whole state: completed first
    def is_goal(self, state: int) -> bool:
        """Whether the goal holds in `state`."""
        return self.goal.holds(self.complete(state))

    def facts(self, state: int) -> list[tuple[str, ...]]:
        """The fluent atoms true in `state` (derived ones included), in atom order."""
        return super().facts(self.complete(state))

    def holds(self, state: int, atom: tuple[str, ...]) -> bool:
        """Whether fact `atom` (static, basic or derived) holds in `state`."""
        return super().holds(self.complete(state), atom)

    def unsatisfied(self, f: Formula, binding: dict[str, str], state: int) -> list[str]:
        """The literals of `f` (under `binding`) that are false in `state`, ground and printable."""
        return super().unsatisfied(f, binding, self.complete(state))

    # ------------------------------------------------------------ to the grounded task and back
    def grounded(self) -> Task:
        """The same task with every action grounded (made on first call), for search or a fallback planner."""
        if self._grounded is None:
            self._grounded = Task(self.domain, self.problem)
        return self._grounded

    def to_grounded(self, state: int) -> State:
        """`state` as a state of `grounded()` (the atom tables differ)."""
        return self.grounded().state_from_facts(self.facts(state))


class _PerPredicateIndex(StaticIndex):
    """The static facts, each predicate's sorted when a join first asks for it (as `StaticIndex` orders them all at
    once): a plan's actions join a few predicates of the many a task may list (nomystery p06: 25,000 static facts)."""

    def __init__(self, facts: set[tuple[str, ...]]) -> None:
        self.facts = facts
        self._unsorted: dict[str, list[tuple[str, ...]]] = defaultdict(list)
        for f in facts:
            self._unsorted[f[0]].append(f[1:])
        self._by_pred = {}
        self._cache = {}

    def match(self, pred: str, known: tuple[tuple[int, str], ...]) -> list[tuple[str, ...]]:
        if pred not in self._by_pred:
            self._by_pred[pred] = sorted(self._unsorted.get(pred, ()))
        return super().match(pred, known)
