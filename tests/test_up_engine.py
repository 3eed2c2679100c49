"""The unified-planning engine on problems read with unified-planning's own PDDLReader."""

from __future__ import annotations

from pathlib import Path

import pytest

up = pytest.importorskip("unified_planning")

from conftest import PROBLEMS  # noqa: E402
from unified_planning.engines import PlanGenerationResultStatus  # noqa: E402
from unified_planning.io import PDDLReader  # noqa: E402
from unified_planning.shortcuts import OneshotPlanner, PlanValidator, get_environment  # noqa: E402

from teriyaki.domains import domain_text, resolve_domain  # noqa: E402
from teriyaki.domains.blocksworld import generate  # noqa: E402
from teriyaki.integrations.up_engine import TeriyakiPlanner, register  # noqa: E402
from teriyaki.pddl import Task  # noqa: E402
from teriyaki.pddl.plan import parse_plan  # noqa: E402
from teriyaki.pddl.validate import validate  # noqa: E402

get_environment().credits_stream = None
register()


def up_plan_text(plan) -> str:
    return "\n".join(f"({a.action.name} {' '.join(str(p) for p in a.actual_parameters)})" for a in plan.actions)


@pytest.mark.parametrize("name", ["joint_bar_macro", "joint_bar_no_macro"])
def test_oneshot_planner_on_pddlreader_problems(tmp_path: Path, name: str) -> None:
    (tmp_path / "domain.pddl").write_text(domain_text(name))
    files = sorted(PROBLEMS.glob("*.pddl"))[:5]
    with OneshotPlanner(name="teriyaki") as planner:
        for f in files:
            problem = PDDLReader().parse_problem(str(tmp_path / "domain.pddl"), str(f))
            result = planner.solve(problem)
            assert result.status == PlanGenerationResultStatus.SOLVED_SATISFICING
            assert result.metrics["planner"] == f"shipped model {name}"  # the learned planner, not the search
            # checked by our validator (UP's own takes minutes per MACRO plan)
            task = Task.from_files(resolve_domain(name), f)
            assert validate(task, parse_plan(up_plan_text(result.plan))).valid


def test_blocksworld_plan_passes_unified_plannings_validator(tmp_path: Path) -> None:
    (tmp_path / "domain.pddl").write_text(domain_text("blocksworld"))
    (tmp_path / "p.pddl").write_text(generate(1, 3, min_blocks=5, max_blocks=5)[0])
    problem = PDDLReader().parse_problem(str(tmp_path / "domain.pddl"), str(tmp_path / "p.pddl"))
    with OneshotPlanner(name="teriyaki") as planner:
        result = planner.solve(problem)
    assert result.status == PlanGenerationResultStatus.SOLVED_SATISFICING
    with PlanValidator(problem_kind=problem.kind) as validator:
        assert validator.validate(problem, result.plan).status.name == "VALID"


def test_stream_and_a_domain_without_a_model(tmp_path: Path) -> None:
    """A user domain (an action renamed, so no shipped model matches): the engine plans by ff search."""
    (tmp_path / "domain.pddl").write_text(domain_text("blocksworld").replace("pick-up", "lift"))
    (tmp_path / "p.pddl").write_text(generate(1, 4, min_blocks=6, max_blocks=6)[0])
    problem = PDDLReader().parse_problem(str(tmp_path / "domain.pddl"), str(tmp_path / "p.pddl"))
    engine = TeriyakiPlanner()
    streamed = list(engine.stream(problem))
    assert engine.used == "ff" and streamed
    result = engine.solve(problem)
    assert [str(a) for a in result.plan.actions] == [str(a) for a in streamed]
    with PlanValidator(problem_kind=problem.kind) as validator:
        assert validator.validate(problem, result.plan).status.name == "VALID"
