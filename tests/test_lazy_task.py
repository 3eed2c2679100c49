"""The lazy task (actions instantiated when named, derived atoms evaluated per state over the state's atoms) against
the grounded task, on tasks of every feature: conditional effects, quantifiers, derived predicates, action costs,
`either`, constants, upper case, and a few suite tasks. Random walks (every step an action the grounded task finds
applicable) and damaged plans (random well- and ill-typed actions in random states) go through both; verdicts,
failures, states (as facts), costs and goal tests must be the same."""

from __future__ import annotations

import random
import subprocess
from pathlib import Path

import pytest
import test_pddl_features as features
from conftest import PROBLEMS, REF_DOMAINS, REFERENCE

from teriyaki.pddl import Task, load_domain, load_domain_text, load_problem, load_problem_text
from teriyaki.pddl.lazy import LazyTask
from teriyaki.pddl.plan import Step
from teriyaki.pddl.validate import validate

# constants in the domain, a cost from a function of a constant, a quantified conditional effect over a constant
CONST_DOMAIN = """(define (domain depot-c) (:requirements :typing :adl :action-costs)
 (:types place crate)
 (:constants home - place)
 (:predicates (at-c ?c - crate ?p - place) (road ?a ?b - place) (truck ?p - place) (loaded ?c - crate))
 (:functions (total-cost) - number (dist ?a ?b - place) - number)
 (:action drive :parameters (?a ?b - place) :precondition (and (truck ?a) (road ?a ?b))
  :effect (and (truck ?b) (not (truck ?a)) (increase (total-cost) (dist ?a ?b))
               (forall (?c - crate) (when (loaded ?c) (and (at-c ?c ?b) (not (at-c ?c ?a)))))))
 (:action load :parameters (?c - crate ?p - place) :precondition (and (truck ?p) (at-c ?c ?p) (not (loaded ?c)))
  :effect (and (loaded ?c) (increase (total-cost) 1)))
 (:action unload-home :parameters (?c - crate) :precondition (and (loaded ?c) (truck home))
  :effect (and (not (loaded ?c)) (increase (total-cost) (dist home home)))))"""
CONST_PROBLEM = """(define (problem c) (:domain depot-c) (:objects p1 p2 - place k1 k2 - crate)
 (:init (truck home) (road home p1) (road p1 p2) (road p2 home) (road p1 home) (at-c k1 p1) (at-c k2 p2)
  (= (dist home p1) 2) (= (dist p1 p2) 3) (= (dist p2 home) 4) (= (dist p1 home) 2) (= (dist home home) 0)
  (= (total-cost) 0))
 (:goal (and (at-c k1 home) (at-c k2 home) (not (loaded k1)) (not (loaded k2))))
 (:metric minimize (total-cost)))"""

TEXT_TASKS = {
    "upper-case": (features.UPPER_DOMAIN, features.UPPER_PROBLEM),
    "either": (features.EITHER_DOMAIN, features.EITHER_PROBLEM),
    "object-redeclared": (features.OBJECT_DOMAIN, features.OBJECT_PROBLEM),
    "adl-quantifiers": (features.LAMP_DOMAIN, features.LAMP_PROBLEM),
    "axioms": (features.AXIOM_DOMAIN, features.AXIOM_PROBLEM),
    "costs": (features.COST_DOMAIN, features.COST_PROBLEM),
    "axioms-costs": (features.COSTLY_DOORS, features.doors_task(6)),
    "constants": (CONST_DOMAIN, CONST_PROBLEM),
}
ARCHIVE = REFERENCE.parent / "fd-benchmarks" / "fd-benchmarks.tar.xz"
# a few suite tasks: conditional effects and quantifiers (assembly, schedule), derived predicates (psr-middle,
# optical-telegraphs), costs (elevators), `either` (storage), and the paper's MACRO domain below
SUITE_TASKS = ["assembly/prob01", "schedule/probschedule-2-0", "psr-middle/p01-s17-n2-l2-f30",
               "optical-telegraphs/p01-opt2", "elevators-sat08-strips/p01", "storage/p01"]


def pair(domain: str | Path, problem: str | Path) -> tuple[Task, LazyTask]:
    if isinstance(domain, Path):
        d = load_domain(domain)
        p = load_problem(problem, d)
    else:
        d = load_domain_text(domain, "lazy-d.pddl")  # not test_pddl_features' name: its warnings are said once
        p = load_problem_text(problem, d, "lazy-p.pddl")
    return Task(d, p), LazyTask(d, p)


def same_state(task: Task, lazy: LazyTask, s: int, t: int) -> None:
    assert set(task.facts(s)) == set(lazy.facts(t))
    assert task.is_goal(s) == lazy.is_goal(t)


def random_step(task: Task, rng: random.Random) -> Step:
    """An action of a random schema over random objects: mostly of the right types, now and then not."""
    schema = rng.choice(list(task.domain.actions.values()))
    objects = list(task.objects)
    args = []
    for _, t in schema.parameters:
        typed = task.objects_of_type.get(t) or objects
        args.append(rng.choice(objects if rng.random() < 0.1 else typed))
    return Step(schema.name, tuple(args))


def agree(task: Task, lazy: LazyTask, rng: random.Random, walks: int = 6, length: int = 25) -> int:
    """Random walks through both tasks; at every state a few random actions' verdicts compared too. The number of
    steps compared."""
    compared = 0
    for _ in range(walks):
        s, t = task.init, lazy.init
        same_state(task, lazy, s, t)
        plan: list[Step] = []
        for _ in range(length):
            for _ in range(3):  # random actions: applicable in one iff in the other
                step = random_step(task, rng)
                g, lz = task.find_action(step.name, step.args), lazy.find_action(step.name, step.args)
                ok_g = g is not None and task.is_applicable(s, g)
                ok_l = lz is not None and lazy.is_applicable(t, lz)
                assert ok_g == ok_l, (step, plan)
                if ok_g:
                    same_state(task, lazy, task.apply(s, g), lazy.apply(t, lz))
                    assert g.cost == lz.cost
                compared += 1
            options = task.applicable_actions(s)
            if not options:
                break
            a = rng.choice(options)
            b = lazy.find_action(a.name, a.args)
            assert b is not None and lazy.is_applicable(t, b) and a.cost == b.cost
            s, t = task.apply(s, a), lazy.apply(t, b)
            same_state(task, lazy, s, t)
            plan.append(Step(a.name, a.args))
        # the walk as a plan, and damaged copies: same verdict, failure, cost and final state
        damaged = [plan, plan[:-1], plan[1:], [*plan[:len(plan) // 2], random_step(task, rng)],
                   [random_step(task, rng) for _ in range(3)], [Step("no-such-action", ())]]
        if plan:
            first = plan[0]
            damaged.append([Step(first.name, (*first.args, "extra"))])
            damaged.append([Step(first.name, ("unknown-object",) * len(first.args))] if first.args else [])
        for p in damaged:
            r, q = validate(task, p), validate(lazy, p)
            assert (r.valid, r.steps, r.cost) == (q.valid, q.steps, q.cost), p
            assert (r.failure is None) == (q.failure is None)
            if r.failure is not None:
                assert (r.failure.kind, r.failure.step, r.failure.message) == (
                    q.failure.kind, q.failure.step, q.failure.message)
            same_state(task, lazy, r.final_state, q.final_state)
    return compared


@pytest.mark.parametrize("name", sorted(TEXT_TASKS))
def test_lazy_and_grounded_tasks_agree_on_feature_domains(name: str) -> None:
    task, lazy = pair(*TEXT_TASKS[name])
    assert agree(task, lazy, random.Random(name)) > 0
    assert len(lazy._found) < len(task.actions) or len(task.actions) < 20  # it did not ground everything


@pytest.mark.parametrize("kind", sorted(REF_DOMAINS))
def test_lazy_and_grounded_tasks_agree_on_the_papers_domains(kind: str) -> None:
    """The articulated object: a rotation's forall/when effects turn every joint downstream."""
    problems = sorted(PROBLEMS.glob("*.pddl"))
    if not problems or not REF_DOMAINS[kind].exists():
        pytest.skip(f"no reference data at {REFERENCE}")
    for problem in problems[:2]:
        task, lazy = pair(REF_DOMAINS[kind], problem)
        agree(task, lazy, random.Random(problem.name), walks=3, length=12)


@pytest.fixture(scope="module")
def suite(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if not ARCHIVE.exists():
        pytest.skip(f"the suite's archive is not at {ARCHIVE}")
    out = tmp_path_factory.mktemp("suite")
    domains = sorted({t.split("/")[0] for t in SUITE_TASKS})
    subprocess.run(["tar", "-xJf", str(ARCHIVE), "-C", str(out), *(f"fd-benchmarks/{d}" for d in domains)],
                   check=True, timeout=300)
    return out / "fd-benchmarks"


@pytest.mark.parametrize("name", SUITE_TASKS)
def test_lazy_and_grounded_tasks_agree_on_suite_tasks(suite: Path, name: str) -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from pddl_suite import domain_file  # noqa: PLC0415

    folder, stem = name.split("/")
    problem = suite / folder / f"{stem}.pddl"
    task, lazy = pair(domain_file(suite / folder, problem), problem)
    agree(task, lazy, random.Random(name), walks=3, length=15)


def test_validate_is_lazy_and_imports_neither_torch_nor_numpy(tmp_path: Path) -> None:
    """`teriyaki validate` instantiates only the plan's actions and starts without the model's libraries."""
    import sys

    files = []
    for name, text in (("d.pddl", CONST_DOMAIN), ("p.pddl", CONST_PROBLEM),
                       ("plan", "(drive home p1)\n(load k1 p1)\n")):
        (tmp_path / name).write_text(text)
        files.append(str(tmp_path / name))
    code = ("import sys\nfrom teriyaki.cli import main\nfrom teriyaki.pddl import lazy\nmade = []\n"
            "find = lazy.LazyTask.find_action\n"
            "def spy(self, name, args):\n    made.append(name)\n    return find(self, name, args)\n"
            "lazy.LazyTask.find_action = spy\n"
            "code = main(['validate', *sys.argv[1:]])\n"
            "print(code, made, sorted(m for m in ('torch', 'numpy') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code, *files], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "1 ['drive', 'load'] []"  # invalid (goal), two actions made
