"""The walk generator on examples a new user writes first (issue 43): a goal of negative literals, a goal of mixed
polarity, an example too small for the tasks asked (grown by adding objects, and said in one line), a goal mostly
true at the start. Every task solvable by the teacher, our validator and VAL agreeing, reproducible by seed."""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
from pathlib import Path

import pytest
from test_pddl_features import val
from test_walk_generator import GRIPPER

from teriyaki.byo.difficulty import calibrate, teacher_cost
from teriyaki.domains.walks import WalkGenerator, WalkSettings, generate_growing
from teriyaki.pddl import Task, load_domain_text, load_problem_text
from teriyaki.pddl.grounding import conjuncts
from teriyaki.pddl.lifted import Not
from teriyaki.pddl.plan import format_plan
from teriyaki.pddl.validate import validate
from teriyaki.planners import PLANNERS

LIGHTS = """(define (domain lights) (:requirements :strips :typing :negative-preconditions) (:types light)
 (:predicates (on ?l - light) (lit ?l - light))
 (:action switch-on :parameters (?l - light) :precondition (not (on ?l)) :effect (and (on ?l) (lit ?l)))
 (:action switch-off :parameters (?l - light) :precondition (on ?l) :effect (not (on ?l))))"""
ALL_OFF = """(define (problem off) (:domain lights) (:objects l1 l2 - light)
 (:init (on l1) (on l2)) (:goal (and (not (on l1)) (not (on l2)))))"""
MIXED = """(define (problem mixed) (:domain lights) (:objects l1 l2 l3 - light)
 (:init (on l1)) (:goal (and (not (on l1)) (on l2) (lit l3))))"""
# four balls, three of them where the goal wants them from the start
MOSTLY_TRUE = """(define (problem g4) (:domain gripper-strips) (:objects rooma roomb b1 b2 b3 b4 left right)
 (:init (room rooma) (room roomb) (ball b1) (ball b2) (ball b3) (ball b4) (at-robby rooma) (free left) (free right)
  (gripper left) (gripper right) (at b1 rooma) (at b2 roomb) (at b3 roomb) (at b4 roomb))
 (:goal (and (at b1 roomb) (at b2 roomb) (at b3 roomb) (at b4 roomb))))"""


def _files(tmp: Path, domain: str, example: str) -> tuple[Path, Path]:
    d, e = tmp / "domain.pddl", tmp / "example.pddl"
    d.write_text(domain)
    e.write_text(example)
    return d, e


def _solvable(tmp: Path, domain: str, texts: list[str], val_checks: int = 5) -> list[Task]:
    model = load_domain_text(domain)
    tasks = []
    for i, text in enumerate(texts):
        task = Task(model, load_problem_text(text, model))
        assert not task.is_goal(task.init), "a generated goal that already holds teaches nothing"
        plan = PLANNERS["bfs"](task, time_limit=30).plan
        assert plan is not None and validate(task, plan).valid
        if i < val_checks:
            verdict = val(tmp, domain, text, format_plan(plan))
            assert verdict is None or verdict[0] is True
        tasks.append(task)
    return tasks


def test_a_goal_of_negative_literals_gives_negative_goals_and_a_tiny_example_is_grown(tmp_path: Path) -> None:
    d, e = _files(tmp_path, LIGHTS, ALL_OFF)
    said: list[str] = []
    texts = generate_growing(d, e, WalkSettings(), 30, seed=4, say=said.append)
    assert len(texts) == 30 and len(set(texts)) == 30
    # two lights hold 7 distinct tasks (of 4 states): the rest come from the example with more lights, said once
    assert len(said) == 1 and "adding objects" in said[0] and "example.pddl" in said[0]
    tasks = _solvable(tmp_path, LIGHTS, texts)
    for task in tasks:
        goal = conjuncts(task.problem.goal)
        assert goal and all(isinstance(g, Not) for g in goal)  # the example's polarity: lights to switch off
    assert max(len(t.problem.objects) for t in tasks) > 2
    assert generate_growing(d, e, WalkSettings(), 30, seed=4, say=lambda _: None) == texts  # reproducible
    assert generate_growing(d, e, WalkSettings(), 30, seed=5, say=lambda _: None) != texts


def test_a_mixed_goal_keeps_both_polarities(tmp_path: Path) -> None:
    d, e = _files(tmp_path, LIGHTS, MIXED)
    texts = WalkGenerator(d, e).generate_some(20, seed=0)
    tasks = _solvable(tmp_path, LIGHTS, texts)
    kinds = [{isinstance(g, Not) for g in conjuncts(t.problem.goal)} for t in tasks]
    assert any(k == {True, False} for k in kinds)  # goals with negated and positive literals together


def test_a_space_too_small_even_grown_gives_what_exists_and_says_so(tmp_path: Path,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    from teriyaki.domains import walks

    monkeypatch.setattr(walks, "GROWTH_ROUNDS", 1)  # one light, then two: a few dozen tasks at most
    one = ALL_OFF.replace(" (not (on l2))", "").replace(" l1 l2 - light", " l1 - light").replace(" (on l2)", "")
    d, e = _files(tmp_path, LIGHTS, one)
    said: list[str] = []
    texts = generate_growing(d, e, WalkSettings(), 200, seed=0, say=said.append)
    assert 0 < len(texts) < 200 and len(set(texts)) == len(texts)
    assert len(said) == 2 and "adding objects" in said[0] and "going on with those" in said[1]
    _solvable(tmp_path, LIGHTS, texts, val_checks=2)


def test_a_mostly_true_goal_gives_tasks_at_least_as_hard_as_the_example(tmp_path: Path) -> None:
    d, e = _files(tmp_path, GRIPPER, MOSTLY_TRUE)
    model = load_domain_text(GRIPPER)
    example = Task(model, load_problem_text(MOSTLY_TRUE, model))
    target = teacher_cost(example, 5.0)
    assert target == 3  # pick b1, move, drop
    settings, record = calibrate(d, e, WalkSettings(), seed=0, seconds=5.0)
    assert record["example_cost"] == target and record["rounds"]
    texts = WalkGenerator(d, e, settings).generate(20, seed=0)
    tasks = _solvable(tmp_path, GRIPPER, texts)
    costs = [teacher_cost(t, 5.0) for t in tasks]
    assert statistics.median(costs) >= target
    assert all(1 <= len(conjuncts(t.problem.goal)) <= 4 for t in tasks)  # the example's goal size at most


def test_pipeline_on_a_negative_goal_reports_the_generated_distribution(tmp_path: Path) -> None:
    d, e = _files(tmp_path, LIGHTS, ALL_OFF)
    r = subprocess.run([sys.executable, "-m", "teriyaki.cli", "pipeline", str(d), str(e), "--out", str(tmp_path / "o"),
                        "--tasks", "30", "--held-out", "4", "--time-budget", "60", "--epochs", "4", "--hidden", "16",
                        "--iterations", "2", "--eval-time", "5", "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    dist = summary["distribution"]
    assert dist["examples"][str(e)] == {"cost": 2.0, "objects": 2}
    assert dist["train_teacher_cost"]["n"] == summary["learn"]["trained_tasks"] > 0
    assert dist["objects"]["max"] > 2  # grown beyond the example
    assert dist["calibration"][0]["rounds"] and isinstance(dist["notes"], list)
    assert "teacher cost 2.0, 2 objects; generated tasks: teacher cost median" in r.stderr
    assert summary["example"]["solved"] == 1


def test_tasks_with_the_examples_own_goal_start_elsewhere_and_are_never_held_out(tmp_path: Path) -> None:
    d, e = _files(tmp_path, GRIPPER, MOSTLY_TRUE)
    gen = WalkGenerator(d, e, WalkSettings(goal_steps=(3, 20)))
    texts = gen.example_goal(12, seed=1)
    assert len(texts) == 12 and len(set(texts)) == 12 and gen.example_goal(12, seed=1) == texts
    model = load_domain_text(GRIPPER)
    example = Task(model, load_problem_text(MOSTLY_TRUE, model))
    tasks = _solvable(tmp_path, GRIPPER, texts, val_checks=2)  # gripper's actions undo each other
    for task in tasks:
        assert str(task.problem.goal) == str(example.problem.goal) and task.init != example.init
    # walking away from the goal: the starts have fewer goal atoms true than the example's three of four
    assert statistics.mean((t.init & t.goal.pos).bit_count() for t in tasks) < 3

    from teriyaki.byo.pipeline import PipelineConfig, _generate

    cfg = PipelineConfig(d, [e], tmp_path / "out", tasks=30, held_out=6, scales=[1.0])
    train, test = _generate(cfg, progress=False)
    manifest = json.loads((tmp_path / "out" / "tasks" / "manifest.json").read_text())
    assert manifest["example_goal_tasks"] == 10  # a third of the training tasks, each shown solvable by ff
    assert len(train) == 30 and len(test) == 6
    assert not any("(problem goal-" in p.read_text() for p in test)  # held out: only tasks solvable by construction
