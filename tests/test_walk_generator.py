"""Tasks for any domain from one example task (random walks) or from a generator command: solvable (a teacher
plans each, our validator and VAL accept the plan), distinct, reproducible by seed, prefix-stable; a stuck
example and a bad command are one-line errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from test_pddl_features import val

from teriyaki.domains import blocksworld
from teriyaki.domains.command import CommandGenerator
from teriyaki.domains.walks import WalkGenerator, WalkSettings, parse_range
from teriyaki.pddl import Task, TeriyakiError, load_domain_text, load_problem_text
from teriyaki.pddl.grounding import conjuncts
from teriyaki.pddl.plan import format_plan
from teriyaki.pddl.validate import validate
from teriyaki.planners import PLANNERS

BLOCKS_EXAMPLE = """(define (problem ex) (:domain blocksworld) (:objects a b c d)
 (:init (arm-empty) (on-table a) (on b a) (clear b) (on-table c) (on d c) (clear d))
 (:goal (and (on a b) (on c d))))"""

# Typed, with costs and a conditional effect: a truck that drives between depots and carries every parcel
# loaded on it along (a `forall`/`when` effect), paying the road's length.
HAULING = """(define (domain hauling) (:requirements :typing :conditional-effects :action-costs :negative-preconditions)
 (:types place thing - object truck parcel - thing)
 (:predicates (at ?x - thing ?p - place) (in ?x - parcel ?t - truck) (loaded ?x - parcel) (road ?a ?b - place))
 (:functions (total-cost) - number (length ?a ?b - place) - number)
 (:action drive :parameters (?t - truck ?a ?b - place) :precondition (and (at ?t ?a) (road ?a ?b))
  :effect (and (not (at ?t ?a)) (at ?t ?b) (increase (total-cost) (length ?a ?b))
               (forall (?x - parcel) (when (in ?x ?t) (and (not (at ?x ?a)) (at ?x ?b))))))
 (:action load :parameters (?x - parcel ?t - truck ?p - place)
  :precondition (and (at ?x ?p) (at ?t ?p) (not (loaded ?x)))
  :effect (and (in ?x ?t) (loaded ?x) (increase (total-cost) 1)))
 (:action unload :parameters (?x - parcel ?t - truck ?p - place) :precondition (and (in ?x ?t) (at ?t ?p))
  :effect (and (not (in ?x ?t)) (not (loaded ?x)) (increase (total-cost) 1))))"""

HAULING_EXAMPLE = """(define (problem h1) (:domain hauling)
 (:objects d1 d2 d3 - place t - truck p1 p2 - parcel)
 (:init (at t d1) (at p1 d1) (at p2 d2) (road d1 d2) (road d2 d1) (road d2 d3) (road d3 d2)
  (= (length d1 d2) 3) (= (length d2 d1) 3) (= (length d2 d3) 5) (= (length d3 d2) 5) (= (total-cost) 0))
 (:goal (and (at p1 d3) (at p2 d1)))
 (:metric minimize (total-cost)))"""


def _files(tmp: Path, domain: str, example: str) -> tuple[Path, Path]:
    d, e = tmp / "domain.pddl", tmp / "example.pddl"
    d.write_text(domain)
    e.write_text(example)
    return d, e


@pytest.mark.parametrize("domain, example", [(blocksworld.DOMAIN, BLOCKS_EXAMPLE), (HAULING, HAULING_EXAMPLE)],
                         ids=["blocksworld", "hauling-costs-conditional"])
def test_walk_tasks_are_solvable_valid_distinct_and_reproducible(tmp_path: Path, domain: str, example: str) -> None:
    d, e = _files(tmp_path, domain, example)
    texts = WalkGenerator(d, e, WalkSettings((0, 10), (2, 12))).generate(25, seed=7)
    assert len(texts) == 25
    model = load_domain_text(domain)
    keys = set()
    for i, text in enumerate(texts):
        task = Task(model, load_problem_text(text, model))
        keys.add((task.init, str(task.problem.goal)))
        assert not task.goal.holds(task.init), "a generated goal that already holds teaches nothing"
        plan = PLANNERS["bfs"](task, time_limit=30).plan
        assert plan is not None
        result = validate(task, plan)
        assert result.valid
        if i < 5:  # VAL agrees (verdict and cost) where it is installed
            verdict = val(tmp_path, domain, text, format_plan(plan))
            assert verdict is None or verdict == (True, pytest.approx(result.cost))
    assert len(keys) == 25  # distinct tasks, not only distinct names
    again = WalkGenerator(d, e, WalkSettings((0, 10), (2, 12)))
    assert again.generate(25, seed=7) == texts  # same seed, same tasks
    assert again.generate(10, seed=7) == texts[:10]  # prefix-stable, as resumable builds need
    assert again.generate(10, seed=8) != texts[:10]


def test_generated_tasks_keep_the_examples_objects_costs_and_goal_predicates(tmp_path: Path) -> None:
    d, e = _files(tmp_path, HAULING, HAULING_EXAMPLE)
    model = load_domain_text(HAULING)
    for text in WalkGenerator(d, e).generate(10, seed=0):
        p = load_problem_text(text, model)
        assert p.objects == {"d1": "place", "d2": "place", "d3": "place", "t": "truck", "p1": "parcel",
                             "p2": "parcel"}
        assert p.metric and p.functions[("length", "d2", "d3")] == 5
        assert {a.pred for a in conjuncts(p.goal)} == {"at"}  # the example's goal predicate, positive atoms


def test_goals_have_the_examples_shape(tmp_path: Path) -> None:
    """The example asks where the parcels are: `at` over the truck is never a goal atom (it was before, as
    logistics' trucks and planes were: half of the generated goals there)."""
    d, e = _files(tmp_path, HAULING, HAULING_EXAMPLE)
    model = load_domain_text(HAULING)
    for text in WalkGenerator(d, e, WalkSettings((0, 10), (2, 12))).generate(40, seed=1):
        task = Task(model, load_problem_text(text, model))
        goal = list(conjuncts(task.problem.goal))
        assert 1 <= len(goal) <= 2 and all(a.args[0] in ("p1", "p2") for a in goal)  # a parcel in the truck: 1


def test_a_stuck_example_and_bad_ranges_are_one_line_errors(tmp_path: Path) -> None:
    stuck = HAULING_EXAMPLE.replace("(road d1 d2) (road d2 d1) (road d2 d3) (road d3 d2)", "").replace(
        "(at p1 d1)", "(at p1 d3)")
    d, e = _files(tmp_path, HAULING, stuck)
    with pytest.raises(TeriyakiError, match="no action is applicable in the initial state"):
        WalkGenerator(d, e)
    r = subprocess.run([sys.executable, "-m", "teriyaki.cli", "generate", "--domain-file", str(d), "--example", str(e),
                        "--n", "3", "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "cannot move" in r.stderr
    assert not (tmp_path / "out").exists()  # nothing half-written
    for bad in ("5:2", "x", "-1:3"):
        with pytest.raises(TeriyakiError, match="--goal-steps"):
            parse_range(bad, "--goal-steps")


def test_too_many_tasks_for_a_tiny_space_is_an_error_not_a_hang(tmp_path: Path) -> None:
    d, e = _files(tmp_path, HAULING, HAULING_EXAMPLE)
    with pytest.raises(TeriyakiError, match="no new task"):
        WalkGenerator(d, e, WalkSettings((0, 0), (1, 1))).generate(500, seed=0)


def test_generator_command_fills_seed_and_size_and_skips_duplicates(tmp_path: Path) -> None:
    d, _ = _files(tmp_path, blocksworld.DOMAIN, BLOCKS_EXAMPLE)
    script = tmp_path / "gen.py"
    script.write_text(
        "import sys\n"
        "seed, size = int(sys.argv[1]), int(sys.argv[2])\n"
        "names = [f'b{i}' for i in range(size)]\n"
        "order = names[seed % 3:] + names[:seed % 3]\n"  # only 3 distinct problems per size
        "goal = ' '.join(f'(on {a} {b})' for a, b in zip(order, order[1:]))\n"
        "init = ' '.join(f'(on-table {b}) (clear {b})' for b in names)\n"
        "print(f'(define (problem p{seed}) (:domain blocksworld) (:objects {\" \".join(names)}) '\n"
        "      f'(:init (arm-empty) {init}) (:goal (and {goal})))')\n")
    gen = CommandGenerator(d, f"{sys.executable} {script} {{seed}} {{size}}", ["3", "4"])
    texts = gen.generate(6, seed=0)
    assert len(texts) == 6 and len(set(texts)) == 6
    with pytest.raises(TeriyakiError, match="printed no new problem"):
        gen.generate(7, seed=0)  # 3 + 3 distinct problems exist
    r = subprocess.run([sys.executable, "-m", "teriyaki.cli", "generate", "--domain-file", str(d), "--generator-cmd",
                        "echo '(define (problem' {seed}", "--n", "2", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "--generator-cmd" in r.stderr


GRIPPER = """(define (domain gripper-strips)
 (:predicates (room ?r) (ball ?b) (gripper ?g) (at-robby ?r) (at ?b ?r) (free ?g) (carry ?o ?g))
 (:action move :parameters (?from ?to) :precondition (and (room ?from) (room ?to) (at-robby ?from))
  :effect (and (at-robby ?to) (not (at-robby ?from))))
 (:action pick :parameters (?obj ?room ?gripper)
  :precondition (and (ball ?obj) (room ?room) (gripper ?gripper) (at ?obj ?room) (at-robby ?room) (free ?gripper))
  :effect (and (carry ?obj ?gripper) (not (at ?obj ?room)) (not (free ?gripper))))
 (:action drop :parameters (?obj ?room ?gripper)
  :precondition (and (ball ?obj) (room ?room) (gripper ?gripper) (carry ?obj ?gripper) (at-robby ?room))
  :effect (and (at ?obj ?room) (free ?gripper) (not (carry ?obj ?gripper)))))"""
GRIPPER_EXAMPLE = """(define (problem g2) (:domain gripper-strips) (:objects rooma roomb ball1 ball2 left right)
 (:init (room rooma) (room roomb) (ball ball1) (ball ball2) (at-robby rooma) (free left) (free right)
  (at ball1 rooma) (at ball2 rooma) (gripper left) (gripper right))
 (:goal (and (at ball1 roomb) (at ball2 roomb))))"""


def _one_true(task: Task, state: int, pred: str, position: int) -> bool:
    """Whether every object has at most one `pred` atom at `position` (a ball in one room, one robot place)."""
    seen = [f[1:position + 1] + f[position + 2:] for f in task.facts(state) if f[0] == pred]
    return len(seen) == len(set(seen))


@pytest.mark.parametrize("domain, example, settings, counts", [
    (GRIPPER, GRIPPER_EXAMPLE, WalkSettings(scale=3), {"ball": 6, "gripper": 2, "room": 2}),  # what the goal is about
    (GRIPPER, GRIPPER_EXAMPLE, WalkSettings(objects=(("room", 4), ("gripper", 3))),
     {"ball": 2, "gripper": 3, "room": 4}),
    (GRIPPER, GRIPPER_EXAMPLE, WalkSettings(objects=(("ball", 5),)), {"ball": 5, "gripper": 2, "room": 2}),
    (GRIPPER, GRIPPER_EXAMPLE, WalkSettings(objects=(("ball", 1),)), {"ball": 1, "gripper": 2, "room": 2}),
    (HAULING, HAULING_EXAMPLE, WalkSettings(scale=2), {"place": 3, "truck": 1, "parcel": 4}),
    (HAULING, HAULING_EXAMPLE, WalkSettings(objects=(("place", 6), ("truck", 2))),
     {"place": 6, "truck": 2, "parcel": 2}),
], ids=["gripper-x3", "gripper-rooms-grippers", "gripper-5-balls", "gripper-1-ball", "hauling-x2", "hauling-places"])
def test_resized_examples_keep_states_sound_and_tasks_solvable(tmp_path: Path, domain: str, example: str,
                                                                settings: WalkSettings, counts: dict) -> None:
    d, e = _files(tmp_path, domain, example)
    model = load_domain_text(domain)
    for text in WalkGenerator(d, e, settings).generate(10, seed=3):  # 1 ball: 12 distinct tasks in all
        task = Task(model, load_problem_text(text, model))
        kinds = {}
        for typ in task.problem.objects.values():
            kinds[typ] = kinds.get(typ, 0) + 1
        for f in task.static_facts:
            if len(f) == 2:
                kinds[f[0]] = kinds.get(f[0], 0) + 1
        assert {k: kinds[k] for k in counts} == counts
        robots = [f for f in task.facts(task.init) if f[0] == "at-robby"]
        assert len(robots) == (1 if domain == GRIPPER else 0)  # a cloned room brings no second robot
        assert _one_true(task, task.init, "at", 1)  # nothing in two places at once
        plan = PLANNERS["ff"](task, time_limit=30).plan
        assert plan is not None and validate(task, plan).valid


def test_resizing_an_unknown_kind_is_one_line(tmp_path: Path) -> None:
    d, e = _files(tmp_path, GRIPPER, GRIPPER_EXAMPLE)
    with pytest.raises(TeriyakiError, match="no objects of kind 'robot'"):
        WalkGenerator(d, e, WalkSettings(objects=(("robot", 2),)))
