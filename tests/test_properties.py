"""Property-based tests of THE simulator against an independent reference interpreter
(`pddl_reference.py`): random action sequences from random states of joint_bar and of the ten IPC 2023
domains. At every state the engine's applicable actions are exactly the reference's, every successor is
the reference's, the goal test agrees, and a plan written to IPC format reads back to the same actions.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from conftest import PROBLEMS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pddl_reference import Reference

from teriyaki.domains import resolve_domain
from teriyaki.pddl import Task
from teriyaki.pddl.plan import parse_plan, write_plan

IPC = Path(os.environ.get("TERIYAKI_IPC2023", Path(__file__).resolve().parents[2] / "shared" / "ipc2023-learning"))
IPC_DOMAINS = ["blocksworld", "childsnack", "ferry", "floortile", "miconic", "rovers", "satellite", "sokoban",
               "spanner", "transport"]
EXAMPLES = int(os.environ.get("TERIYAKI_PROPERTY_EXAMPLES", "12"))  # per domain; raise for a nightly run

_tasks: dict[str, tuple[Task, Reference]] = {}


def task_and_reference(name: str) -> tuple[Task, Reference]:
    if name not in _tasks:
        if name.startswith("joint_bar"):
            problems = sorted(PROBLEMS.glob("*.pddl"))
            if not problems:
                pytest.skip(f"reference problems not found at {PROBLEMS}")
            task = Task.from_files(resolve_domain(name), problems[0])
        else:
            if not IPC.is_dir():
                pytest.skip(f"IPC 2023 data not found at {IPC}")
            # the smallest training task: the reference enumerates every typed binding
            task = Task.from_files(IPC / name / "domain.pddl", IPC / name / "training" / "easy" / "p01.pddl")
        _tasks[name] = task, Reference(task.domain, task.problem)
    return _tasks[name]


def fluents(task: Task, facts: frozenset) -> set:
    return {f for f in facts if f[0] not in task.static_predicates}


def check_walk(name: str, choices: list[int]) -> None:
    task, ref = task_and_reference(name)
    state, facts = task.init, ref.init
    assert set(task.facts(state)) == fluents(task, facts)
    plan = []
    for c in choices:
        ours = task.applicable_actions(state)
        assert {(a.name, a.args) for a in ours} == ref.applicable_actions(facts)
        assert task.is_goal(state) == ref.is_goal(facts)
        if not ours:
            break
        a = ours[c % len(ours)]
        assert task.is_applicable(state, a)
        state, facts = task.apply(state, a), ref.apply(task.domain.actions[a.name], a.args, facts)
        assert set(task.facts(state)) == fluents(task, facts), f"after {a}"
        plan.append(a)
    # plan write -> read round trip
    out = Path(os.environ.get("TMPDIR", "/tmp")) / f"teriyaki-prop-{os.getpid()}.plan"
    write_plan(out, plan)
    assert [(s.name, s.args) for s in parse_plan(out.read_text())] == [(a.name, a.args) for a in plan]
    out.unlink()


WALKS = st.lists(st.integers(min_value=0, max_value=10**6), min_size=1, max_size=25)
SETTINGS = settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


@pytest.mark.parametrize("name", IPC_DOMAINS)
@SETTINGS
@given(choices=WALKS)
def test_ipc_domains_agree_with_the_reference_interpreter(name: str, choices: list[int]) -> None:
    check_walk(name, choices)


@pytest.mark.parametrize("name", ["joint_bar_no_macro", "joint_bar_macro"])
@SETTINGS
@given(choices=st.lists(st.integers(min_value=0, max_value=10**6), min_size=1, max_size=8))
def test_joint_bar_conditional_effects_agree_with_the_reference_interpreter(name: str, choices: list[int]) -> None:
    check_walk(name, choices)
