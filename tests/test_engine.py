"""The simulator on tiny hand-built tasks (pyperplan style): exact PDDL semantics."""

from __future__ import annotations

import pytest

from teriyaki.pddl import PDDLError, Task, load_domain_text, load_problem_text

DOMAIN = """
(define (domain toy)
 (:requirements :strips :typing :negative-preconditions :disjunctive-preconditions :conditional-effects
                :universal-preconditions :existential-preconditions :equality)
 (:types box place)
 (:predicates (at ?b - box ?p - place) (lit ?p - place) (next ?p ?q - place) (painted ?b - box) (flag))
 (:action move
  :parameters (?b - box ?p ?q - place)
  :precondition (and (at ?b ?p) (next ?p ?q) (not (= ?p ?q)))
  :effect (and (not (at ?b ?p)) (at ?b ?q)
               (forall (?o - box) (when (and (at ?o ?p) (not (= ?o ?b))) (and (not (at ?o ?p)) (at ?o ?q))))))
 (:action toggle
  :parameters (?p - place)
  :precondition (or (lit ?p) (flag))
  :effect (and (when (lit ?p) (not (lit ?p))) (when (not (lit ?p)) (lit ?p))))
 (:action swap-flag
  :parameters ()
  :precondition (forall (?b - box) (exists (?p - place) (at ?b ?p)))
  :effect (and (not (flag)) (flag)))
 (:action paint
  :parameters (?b - box)
  :precondition (and (not (painted ?b)) (exists (?p - place) (and (at ?b ?p) (lit ?p))))
  :effect (painted ?b)))
"""

PROBLEM = """
(define (problem p1) (:domain toy)
 (:objects a b c - box p1 p2 p3 - place)
 (:init (at a p1) (at b p1) (at c p2) (next p1 p2) (next p2 p3) (lit p2))
 (:goal (and (at a p3) (painted a))))
"""


@pytest.fixture()
def task() -> Task:
    d = load_domain_text(DOMAIN, "toy.pddl")
    return Task(d, load_problem_text(PROBLEM, d, "p1.pddl"))


def act(task: Task, text: str):
    name, *args = text.strip("()").split()
    a = task.find_action(name, tuple(args))
    assert a is not None, text
    return a


def facts(task: Task, s: int) -> set[str]:
    return {"(" + " ".join(f) + ")" for f in task.facts(s)}


def test_static_pruning_keeps_only_possible_moves(task: Task) -> None:
    moves = {str(a) for a in task.actions if a.name == "move"}
    # next/2 is static: only p1->p2 and p2->p3, for each of 3 boxes
    assert len(moves) == 6
    assert "(move a p1 p2)" in moves and "(move a p2 p1)" not in moves


def test_conditional_effect_moves_companions(task: Task) -> None:
    s = task.apply(task.init, act(task, "(move a p1 p2)"))
    # b was at p1 with a, so it comes along; c (at p2) is untouched
    assert {"(at a p2)", "(at b p2)", "(at c p2)"} <= facts(task, s)
    assert "(at b p1)" not in facts(task, s)


def test_effect_conditions_are_read_in_the_pre_state(task: Task) -> None:
    # toggle on a lit place: (when (lit p) (not (lit p))) fires, and (when (not (lit p)) (lit p)) must NOT
    # fire, because its condition is evaluated before any effect is applied.
    a = act(task, "(toggle p2)")
    assert task.is_applicable(task.init, a)
    s = task.apply(task.init, a)
    assert "(lit p2)" not in facts(task, s)
    s2 = task.apply(s, act(task, "(toggle p2)")) if task.is_applicable(s, a) else None
    assert s2 is None  # neither (lit p2) nor (flag): the disjunctive precondition fails


def test_add_wins_over_delete(task: Task) -> None:
    a = act(task, "(swap-flag)")
    assert task.is_applicable(task.init, a)  # universal + existential precondition
    assert "(flag)" in facts(task, task.apply(task.init, a))


def test_negative_and_existential_preconditions(task: Task) -> None:
    paint = act(task, "(paint a)")
    assert not task.is_applicable(task.init, paint)  # a is at p1, which is not lit
    s = task.apply(task.init, act(task, "(move a p1 p2)"))
    assert task.is_applicable(s, paint)
    s = task.apply(s, paint)
    assert not task.is_applicable(s, paint)  # (not (painted a))


def test_applicable_actions_agrees_with_is_applicable(task: Task) -> None:
    s = task.init
    for _ in range(4):
        listed = {a.id for a in task.applicable_actions(s)}
        assert listed == {a.id for a in task.actions if task.is_applicable(s, a)}
        s = task.apply(s, task.applicable_actions(s)[0])


def test_goal_and_explanations(task: Task) -> None:
    assert not task.is_goal(task.init)
    assert set(task.goal_unsatisfied(task.init)) == {"(at a p3)", "(painted a)"}
    paint = task.domain.actions["paint"]
    assert task.unsatisfied(paint.precondition, {"?b": "a"}, task.init) == [
        "(exists (?p - place) (and (at a ?p) (lit ?p)))"]


def test_states_are_hashable_ints_and_round_trip(task: Task) -> None:
    s = task.apply(task.init, act(task, "(move a p1 p2)"))
    assert task.state_from_facts(task.facts(s)) == s
    assert len({s, task.init, s}) == 2


@pytest.mark.parametrize("requirement", [":fluents", ":durative-actions", ":timed-initial-literals"])
def test_unsupported_requirement_is_named(requirement: str) -> None:
    text = DOMAIN.replace(":strips :typing", f":strips {requirement} :typing")
    with pytest.raises(PDDLError) as e:
        load_domain_text(text, "toy.pddl")
    assert "toy.pddl" in str(e.value) and "\n" not in str(e.value) and requirement in str(e.value)
