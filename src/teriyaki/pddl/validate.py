"""Plan validation on the shared simulator, saying *why* a plan fails (like VAL, in milliseconds)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

from .plan import Step
from .task import State, Task


@dataclass
class Failure:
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
    valid: bool
    steps: int  # number of steps that were applied
    failure: Failure | None = None
    final_state: State | None = None

    def to_dict(self) -> dict:
        return {"valid": self.valid, "steps": self.steps,
                "failure": asdict(self.failure) if self.failure else None}


def validate(task: Task, plan: Sequence[Step]) -> ValidationResult:
    state = task.init
    schemas = task.domain.actions
    for i, step in enumerate(plan, start=1):
        schema = schemas.get(step.name)

        def fail(kind: str, message: str, unsat: list[str] | None = None, i: int = i, step: Step = step):
            return ValidationResult(False, i - 1, Failure(i, step.line or None, kind, message, unsat or []), state)

        if schema is None:
            return fail("unknown-action", f"unknown action '{step.name}' in {step}")
        if len(step.args) != len(schema.parameters):
            return fail("arity", f"action '{step.name}' takes {len(schema.parameters)} arguments, "
                                 f"got {len(step.args)} in {step}")
        for arg, (var, typ) in zip(step.args, schema.parameters):
            if arg not in task.objects:
                return fail("unknown-object", f"unknown object '{arg}' in {step}")
            if arg not in task.grounder.typed_sets.get(typ, ()):
                return fail("type", f"object '{arg}' is not of type '{typ}' (parameter {var}) in {step}")
        action = task.find_action(step.name, step.args)
        if action is None or not task.is_applicable(state, action):
            unsat = task.unsatisfied(schema.precondition, dict(zip((v for v, _ in schema.parameters), step.args)),
                                     state)
            return fail("precondition", f"precondition of {step} not satisfied: {' '.join(unsat)}", unsat)
        state = task.apply(state, action)
    if not task.is_goal(state):
        unsat = task.goal_unsatisfied(state)
        return ValidationResult(False, len(plan), Failure(None, None, "goal", "goal not satisfied: " + " ".join(unsat),
                                                          unsat), state)
    return ValidationResult(True, len(plan), None, state)
