"""Symbolic planners on the shared simulator: optimality, validity, adapters, the solve CLI."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from conftest import PROBLEMS, probe_plans, problem_for

from teriyaki.domains import resolve_domain
from teriyaki.pddl import Task
from teriyaki.pddl.plan import Step, parse_plan, read_plan
from teriyaki.pddl.validate import validate
from teriyaki.planners import PLANNERS, PlannerTimeout, bfs, gbfs
from teriyaki.planners.external import fast_downward_driver, run_command

SAMPLE = 25


def sample_tasks(kind: str) -> list[Task]:
    domain = resolve_domain(f"joint_bar_{kind}")
    return [Task.from_files(domain, f) for f in sorted(PROBLEMS.glob("*.pddl"))[:SAMPLE]]


def as_steps(plan) -> list[Step]:
    return [Step(a.name, a.args) for a in plan]


@pytest.mark.parametrize("kind", ["macro", "no_macro"])
def test_bfs_is_optimal_and_valid(reference, kind: str) -> None:
    for task in sample_tasks(kind):
        plan = bfs(task).plan
        assert validate(task, as_steps(plan)).valid
        # never longer than Probe's plan; and no plan one step shorter exists (checked by a depth-limited
        # exhaustive search from every prefix would be costly: compare with the exact optimum instead)
        probe = Path(str(problem_for(Path(task.problem.file))).replace("problems", f"probe_{kind}")).with_suffix(
            ".plan")
        if probe.exists():
            assert len(plan) <= len(read_plan(probe))


def test_bfs_matches_an_independent_optimum(reference) -> None:
    """Plain textbook BFS with parent pointers (no layers, no cache) finds the same lengths."""
    for task in sample_tasks("macro")[:10]:
        start, frontier, depth, seen = task.init, [task.init], {task.init: 0}, {task.init}
        best = 0 if task.is_goal(start) else None
        while frontier and best is None:
            nxt = []
            for s in frontier:
                for _, t in task.successors(s):
                    if t not in seen:
                        seen.add(t)
                        depth[t] = depth[s] + 1
                        if task.is_goal(t):
                            best = depth[t]
                        nxt.append(t)
            frontier = nxt
        assert len(bfs(task).plan) == best


def test_bfs_plans_from_any_state_and_is_canonical(reference) -> None:
    task = sample_tasks("macro")[3]
    plan = bfs(task).plan
    mid = task.apply(task.apply(task.init, plan[0]), plan[1])
    assert bfs(task, state=mid).plan == plan[2:]  # the canonical optimal plan is a policy: suffixes agree


@pytest.mark.parametrize("kind", ["macro", "no_macro"])
def test_gbfs_valid_and_shorter_than_probe_on_average(reference, kind: str) -> None:
    ours, probe = [], []
    for task in sample_tasks(kind):
        plan = gbfs(task).plan
        assert validate(task, as_steps(plan)).valid
        f = Path(task.problem.file)
        p = f.parent.parent / f"probe_{kind}" / (f.stem + ".plan")
        if p.exists():
            ours.append(len(plan))
            probe.append(len(read_plan(p)))
    assert sum(ours) < sum(probe)


def test_goal_already_true_gives_empty_plan(reference) -> None:
    task = sample_tasks("macro")[0]
    for name in ("bfs", "gbfs"):
        end = task.init
        for a in PLANNERS[name](task).plan:
            end = task.apply(end, a)
        assert task.is_goal(end)
        assert PLANNERS[name](task, state=end).plan == []


def test_time_limit_raises(reference) -> None:
    task = sample_tasks("macro")[0]
    task.successor_cache_clear()
    with pytest.raises(PlannerTimeout):
        bfs(task, time_limit=1e-9)


def test_external_command_plan_is_validated(reference, tmp_path: Path) -> None:
    plan_file = probe_plans("macro")[0]
    task = Task.from_files(resolve_domain("joint_bar_macro"), problem_for(plan_file))
    result = run_command(task, f"cp {plan_file} {{plan}}")
    assert [str(a) for a in result.plan] == [str(s) for s in read_plan(plan_file)]
    from teriyaki.planners import NoPlan

    with pytest.raises(NoPlan, match="invalid plan"):
        run_command(task, "echo '(release-links link1 link2 joint1 gleft gright)'")
    with pytest.raises(NoPlan, match="no plan"):
        run_command(task, "true {plan}")


def test_solve_cli_stdout_is_only_the_plan(reference) -> None:
    problem = problem_for(probe_plans("macro")[0])
    r = subprocess.run([sys.executable, "-m", "teriyaki.cli", "solve", "joint_bar_macro", str(problem)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0
    task = Task.from_files(resolve_domain("joint_bar_macro"), problem)
    assert validate(task, parse_plan(r.stdout)).valid
    assert "bfs:" in r.stderr
    r = subprocess.run([sys.executable, "-m", "teriyaki.cli", "solve", "joint_bar_macro", str(problem), "--timeout",
                        "0.000001"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and r.stdout == "" and "no plan" in r.stderr


@pytest.mark.skipif(fast_downward_driver() is None, reason="up-fast-downward not installed")
def test_fast_downward_no_macro_and_macro_timeout(reference) -> None:
    task = sample_tasks("no_macro")[0]
    plan = PLANNERS["fd"](task, time_limit=120).plan
    assert validate(task, as_steps(plan)).valid
    with pytest.raises(PlannerTimeout):
        PLANNERS["fd"](sample_tasks("macro")[0], time_limit=5)
