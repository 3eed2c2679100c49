"""`teriyaki plan-task DK DOMAIN TASK PLAN`: the IPC 2023 learning track's planner entry point.

Loads the domain knowledge written by `teriyaki learn`, plans TASK with the relational planner
(greedy policy, then value-guided search, then the gbfs fallback) within `--time-limit` seconds, and
writes `PLAN.1` in IPC format only if the validator accepts the plan: a competition zeroes a whole
domain for one invalid plan, so an unvalidated plan is never written.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from ..model.relational import RelationalPlanner, load_relational
from ..pddl import Task, load_domain, load_problem
from ..pddl.plan import Step, write_plan
from ..pddl.validate import validate


@dataclass
class TaskResult:
    solved: bool
    plan_file: Path | None
    steps: int | None
    seconds: float
    first_action_s: float | None
    greedy: bool  # the policy alone, no search, no fallback
    stop_reason: str
    error: str | None = None


def plan_task(dk: str | Path, domain_file: str | Path, task_file: str | Path, plan_file: str | Path,
              time_limit: float = 1800.0, fallback: str | None = "gbfs") -> TaskResult:
    t0 = time.perf_counter()
    deadline = t0 + time_limit
    net, _ = load_relational(dk)
    domain = load_domain(domain_file)
    net.vocab.check_domain(domain, str(dk))
    task = Task(domain, load_problem(task_file, domain))
    remaining = max(0.1, deadline - time.perf_counter())
    planner = RelationalPlanner(net, fallback=fallback, search_expansions=10**9, search_time_limit=remaining / 2,
                                fallback_time_limit=remaining, deadline=deadline)
    stream = planner.plan(task)
    plan = list(stream)
    s = stream.summary
    seconds = time.perf_counter() - t0
    verdict = validate(task, [Step(a.name, a.args) for a in plan])
    if not (s.reached_goal and verdict.valid):
        return TaskResult(False, None, None, seconds, s.first_action_s, False, s.stop_reason,
                          s.error or (str(verdict.failure) if not verdict.valid else "goal not reached"))
    out = Path(f"{plan_file}.1")
    write_plan(out, plan)
    return TaskResult(True, out, len(plan), seconds, s.first_action_s, s.greedy, s.stop_reason)
