"""The models shipped inside the package load without any training data and plan validly."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from conftest import PROBLEMS

from teriyaki.domains import resolve_domain
from teriyaki.model.shipped import load_planner, shipped_model
from teriyaki.pddl import Task
from teriyaki.pddl.plan import Step, parse_plan
from teriyaki.pddl.validate import validate


@pytest.mark.parametrize("name", ["joint_bar_macro", "joint_bar_no_macro"])
def test_shipped_model_plans(reference, name: str) -> None:
    path = shipped_model(name)
    assert path is not None, f"no shipped model for {name}"
    assert sum(f.stat().st_size for f in path.iterdir()) <= 20 * 2**20
    domain = resolve_domain(name)
    reached_by_model = 0
    for f in sorted(PROBLEMS.glob("*.pddl"))[:10]:
        task = Task.from_files(domain, f)
        stream = load_planner(name, domain).plan(task)
        plan = list(stream)
        assert validate(task, [Step(a.name, a.args) for a in plan]).valid  # masked + fallback: always
        reached_by_model += stream.summary.fallback_actions == 0
    assert reached_by_model >= 8  # the model itself, not the fallback, does the planning


def test_plan_cli_streams_ipc_lines_then_json(reference) -> None:
    problem = sorted(PROBLEMS.glob("*.pddl"))[0]
    r = subprocess.run([sys.executable, "-m", "teriyaki.cli", "plan", "joint_bar_macro", str(problem), "--json"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    summary = json.loads(lines[-1])
    plan = parse_plan("\n".join(lines[:-1]))
    assert summary["reached_goal"] and summary["steps"] == len(plan)
    assert lines[0].startswith("0.00100: (")
    task = Task.from_files(resolve_domain("joint_bar_macro"), problem)
    assert validate(task, plan).valid


def test_shipped_blocksworld_model_plans_any_number_of_blocks() -> None:
    from teriyaki.domains import blocksworld
    from teriyaki.model.relational import RelationalPlanner
    from teriyaki.model.shipped import shipped_relational
    from teriyaki.pddl import load_problem_text

    path = shipped_relational("blocksworld")
    assert path is not None and sum(f.stat().st_size for f in path.iterdir()) <= 20 * 2**20
    domain = resolve_domain("blocksworld")
    planner = load_planner("blocksworld", domain)
    assert isinstance(planner, RelationalPlanner)
    greedy = 0
    for text in blocksworld.generate(3, 77, min_blocks=25, max_blocks=25):
        task = Task(domain, load_problem_text(text, domain))
        stream = planner.plan(task)
        plan = list(stream)
        assert validate(task, [Step(a.name, a.args) for a in plan]).valid
        greedy += stream.summary.greedy
    assert greedy >= 2  # the policy itself, not the search or the fallback, does the planning


@pytest.mark.parametrize("domain_name,links", [("joint_bar_macro", 6), ("joint_bar_no_macro", 5)])
def test_joint_bar_builtin_routes_other_sizes_to_the_relational_model(reference, tmp_path, domain_name: str,
                                                                      links: int) -> None:
    from teriyaki.domains import joint_bar
    from teriyaki.model.relational import RelationalPlanner
    from teriyaki.model.shipped import RoutingPlanner

    domain = resolve_domain(domain_name)
    planner = load_planner(domain_name, domain)
    assert isinstance(planner, RoutingPlanner)
    four = Task.from_files(domain, sorted(PROBLEMS.glob("*.pddl"))[0])
    assert planner.choose(four) is planner.sequence  # the paper's size: the sequence model, as before
    problem = tmp_path / f"{links}_links.pddl"
    problem.write_text(joint_bar.generate_texts(1, 3, links=links)[0])
    bigger = Task.from_files(domain, problem)
    assert isinstance(planner.choose(bigger), RelationalPlanner)
    r = subprocess.run([sys.executable, "-m", "teriyaki.cli", "plan", domain_name, str(problem), "--json"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    summary = json.loads(lines[-1])
    assert summary["reached_goal"] and validate(bigger, parse_plan("\n".join(lines[:-1]))).valid
    assert summary["fallback_actions"] == 0  # the relational model planned it, not the symbolic fallback
