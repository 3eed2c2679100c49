"""Landmarks from the possible first achievers (planners/first_achievers.py, planners/landmarks.py)."""

from __future__ import annotations

from pathlib import Path

from teriyaki.pddl import Task, atom_ids, load_domain, load_problem
from teriyaki.planners.first_achievers import FirstAchievers
from teriyaki.planners.landmarks import LandmarkCount, _first_achievers, _zhu_givan
from teriyaki.planners.lazy import lazy_ff

# depot in small: a crate is held at a place by lifting it there (from the floor of that place) or by unloading it
# from a truck there. To hold it at b it must reach b first, by truck: "in some truck" and "some truck at b" are
# landmarks only where `lift` at b, which needs the crate at b already, is not counted as a first achiever.
DOMAIN = """(define (domain depotlet) (:requirements :strips :typing)
 (:types crate truck place)
 (:predicates (at ?c - crate ?p - place) (held ?c - crate ?p - place) (in ?c - crate ?t - truck)
              (tat ?t - truck ?p - place))
 (:action lift :parameters (?c - crate ?p - place) :precondition (at ?c ?p)
  :effect (and (held ?c ?p) (not (at ?c ?p))))
 (:action drop :parameters (?c - crate ?p - place) :precondition (held ?c ?p)
  :effect (and (at ?c ?p) (not (held ?c ?p))))
 (:action load :parameters (?c - crate ?t - truck ?p - place) :precondition (and (held ?c ?p) (tat ?t ?p))
  :effect (and (in ?c ?t) (not (held ?c ?p))))
 (:action unload :parameters (?c - crate ?t - truck ?p - place) :precondition (and (in ?c ?t) (tat ?t ?p))
  :effect (and (held ?c ?p) (not (in ?c ?t))))
 (:action drive :parameters (?t - truck ?from ?to - place) :precondition (tat ?t ?from)
  :effect (and (tat ?t ?to) (not (tat ?t ?from)))))
"""
PROBLEM = """(define (problem p) (:domain depotlet)
 (:objects c - crate t1 t2 - truck a b garage - place)
 (:init (at c a) (tat t1 garage) (tat t2 garage))
 (:goal (at c b)))
"""


def _task(tmp_path: Path) -> Task:
    (tmp_path / "domain.pddl").write_text(DOMAIN)
    (tmp_path / "p.pddl").write_text(PROBLEM)
    domain = load_domain(tmp_path / "domain.pddl")
    return Task(domain, load_problem(tmp_path / "p.pddl", domain))


def _names(task: Task, mask: int) -> set[str]:
    return {" ".join(task.atoms[i]) for i in atom_ids(mask)}


def test_the_first_achievers_leave_out_an_achiever_that_needs_the_landmark_first(tmp_path: Path) -> None:
    task = _task(tmp_path)
    lm = LandmarkCount(task)
    rt = lm.relaxed
    finder = FirstAchievers(rt.pre_lists, rt.adds, atom_ids(rt.extend(task.init)), float("inf"))
    held_b = task.atom_index[("held", "c", "b")]
    first = finder.of({held_b})
    names = {task.actions[rt.owner[op]].name for op in first}
    assert names == {"unload"}  # lift c b needs (at c b), which needs (held c b) first
    assert {rt.owner[op] for op in range(len(rt.adds)) if held_b in rt.adds[op]} > {rt.owner[op] for op in first}
    # the labels' candidates, which the explorations narrow, already leave lift out here, and never drop a first one
    _, labels = _zhu_givan(rt.extend(task.init), rt.pre_lists, rt.adds, lm.goal, float("inf"))
    every = [op for op in range(len(rt.adds)) if held_b in rt.adds[op]]
    assert set(_first_achievers(held_b, every, rt.pre_lists, labels)) == set(first)
    for b in atom_ids(lm.landmarks & ~rt.extend(task.init)):
        ops = [op for op in range(len(rt.adds)) if b in rt.adds[op]]
        assert set(_first_achievers(b, ops, rt.pre_lists, labels)) >= set(finder.of({b}))


def test_disjunctive_landmarks_are_found_and_back_chained(tmp_path: Path) -> None:
    task = _task(tmp_path)
    lm = LandmarkCount(task)
    found = [_names(task, m) for m in lm.disjunctive]
    assert {"in c t1", "in c t2"} in found
    assert {"tat t1 b", "tat t2 b"} in found
    assert {"tat t1 a", "tat t2 a"} in found  # from the first achievers of "c in some truck": loads at a
    # each counts in the initial state: the fact landmarks not reached (held c a, held c b, at c b) and the three
    assert lm.h(lm.accepted(None, task.init), task.init) == 6
    # the truck at a comes before the crate in a truck, which comes before holding it at b
    k = {frozenset(f): i for i, f in enumerate(found)}
    at_a, inside = k[frozenset({"tat t1 a", "tat t2 a"})], k[frozenset({"in c t1", "in c t2"})]
    assert lm.before[lm.offset + at_a] >> (lm.offset + inside) & 1


def test_the_landmark_count_s_own_preferred_queue_plans(tmp_path: Path) -> None:
    task = _task(tmp_path)
    for lm_preferred in (False, True):
        result = lazy_ff(task, time_limit=10, lm_preferred=lm_preferred)
        assert result.plan is not None and len(result.plan) == 6  # lift, drive, load, drive, unload, drop
