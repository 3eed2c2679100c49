"""teriyaki as a unified-planning engine: `OneshotPlanner(name="teriyaki")` after `register()`.

A unified-planning problem is written to PDDL (`PDDLWriter`), grounded by our engine, and solved by
the learned planner when one applies: the `model` parameter (a model folder), else the shipped model
of the built-in domain with the same actions and predicates, else the symbolic `ff`
planner. The plan comes back as UP action instances. `TeriyakiPlanner.stream(problem)` yields them
one by one as they are decoded (unified-planning 1.3 has no action-selector mixin to carry that).
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Iterator

import unified_planning as up
from unified_planning.engines import Credits, Engine, PlanGenerationResult, PlanGenerationResultStatus
from unified_planning.engines.mixins import OneshotPlannerMixin
from unified_planning.io import PDDLWriter
from unified_planning.model import ProblemKind
from unified_planning.plans import ActionInstance, SequentialPlan

from ..domains import BUILTIN_DOMAINS, resolve_domain
from ..model.shipped import load_planner
from ..pddl import DomainModel, GroundAction, Task, TeriyakiError, load_domain_text, load_problem_text
from ..planners import PLANNERS

NAME = "teriyaki"
CREDITS = Credits(name="teriyaki", author="the teriyaki developers", contact="", website="",
                  license="MIT", short_description="A learned, streaming PDDL planner (Teriyaki, reimplemented)",
                  long_description="Neural planners whose every action is checked by a PDDL engine, with a "
                  "symbolic fallback; Capitanelli & Mastrogiovanni's Teriyaki, trained locally.")


def register(env: up.environment.Environment | None = None) -> None:
    """Add the engine to unified-planning's factory (idempotent)."""
    factory = (env or up.environment.get_environment()).factory
    if NAME not in factory.engines:
        factory.add_engine(NAME, __name__, "TeriyakiPlanner")


class TeriyakiPlanner(Engine, OneshotPlannerMixin):
    def __init__(self, model: str | None = None, fallback: str | None = "auto", mask: bool = True) -> None:
        Engine.__init__(self)
        OneshotPlannerMixin.__init__(self)
        self.model, self.fallback, self.mask = model, fallback, mask
        self._domains: dict[str, DomainModel] = {}
        self._planners: dict[int, tuple[object, str]] = {}  # id(domain) -> (planner or None, its name)
        self.used = ""  # which planner solved the last problem

    @property
    def name(self) -> str:
        return NAME

    @staticmethod
    def get_credits(**kwargs) -> Credits:
        return CREDITS

    @staticmethod
    def supported_kind() -> ProblemKind:
        kind = ProblemKind(version=2)
        kind.set_problem_class("ACTION_BASED")
        for typing in ("FLAT_TYPING", "HIERARCHICAL_TYPING"):
            kind.set_typing(typing)
        for c in ("NEGATIVE_CONDITIONS", "DISJUNCTIVE_CONDITIONS", "EXISTENTIAL_CONDITIONS", "UNIVERSAL_CONDITIONS",
                  "EQUALITIES"):
            kind.set_conditions_kind(c)
        for e in ("CONDITIONAL_EFFECTS", "FORALL_EFFECTS"):
            kind.set_effects_kind(e)
        kind.set_quality_metrics("PLAN_LENGTH")
        return kind

    @staticmethod
    def supports(problem_kind: ProblemKind) -> bool:
        return problem_kind <= TeriyakiPlanner.supported_kind()

    def stream(self, problem: up.model.Problem, timeout: float | None = None) -> Iterator[ActionInstance]:
        """The plan's actions as UP action instances, each yielded the moment it is decided."""
        writer, task = self._task(problem)
        deadline = None if timeout is None else time.perf_counter() + timeout
        for action in self._actions(task, deadline):
            yield _instance(writer, action)

    def _solve(self, problem: up.model.AbstractProblem, heuristic=None, timeout: float | None = None,
               output_stream=None) -> PlanGenerationResult:
        t0 = time.perf_counter()
        try:
            writer, task = self._task(problem)
        except TeriyakiError as e:
            return PlanGenerationResult(PlanGenerationResultStatus.UNSUPPORTED_PROBLEM, None, self.name,
                                        log_messages=[_log(str(e))])
        deadline = None if timeout is None else t0 + timeout
        actions = list(self._actions(task, deadline))
        state = task.init
        for a in actions:
            state = task.apply(state, a)
        info = {"planner": self.used, "seconds": f"{time.perf_counter() - t0:.3f}"}
        if not task.is_goal(state):
            status = (PlanGenerationResultStatus.TIMEOUT if deadline and time.perf_counter() > deadline
                      else PlanGenerationResultStatus.UNSOLVABLE_INCOMPLETELY)
            return PlanGenerationResult(status, None, self.name, metrics=info)
        plan = SequentialPlan([_instance(writer, a) for a in actions], problem.environment)
        return PlanGenerationResult(PlanGenerationResultStatus.SOLVED_SATISFICING, plan, self.name, metrics=info)

    # ------------------------------------------------------------------
    def _task(self, problem: up.model.Problem) -> tuple[PDDLWriter, Task]:
        writer = PDDLWriter(problem)
        text = writer.get_domain()
        key = hashlib.sha256(text.encode()).hexdigest()
        if key not in self._domains:  # parsed once: problems of one domain share their groundings
            self._domains[key] = load_domain_text(text, f"{problem.name} (domain)")
        domain = self._domains[key]
        return writer, Task(domain, load_problem_text(writer.get_problem(), domain, f"{problem.name} (problem)"))

    def _actions(self, task: Task, deadline: float | None) -> Iterator[GroundAction]:
        if id(task.domain) not in self._planners:  # loaded once per domain
            self._planners[id(task.domain)] = (self._learned(task.domain), self.used)
        planner, self.used = self._planners[id(task.domain)]
        if planner is None:
            self.used = "ff"
            limit = None if deadline is None else max(0.0, deadline - time.perf_counter())
            yield from PLANNERS["ff"](task, time_limit=limit).plan or []
            return
        stream = planner.plan(task)
        for action in stream:
            yield action
            if deadline is not None and time.perf_counter() > deadline:
                stream.cancel()
                return

    def _learned(self, domain: DomainModel):
        """The model given, or the shipped one of the built-in domain this domain matches; None: search."""
        if self.model:
            self.used = f"model {self.model}"
            return load_planner("user", domain, self.model, fallback=self.fallback, mask=self.mask)
        for name in BUILTIN_DOMAINS:
            builtin = resolve_domain(name)
            # by structure, not name: PDDLWriter names the domain after the problem (`<problem>-domain`)
            if set(builtin.actions) == set(domain.actions) and builtin.predicates == domain.predicates:
                try:
                    planner = load_planner(name, domain, None, fallback=self.fallback, mask=self.mask)
                except TeriyakiError:
                    return None
                self.used = f"shipped model {name}"
                return planner
        return None


def _instance(writer: PDDLWriter, action: GroundAction) -> ActionInstance:
    return ActionInstance(writer.get_item_named(action.name), tuple(writer.get_item_named(o) for o in action.args))


def _log(message: str):
    from unified_planning.engines import LogLevel, LogMessage  # noqa: PLC0415

    return LogMessage(LogLevel.ERROR, message)
