"""The FF heuristic, lazy greedy search (`ff`) and plan post-processing, checked against plain-set
reference computations on IPC 2023 domains and on joint_bar (conditional effects)."""

from __future__ import annotations

import os
import random
from pathlib import Path

import pytest
from conftest import PROBLEMS

from teriyaki.domains import resolve_domain
from teriyaki.pddl import Task
from teriyaki.pddl.plan import Step
from teriyaki.pddl.validate import validate
from teriyaki.planners import PLANNERS, bfs
from teriyaki.planners.lazy import lazy_ff
from teriyaki.planners.postprocess import eliminate_redundant
from teriyaki.planners.relaxed import FF, INF

IPC = Path(os.environ.get("TERIYAKI_IPC2023", Path(__file__).resolve().parents[2] / "shared" / "ipc2023-learning"))
DOMAINS = ["blocksworld", "childsnack", "ferry", "floortile", "miconic", "rovers", "satellite", "sokoban",
           "spanner", "transport"]


def ipc_task(domain: str, split: str = "easy", name: str = "p01") -> Task:
    if not IPC.is_dir():
        pytest.skip(f"IPC 2023 data not found at {IPC}")
    return Task.from_files(IPC / domain / "domain.pddl", IPC / domain / "testing" / split / f"{name}.pddl")


def random_states(task: Task, n: int, seed: int) -> list[int]:
    rng, out, s = random.Random(seed), [], task.init
    for _ in range(n):
        out.append(s)
        options = task.applicable_actions(s)
        s = task.apply(s, rng.choice(options)) if options else task.init
    return out


def reference_h(task: Task, state: int) -> tuple[float, float]:
    """(h_max, h_add) of the delete relaxation by plain fixpoint iteration over sets of atom ids."""
    ops = []
    for a in task.actions:
        ops.append((_ids(a.pre.pos), _ids(a.add)))
        ops += [(_ids(a.pre.pos) | _ids(ce.cond.pos), _ids(ce.add)) for ce in a.cond_effects]
    hmax = {i: 0.0 for i in _ids(state)}
    hadd = dict(hmax)
    changed = True
    while changed:
        changed = False
        for pre, add in ops:
            if all(p in hmax for p in pre):
                cmax = 1 + max((hmax[p] for p in pre), default=0.0)
                cadd = 1 + sum(hadd[p] for p in pre)
                for q in add:
                    if cmax < hmax.get(q, INF):
                        hmax[q], changed = cmax, True
                    if cadd < hadd.get(q, INF):
                        hadd[q], changed = cadd, True
    goal = _ids(task.goal.pos)
    if not all(g in hmax for g in goal):
        return INF, INF
    return max((hmax[g] for g in goal), default=0.0), sum(hadd[g] for g in goal)


def _ids(mask: int) -> set[int]:
    out = set()
    while mask:
        low = mask & -mask
        out.add(low.bit_length() - 1)
        mask ^= low
    return out


@pytest.mark.parametrize("domain", DOMAINS)
def test_ff_lies_between_hmax_and_hadd_and_prefers_applicable_actions(domain: str) -> None:
    task = ipc_task(domain)
    ff = FF(task)
    for s in random_states(task, 25, seed=1):
        h, helpful = ff.evaluate(s)
        hmax, hadd = reference_h(task, s)
        assert (h == INF) == (hmax == INF)
        if h != INF:
            assert hmax <= h <= hadd
            assert (h == 0) == task.goal.holds(s)
        applicable = {a.id for a in task.applicable_actions(s)}
        assert helpful <= applicable


def test_ff_handles_conditional_effects_of_joint_bar(reference) -> None:
    task = Task.from_files(resolve_domain("joint_bar_macro"), sorted(PROBLEMS.glob("*.pddl"))[0])
    ff = FF(task)
    optimum = len(bfs(task).plan)
    for s in random_states(task, 3, seed=2):
        hmax, hadd = reference_h(task, s)
        assert hmax <= ff(s) <= hadd
    assert 0 < ff(task.init) < INF and optimum > 0


def test_ff_is_infinite_exactly_on_relaxed_dead_ends() -> None:
    task = ipc_task("sokoban")
    ff = FF(task)
    # A goal atom no operator adds and the state lacks: the relaxed goal is unreachable.
    blocked = task.with_goal([*(task.atoms[i] for i in _ids(task.goal.pos)), ("at-goal-never", "x")])
    assert FF(blocked)(task.init) == INF and ff(task.init) < INF
    assert lazy_ff(blocked, time_limit=30).plan is None


@pytest.mark.parametrize("domain", DOMAINS)
def test_lazy_ff_returns_valid_plans(domain: str) -> None:
    for name in ("p01", "p02"):
        task = ipc_task(domain, name=name)
        plan = PLANNERS["ff"](task, time_limit=60).plan
        assert plan is not None and validate(task, [Step(a.name, a.args) for a in plan]).valid


def test_lazy_ff_plans_from_any_state() -> None:
    task = ipc_task("blocksworld", name="p03")
    mid = random_states(task, 7, seed=3)[-1]
    plan = lazy_ff(task, state=mid, time_limit=60).plan
    s = mid
    for a in plan:
        assert task.is_applicable(s, a)
        s = task.apply(s, a)
    assert task.is_goal(s)


def test_eliminating_redundant_actions_removes_a_detour_and_keeps_the_plan_valid() -> None:
    task = ipc_task("blocksworld", name="p02")
    plan = bfs(task, time_limit=60).plan
    assert eliminate_redundant(task, plan) == plan  # an optimal plan has nothing to drop
    # A detour before the plan starts: one action and the action that undoes it.
    s = task.init
    there, back = next((a, b) for a in task.applicable_actions(s) for b in task.applicable_actions(task.apply(s, a))
                       if task.apply(task.apply(s, a), b) == s)
    detour = [there, back, *plan]
    assert validate(task, [Step(a.name, a.args) for a in detour]).valid
    shorter = eliminate_redundant(task, detour)
    assert len(shorter) == len(plan)
    assert validate(task, [Step(a.name, a.args) for a in shorter]).valid


def test_eliminating_from_a_failing_plan_never_claims_the_goal() -> None:
    task = ipc_task("ferry")
    plan = lazy_ff(task, time_limit=60).plan
    out = eliminate_redundant(task, plan[:-1])
    s = task.init
    for a in out:
        s = task.apply(s, a)
    assert task.is_goal(s) == validate(task, [Step(a.name, a.args) for a in out]).valid
