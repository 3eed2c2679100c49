"""The worker side of `dataset build`: solve one problem, validate its plan, render both JSONL formats.

Workers only compute: they receive the problem's text and return the plan's text in the record, and
the driver alone writes files. So a worker may run in a forked process, in a Ray worker on another
machine without a shared file system, or be killed at any moment without leaving a half-written file.
"""

from __future__ import annotations

import hashlib
import time

from ..pddl import Task, load_domain_text, load_problem_text
from ..pddl.grounding import conjuncts
from ..pddl.plan import Step, format_plan
from ..pddl.validate import validate
from .formats import chat_record, paper_completion, paper_prompt, paper_tag

# (domain name, domain text, planner, timeout, excluded keys): everything a worker needs to start
WorkerArgs = tuple[str, str, str, "float | None", "set[str]"]
_W: dict = {}


def init_worker(name: str, domain_text: str, planner: str, timeout: float | None, excluded: set[str]) -> None:
    from ..planners import PLANNERS  # noqa: PLC0415 (workers import planners lazily)

    _W.clear()
    _W.update(name=name, domain=load_domain_text(domain_text, "domain.pddl"), solve=PLANNERS[planner],
              timeout=timeout, excluded=excluded, key=(name, domain_text, planner, timeout))


def ensure_worker(args: WorkerArgs) -> None:
    """Initialise this process once per build (Ray tasks have no pool initializer)."""
    if _W.get("key") != args[:4]:
        init_worker(*args)


def problem_key(task: Task) -> str:
    """Identity of a problem: its objects, initial facts and goal, whatever the file's layout."""
    parts = [" ".join(sorted(task.problem.objects)), "\n".join(sorted(str(a) for a in task.problem.init)),
             "\n".join(sorted(str(c) for c in conjuncts(task.problem.goal)))]
    return hashlib.sha1("\x00".join(parts).encode()).hexdigest()


def solve_one(item: tuple[str, str]) -> dict:
    """Solve problem `item = (id, PDDL text)`; a solved record carries the plan's text under "plan"."""
    from ..planners import NoPlan, PlannerTimeout  # noqa: PLC0415

    pid, text = item
    task = Task(_W["domain"], load_problem_text(text, _W["domain"], f"problems/{pid}.pddl"))
    key = problem_key(task)
    record = {"id": pid, "key": key}
    if key in _W["excluded"]:
        return {**record, "status": "excluded"}
    t0 = time.perf_counter()
    try:
        result = _W["solve"](task, time_limit=_W["timeout"])
    except PlannerTimeout:
        return {**record, "status": "timeout", "seconds": time.perf_counter() - t0}
    except NoPlan:
        result = None
    seconds = time.perf_counter() - t0
    if result is None or result.plan is None:
        return {**record, "status": "unsolved", "seconds": seconds}
    steps = [Step(a.name, a.args) for a in result.plan]
    check = validate(task, steps)
    if not check.valid:  # never expected from our planners; kept out of the data if it happens
        return {**record, "status": "invalid", "seconds": seconds, "reason": str(check.failure)}
    return {**record, "status": "solved", "seconds": seconds, "length": len(steps), "plan": format_plan(steps),
            **formats(task, steps, _W["name"])}


def formats(task: Task, steps: list[Step], domain_name: str) -> dict:
    """Both JSONL renderings, made where the task is already parsed (the journal keeps them)."""
    return {"paper": {"prompt": paper_prompt(task, paper_tag(task)), "completion": paper_completion(steps)},
            "chat": chat_record(task, steps, domain_name)}
