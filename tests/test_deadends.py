"""The state-equation dead-end test (planners/deadends.py) and the greedy policy that uses it: sound (a state it
calls a dead end has no plan, by exhaustive search), it finds the dead ends the delete relaxation misses, its
reachability in C equals the numpy one, and the spanner policy that walks past the spanners without it reaches
the goal with it."""

from __future__ import annotations

import random
import sys
from pathlib import Path

import numpy as np
import pytest
from test_relaxed import ipc_task

from teriyaki.model.relational import RelationalPlanner, load_numpy_relational
from teriyaki.pddl import TeriyakiError
from teriyaki.pddl.plan import Step
from teriyaki.pddl.validate import validate
from teriyaki.planners.bfs import bfs
from teriyaki.planners.compiled_ff import make_ff
from teriyaki.planners.deadends import StateEquation

DK = Path(__file__).resolve().parents[1] / "trained" / "ipc2023"


def _walk_states(task, n: int, seed: int) -> list[int]:
    """States along random walks from the initial state (restarting where a walk gets stuck)."""
    rng, out, s = random.Random(seed), [], task.init
    while len(out) < n:
        actions = task.applicable_actions(s)
        s = task.apply(s, rng.choice(actions)) if actions else task.init
        out.append(s)
    return out


@pytest.mark.parametrize("domain", ["spanner", "childsnack"])
def test_a_state_called_a_dead_end_has_no_plan_and_some_are_found(domain: str) -> None:
    task = ipc_task(domain, name="p01")
    test = StateEquation(task)
    assert not test.dead_end(task.init)
    dead = [s for s in _walk_states(task, 60, seed=1) if test.dead_end(s)]
    assert dead, "random walks in these domains run out of spanners / the right bread"
    for s in dead:
        assert bfs(task, state=s).plan is None  # exhaustive: no plan from there


def test_it_sees_the_dead_end_of_one_spanner_for_many_nuts_that_ff_does_not() -> None:
    """The man picks up one spanner and walks on to the gate: two loose nuts, one usable spanner. FF's relaxation
    tightens both with it; the state equation counts."""
    task = ipc_task("spanner", name="p08")  # two nuts
    test, ff, s, picked = StateEquation(task), make_ff(task), task.init, False
    while True:
        actions = {a.name: a for a in task.applicable_actions(s)}
        if "pickup_spanner" in actions and not picked:
            s, picked = task.apply(s, actions["pickup_spanner"]), True
        elif "walk" in actions:
            s = task.apply(s, actions["walk"])
        else:
            break
    assert ff(s) != float("inf") and test.dead_end(s) and bfs(task, state=s).plan is None


def test_open_states_include_every_state_on_a_plan() -> None:
    task = ipc_task("spanner", name="p01")
    test, s = StateEquation(task), task.init
    for a in bfs(task).plan:
        s = task.apply(s, a)
        assert not test.dead_end(s)


@pytest.mark.parametrize("domain", ["spanner", "childsnack", "miconic", "rovers", "sokoban"])
def test_the_c_reachability_equals_the_numpy_one(domain: str) -> None:
    task = ipc_task(domain, name="p01")
    test = StateEquation(task)
    if test._kernel is None:
        pytest.skip("the compiled FF kernel is not built")
    kernel = test._kernel
    for s in _walk_states(task, 15, seed=2):
        compiled = test.reachable_actions(s)
        test._kernel = None
        assert (test.reachable_actions(s) == compiled).all()
        test._kernel = kernel
        assert compiled[[a.id for a in task.applicable_actions(s)]].all()  # what is applicable is reachable


def test_only_tasks_with_resources_that_run_out_take_the_test() -> None:
    assert StateEquation.applies_to(ipc_task("spanner"))
    assert not StateEquation.applies_to(ipc_task("blocksworld"))  # everything can be undone there


def test_the_spanner_policy_reaches_the_goal_only_with_the_test() -> None:
    """Alone, the spanner policy walks past spanners it needs (medium p01: a dead end at its 10th step) and no
    step of it can recover; skipping the successors the test proves dead, it plans the task greedily."""
    task = ipc_task("spanner", split="medium", name="p01")
    net, _ = load_numpy_relational(DK / "spanner.dk")
    results = {}
    for dead_ends in (False, True):
        planner = RelationalPlanner(net, fallback=None, search=False)
        planner.dead_ends = dead_ends
        stream = planner.plan(task)
        plan = list(stream)
        results[dead_ends] = stream.summary.reached_goal
        if stream.summary.reached_goal:
            assert validate(task, [Step(a.name, a.args) for a in plan]).valid
    assert results == {False: False, True: True}
    assert planner.dead_end_test(task).found > 0


def test_without_highspy_the_test_is_a_one_line_error_and_the_policy_goes_on(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "highspy", None)  # import highspy now raises ImportError
    task = ipc_task("spanner")
    with pytest.raises(TeriyakiError, match="highspy"):
        StateEquation(task)
    net, _ = load_numpy_relational(DK / "spanner.dk")
    planner = RelationalPlanner(net, fallback=None, search=False)
    planner.dead_ends = True
    assert planner.dead_end_test(task) is None
    assert np.isfinite(len(list(planner.plan(task))))
