"""plan-task's pace check: a greedy policy too slow to finish before the deadline hands the time to the fallback
after a few steps, and one that is fast enough, or has no deadline, keeps going (the relational stream)."""

from __future__ import annotations

import time
from pathlib import Path

from test_relaxed import ipc_task

from teriyaki.model.relational import RelationalPlanner, load_numpy_relational
from teriyaki.model.relational.planner import PACE_STEPS
from teriyaki.pddl.plan import Step
from teriyaki.pddl.validate import validate
from teriyaki.planners.compiled_ff import make_ff

DK = Path(__file__).resolve().parents[1] / "trained" / "ipc2023"


def _planner(slow_s: float, deadline_s: float | None) -> RelationalPlanner:
    """The blocksworld policy with `slow_s` of sleep added to each greedy step, ff as the fallback."""
    net, _ = load_numpy_relational(DK / "blocksworld.dk")
    planner = RelationalPlanner(net, fallback="ff", search=True, fallback_time_limit=60.0)
    choose = planner.choose

    def slow_choose(*args, **kw):
        time.sleep(slow_s)
        return choose(*args, **kw)

    planner.choose = slow_choose
    if deadline_s is not None:
        planner.deadline = time.perf_counter() + deadline_s
        planner.policy_deadline = time.perf_counter() + 0.9 * deadline_s  # the pace check, not this, decides
    return planner


def test_a_policy_too_slow_for_the_deadline_hands_over_at_once() -> None:
    task = ipc_task("blocksworld", split="medium", name="p01")
    assert make_ff(task)(task.init) >= 10  # so 0.5 s a step cannot fit 10 steps into what is left of 6 s
    stream = _planner(slow_s=0.5, deadline_s=6.0).plan(task)
    plan = list(stream)
    s = stream.summary
    assert s.stop_reason == "policy-pace" and s.model_actions == PACE_STEPS + 1 and s.search_actions == 0
    assert s.reached_goal and s.fallback_actions > 0
    assert validate(task, [Step(a.name, a.args) for a in plan]).valid


def test_a_policy_that_keeps_pace_or_has_no_deadline_goes_on_alone() -> None:
    task = ipc_task("blocksworld", split="medium", name="p01")
    for planner in (_planner(slow_s=0.0, deadline_s=600.0), _planner(slow_s=0.0, deadline_s=None)):
        stream = planner.plan(task)
        list(stream)
        assert stream.summary.greedy and stream.summary.model_actions > PACE_STEPS + 1


def test_the_ff_kernel_is_built_once_per_task() -> None:
    task = ipc_task("blocksworld", split="medium", name="p01")
    assert make_ff(task) is make_ff(task)
    assert make_ff(ipc_task("blocksworld", split="medium", name="p01")) is not make_ff(task)
