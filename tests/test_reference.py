"""Every Probe plan of the paper's test set is valid, on the reference domains and on ours;
corrupted plans are invalid for the right reason."""

from __future__ import annotations

import pytest
from conftest import REF_DOMAINS, probe_plans, problem_for

from teriyaki.domains import resolve_domain
from teriyaki.pddl import Task, load_domain
from teriyaki.pddl.plan import Step, read_plan
from teriyaki.pddl.validate import validate

EXPECTED_PLANS = {"macro": 988, "no_macro": 983}


@pytest.mark.parametrize("kind", ["macro", "no_macro"])
@pytest.mark.parametrize("source", ["reference", "builtin"])
def test_all_probe_plans_validate(reference, kind: str, source: str) -> None:
    domain = load_domain(REF_DOMAINS[kind]) if source == "reference" else resolve_domain(f"joint_bar_{kind}")
    plans = probe_plans(kind)
    assert len(plans) == EXPECTED_PLANS[kind]
    invalid = []
    for plan in plans:
        result = validate(Task.from_files(domain, problem_for(plan)), read_plan(plan))
        if not result.valid:
            invalid.append(f"{plan.name}: {result.failure}")
    assert invalid == []


def _first_plan(kind: str):
    plan = probe_plans(kind)[0]
    task = Task.from_files(resolve_domain(f"joint_bar_{kind}"), problem_for(plan))
    return task, read_plan(plan)


def test_changed_angle_argument(reference) -> None:
    task, plan = _first_plan("macro")
    i = next(k for k, s in enumerate(plan) if s.name == "decrease_angle_first_child")
    s = plan[i]
    bad = Step(s.name, s.args[:4] + ("angle270",) + s.args[5:], s.line)  # skips an angle step
    r = validate(task, plan[:i] + [bad] + plan[i + 1:])
    assert not r.valid and r.failure.kind == "precondition" and r.failure.step == i + 1
    assert r.failure.unsatisfied == [f"(angle-before angle270 {s.args[3]})"]


def test_dropped_step(reference) -> None:
    task, plan = _first_plan("macro")
    # dropping the first release leaves the grippers busy: the central grasp cannot happen
    r = validate(task, plan[1:])
    assert not r.valid and r.failure.step == 1 and r.failure.kind == "precondition"
    assert set(r.failure.unsatisfied) >= {"(free gleft)", "(free gright)"}


def test_dropped_last_step_misses_goal(reference) -> None:
    task, plan = _first_plan("macro")
    r = validate(task, plan[:-1])
    assert not r.valid and r.failure.kind == "goal" and r.failure.step is None
    assert r.failure.unsatisfied == ["(angle_joint angle345 joint3)"]


def test_swapped_grippers(reference) -> None:
    task, plan = _first_plan("macro")
    i = next(k for k, s in enumerate(plan) if s.name.startswith("decrease_angle"))
    s = plan[i]
    bad = Step(s.name, s.args[:-2] + (s.args[-1], s.args[-2]), s.line)
    r = validate(task, plan[:i] + [bad] + plan[i + 1:])
    assert not r.valid and r.failure.step == i + 1
    assert set(r.failure.unsatisfied) == {f"(grasp {s.args[-1]} {s.args[1]})", f"(grasp {s.args[-2]} {s.args[0]})"}


def test_unknown_action_object_and_arity(reference) -> None:
    task, plan = _first_plan("no_macro")
    r = validate(task, [Step("fly", ("link1",), 1)])
    assert r.failure.kind == "unknown-action" and "fly" in r.failure.message
    s = plan[0]
    r = validate(task, [Step(s.name, s.args[:-1], 1)])
    assert r.failure.kind == "arity"
    r = validate(task, [Step(s.name, s.args[:-1] + ("gmiddle",), 1)])
    assert r.failure.kind == "unknown-object" and "gmiddle" in r.failure.message
    r = validate(task, [Step(s.name, s.args[:-1] + ("link1",), 1)])
    assert r.failure.kind == "type"


def test_builtin_domains_ground_exactly_like_the_reference(reference) -> None:
    """Same ground actions with the same preconditions and (conditional) effects, atom by atom."""
    problem = problem_for(probe_plans("macro")[0])
    for kind in ("macro", "no_macro"):
        ours = Task.from_files(resolve_domain(f"joint_bar_{kind}"), problem)
        theirs = Task.from_files(load_domain(REF_DOMAINS[kind]), problem)
        assert _signature(ours) == _signature(theirs)


def _signature(task: Task) -> dict:
    def names(mask: int) -> frozenset:
        return frozenset(task.atoms[i] for i in range(mask.bit_length()) if mask >> i & 1)

    out = {}
    for a in task.actions:
        conds = frozenset((names(c.cond.pos), names(c.cond.neg), names(c.add), names(c.delete))
                          for c in a.cond_effects)
        out[str(a)] = (names(a.pre.pos), names(a.pre.neg), names(a.add), names(a.delete), conds)
    return out
