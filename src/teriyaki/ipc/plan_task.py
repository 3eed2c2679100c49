"""`teriyaki plan-task DK DOMAIN TASK PLAN`: the IPC 2023 learning track's planner entry point.

Loads the domain knowledge written by `teriyaki learn`, plans TASK with the relational planner
(greedy policy, then value-guided search, then the gbfs fallback; if all that fails, the search and
the fallback again from the initial state) within `--time-limit` seconds, and
writes `PLAN.1` in IPC format only if the validator accepts the plan: a competition zeroes a whole
domain for one invalid plan, so an unvalidated plan is never written.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from ..model.relational import RelationalPlanner, load_relational
from ..model.relational.planner import RelationalSummary
from ..pddl import GroundAction, Task, TeriyakiError, load_domain, load_problem
from ..pddl.plan import Step, write_plan
from ..pddl.validate import validate
from ..planners import PLANNERS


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
    stop_reason, error = s.stop_reason, s.error
    if not s.reached_goal and time.perf_counter() < deadline:
        # The greedy prefix may have walked into a dead end (spanner: a spanner left behind; childsnack: the
        # wrong bread), where no search from its end can succeed. A plan file need not stream, so search
        # again from the initial state.
        plan, error = _from_start(planner, task, deadline, fallback)
        stop_reason = "restarted from the initial state"
    seconds = time.perf_counter() - t0
    verdict = validate(task, [Step(a.name, a.args) for a in plan])
    if not verdict.valid:
        return TaskResult(False, None, None, seconds, s.first_action_s, False, stop_reason,
                          error or str(verdict.failure))
    out = Path(f"{plan_file}.1")
    write_plan(out, plan)
    return TaskResult(True, out, len(plan), seconds, s.first_action_s, s.greedy, stop_reason)


def _from_start(planner: RelationalPlanner, task: Task, deadline: float,
                fallback: str | None) -> tuple[list[GroundAction], str | None]:
    """Value-guided search from the initial state for half the time left, then the fallback planner."""
    planner.search_time_limit = max(0.1, (deadline - time.perf_counter()) / 2)
    found = planner.value_search(task, planner.graphs(task), task.init, RelationalSummary())
    if found is not None or fallback is None:
        return found or [], None if found is not None else "value search from the start failed"
    try:
        result = PLANNERS[fallback](task, time_limit=max(0.1, deadline - time.perf_counter()))
    except TeriyakiError as e:
        return [], str(e)
    return result.plan or [], None if result.plan else "the fallback found no plan from the start"
