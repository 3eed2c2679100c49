"""Plan validation on the shared simulator, saying *why* a plan fails (like VAL, in milliseconds)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING

from .plan import Step
from .task import GroundAction, State, Task

if TYPE_CHECKING:
    from .lazy import LazyTask


@dataclass
class Failure:
    """Why a plan is invalid: the step and plan-file line, the kind of failure and a one-line message."""

    step: int | None  # 1-based index of the failing step; None for the final goal check
    line: int | None  # line in the plan file
    kind: str  # unknown-action | arity | unknown-object | type | precondition | goal
    message: str
    unsatisfied: list[str] = field(default_factory=list)

    def __str__(self) -> str:
        where = f"step {self.step}" + (f" (line {self.line})" if self.line else "") if self.step else "end of plan"
        return f"{where}: {self.message}"


@dataclass
class ValidationResult:
    """The validator's verdict: valid or not, how many steps applied, and the first failure."""

    valid: bool
    steps: int  # number of steps that were applied
    failure: Failure | None = None
    final_state: State | None = None
    cost: float = 0  # of the steps applied: their action costs under a metric, else their number (as VAL's value)

    def to_dict(self) -> dict:
        """The verdict as JSON-ready data (the CLI's `--json`, the server's /v1/validate)."""
        return {"valid": self.valid, "steps": self.steps, "cost": self.cost,
                "failure": asdict(self.failure) if self.failure else None}


def validate(task: Task | LazyTask, plan: Sequence[Step]) -> ValidationResult:
    """Replay `plan` on the shared simulator from the initial state: every step must name a known action with well-
    typed objects whose precondition holds, and the goal must hold at the end. A `LazyTask` instantiates only the
    actions the plan names (what `teriyaki validate` uses); a `Task` has them all grounded already."""
    state = task.init
    cost: float = 0
    for i, step in enumerate(plan, start=1):
        action, problem = _step_action(task, state, step)
        if problem is not None:
            kind, message, unsat = problem
            return ValidationResult(False, i - 1, Failure(i, step.line or None, kind, message, unsat), state, cost)
        state = task.apply(state, action)
        cost += action.cost
    if not task.is_goal(state):
        unsat = task.goal_unsatisfied(state)
        return ValidationResult(False, len(plan), Failure(None, None, "goal", "goal not satisfied: " + " ".join(unsat),
                                                          unsat), state, cost)
    return ValidationResult(True, len(plan), None, state, cost)


def _step_action(task: Task | LazyTask, state: int,
                 step: Step) -> tuple[GroundAction | None, tuple[str, str, list[str]] | None]:
    """The action of `step` if it can be applied in `state`, else why not (kind, message, unsatisfied literals)."""
    schema = task.domain.actions.get(step.name)
    if schema is None:
        return None, ("unknown-action", f"unknown action '{step.name}' in {step}", [])
    if len(step.args) != len(schema.parameters):
        n = len(schema.parameters)
        return None, ("arity", f"action '{step.name}' takes {n} arguments, got {len(step.args)} in {step}", [])
    for arg, (var, typ) in zip(step.args, schema.parameters):
        if arg not in task.objects:
            return None, ("unknown-object", f"unknown object '{arg}' in {step}", [])
        if arg not in task.grounder.typed_sets.get(typ, ()):
            return None, ("type", f"object '{arg}' is not of type '{typ}' (parameter {var}) in {step}", [])
    action = task.find_action(step.name, step.args)
    if action is None or not task.is_applicable(state, action):
        binding = dict(zip((v for v, _ in schema.parameters), step.args))
        unsat = task.unsatisfied(schema.precondition, binding, state)
        return None, ("precondition", f"precondition of {step} not satisfied: {' '.join(unsat)}", unsat)
    return action, None
