"""Adapters for planners outside teriyaki. Their plans are parsed and validated on our simulator:
an external planner's word that it "succeeded" is never trusted (LAPKT's SIW can print SUCCESS
with an empty plan file)."""

from __future__ import annotations

import importlib.util
import os
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..pddl import Task, TeriyakiError
from ..pddl.lifted import TRUE
from ..pddl.plan import parse_plan, step_lines
from ..pddl.validate import validate
from .base import NoPlan, PlannerTimeout, SearchResult


def _run(cmd: list[str] | str, cwd: Path, timeout: float | None, shell: bool = False) -> subprocess.CompletedProcess:
    """subprocess.run that, on timeout, kills the whole process group (planners fork translators)."""
    with subprocess.Popen(cmd, cwd=cwd, shell=shell, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          start_new_session=True, env={**os.environ, "PYTHONHASHSEED": "0"}) as proc:
        try:
            out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            raise
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def _files(task: Task, workdir: Path) -> tuple[Path, Path]:
    domain, problem = workdir / "domain.pddl", workdir / "problem.pddl"
    domain.write_text(task.domain.text)
    problem.write_text(task.problem.text)
    return domain, problem


def _plan_from_text(task: Task, text: str, source: str) -> SearchResult:
    steps = parse_plan(text, source)
    result = validate(task, steps)
    if not result.valid:
        raise NoPlan(f"{source}: external planner returned an invalid plan: {result.failure}")
    return SearchResult([task.find_action(s.name, s.args) for s in steps])


def run_command(task: Task, template: str, time_limit: float | None = None) -> SearchResult:
    """Run a user's planner. `template` uses {domain}, {problem} and optionally {plan}; without {plan}
    the plan is read from the command's stdout. Example: `probe -d {domain} -i {problem} -o {plan}`."""
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="teriyaki-ext-") as tmp:
        work = Path(tmp)
        domain, problem = _files(task, work)
        plan = work / "plan.txt"
        cmd = template.format(domain=shlex.quote(str(domain)), problem=shlex.quote(str(problem)),
                              plan=shlex.quote(str(plan)))
        try:
            proc = _run(cmd, work, time_limit, shell=True)
        except subprocess.TimeoutExpired:
            raise PlannerTimeout(f"external planner timed out after {time_limit} s") from None
        if "{plan}" in template:
            if not plan.exists() or not plan.read_text().strip():
                raise NoPlan(f"external planner wrote no plan (exit {proc.returncode}): {proc.stderr.strip()[-200:]}")
            text = plan.read_text()
        else:
            text = step_lines(proc.stdout)
        result = _plan_from_text(task, text, "external planner output")
    result.seconds = time.perf_counter() - t0
    return result


def fast_downward_driver() -> Path | None:
    """The `fast-downward.py` driver shipped by the `up-fast-downward` wheel, if installed."""
    # find_spec, not import: importing the package needs unified-planning, which we do not
    spec = importlib.util.find_spec("up_fast_downward")
    if spec is None or not spec.submodule_search_locations:
        return None
    root = Path(list(spec.submodule_search_locations)[0])
    found = sorted(root.rglob("fast-downward.py"))
    return found[0] if found else None


def _has_conditional_effects(task: Task) -> bool:
    return any(e.condition != TRUE or e.variables for a in task.domain.actions.values() for e in a.effects)


def fast_downward(task: Task, time_limit: float | None = None, optimal: bool = False) -> SearchResult:
    """Fast Downward: `lama-first` (satisficing), or A* (optimal) with LM-cut, or with `blind()` where the
    domain has conditional effects (LM-cut rejects them). Its translator cannot ground joint_bar MACRO in
    minutes: that ends as a clean timeout."""
    driver = fast_downward_driver()
    if driver is None:
        raise TeriyakiError("Fast Downward is not installed: pip install 'teriyaki[fd]' (up-fast-downward)")
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="teriyaki-fd-") as tmp:
        work = Path(tmp)
        domain, problem = _files(task, work)
        alias = [] if optimal else ["--alias", "lama-first"]
        heuristic = "blind()" if _has_conditional_effects(task) else "lmcut()"
        search = ["--search", f"astar({heuristic})"] if optimal else []
        cmd = [sys.executable, str(driver), *alias, "--plan-file", str(work / "sas_plan"), str(domain), str(problem),
               *search]
        try:
            proc = _run(cmd, work, time_limit)
        except subprocess.TimeoutExpired:
            hint = (" (its translator grounds forall/when effects without static pruning)"
                    if _has_conditional_effects(task) else "")
            raise PlannerTimeout(f"Fast Downward timed out after {time_limit} s{hint}") from None
        plan_file = work / "sas_plan"
        if not plan_file.exists():
            tail = (proc.stdout + proc.stderr).strip().splitlines()[-3:]
            raise NoPlan(f"Fast Downward found no plan (exit {proc.returncode}): {' | '.join(tail)}")
        result = _plan_from_text(task, plan_file.read_text(), "Fast Downward plan")
    result.seconds = time.perf_counter() - t0
    return result
