"""The fast problem reader gives exactly the library's model, and leaves every other shape and every error
to the library; the state-fed decoder's reuse of the previous prompt's cache changes no plan."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import PROBLEMS

from teriyaki.domains import resolve_domain
from teriyaki.pddl import PDDLError, Task, load_domain, load_problem_text
from teriyaki.pddl.library_syntax import parse_problem
from teriyaki.pddl.quick_problem import read_problem

IPC = Path(__file__).resolve().parents[2] / "shared" / "ipc2023-learning"


def by_library(text: str, domain):
    return parse_problem(text, domain, None)


def same(a, b) -> bool:
    return (a.name, a.domain_name, a.objects, list(a.objects), a.init, a.goal) == \
        (b.name, b.domain_name, b.objects, list(b.objects), b.init, b.goal)


def test_the_paper_problems_read_the_same_both_ways() -> None:
    for name in ("joint_bar_macro", "joint_bar_no_macro"):
        domain = resolve_domain(name)
        for f in sorted(PROBLEMS.glob("*.pddl"))[::25]:
            quick = read_problem(f.read_text(), domain, None)
            assert quick is not None and same(quick, by_library(f.read_text(), domain)), f


def test_ipc_problems_read_the_same_both_ways() -> None:
    if not IPC.is_dir():
        pytest.skip(f"no IPC 2023 data at {IPC}")
    read = 0
    for domain_file in sorted(IPC.glob("*/domain.pddl")):
        domain = load_domain(domain_file)
        for f in sorted(domain_file.parent.glob("training/easy/*.pddl"))[:5] + \
                sorted(domain_file.parent.glob("testing/medium/*.pddl"))[:1]:
            quick = read_problem(f.read_text(), domain, None)
            assert quick is not None and same(quick, by_library(f.read_text(), domain)), f
            read += 1
    assert read >= 50


@pytest.mark.parametrize("goal", ["(and (on b1 b2))", "(and)", "(and (on b1 b2) (and (clear b1)))",
                                  "(on b1 b2)", "(and (not (on b2 b1)) (clear b2))"])
def test_goal_shapes_read_the_same_both_ways(goal: str) -> None:
    domain = resolve_domain("blocksworld")
    text = f"(define (problem p) (:domain blocksworld) (:objects b1 b2) (:init (on-table b1) (on-table b2) " \
           f"(clear b1) (clear b2) (arm-empty)) (:goal {goal}))"
    assert same(read_problem(text, domain, None), by_library(text, domain))


@pytest.mark.parametrize("change, message", [
    (("(clear b1)", "(clear b9)"), "unknown object or constant 'b9'"),
    (("(clear b1)", "(clean b1)"), "unknown predicate 'clean'"),
    (("(clear b1)", "(clear b1 b2)"), "takes 1 arguments, got 2"),
    (("(:domain blocksworld)", "(:domain other)"), "problem is for domain 'other'"),
    (("(:goal (on b1 b2))", "(:goal (or (on b1 b2) (clear b1)))"), None),  # another shape: the library reads it
    (("(:objects b1 b2)", "(:objects b1 b2 b1)"), None),
])
def test_anything_else_goes_to_the_library(change: tuple[str, str], message: str | None) -> None:
    domain = resolve_domain("blocksworld")
    text = "(define (problem p) (:domain blocksworld) (:objects b1 b2) (:init (on-table b1) (on-table b2) " \
           "(clear b1) (clear b2) (arm-empty)) (:goal (on b1 b2)))".replace(*change)
    assert read_problem(text, domain, None) is None
    if message is None:
        try:
            load_problem_text(text, domain)
        except PDDLError:
            pass
        return
    with pytest.raises(PDDLError, match=message.replace("(", r"\(")):
        load_problem_text(text, domain)


def test_reusing_the_previous_prompts_cache_changes_no_plan(monkeypatch: pytest.MonkeyPatch) -> None:
    from teriyaki.model.sequence.gpt_numpy import NumpyGPT
    from teriyaki.model.shipped import load_planner

    domain = resolve_domain("joint_bar_no_macro")
    planner = load_planner("joint_bar_no_macro", domain)
    files = sorted(PROBLEMS.glob("*.pddl"))[::50]
    reused = [[str(a) for a in planner.plan(Task.from_files(domain, f))] for f in files]
    monkeypatch.delattr(NumpyGPT, "truncate")  # the decoder then runs every prompt whole
    whole = [[str(a) for a in planner.plan(Task.from_files(domain, f))] for f in files]
    assert reused == whole and all(reused)
