"""SPEM under injected faults: failing and timing-out actions, stale and corrupted sensor readings, a
planner that raises or hangs. The monitor must stop or recover by rule, dispatch no inapplicable
action, and say in the episode record what happened."""

from __future__ import annotations

import random

import pytest
from test_execution import episode_task

from teriyaki.execution.faults import FaultyExecutor, FaultyPlanner
from teriyaki.execution.simulated import Durations, SimulatedJointBar
from teriyaki.execution.spem import SENSE_TRIES, run_episode


def faulty_episode(seed: int, planner="gbfs", mode: str = "spem", **rates):
    task, goal = episode_task(seed)
    rng = random.Random(seed)
    world = SimulatedJointBar(task, goal, rng, disturbance_rate=0.05, durations=Durations(default=1.0))
    executor_rates = {k: rates.pop(k) for k in ("action_fail", "action_timeout", "stale", "corrupt") if k in rates}
    ex = FaultyExecutor(world, random.Random(seed + 1), **executor_rates)
    planner = FaultyPlanner(planner, random.Random(seed + 2), **rates) if rates else planner
    ep = run_episode(task, ex, planner, mode, planner_timeout=0.5)
    return ep, ex, planner


@pytest.mark.parametrize("fault, seen", [
    ({"action_fail": 0.3}, "action-failed"), ({"action_timeout": 0.3}, "action-timeout"),
    ({"stale": 0.3}, "stale"), ({"corrupt": 0.3}, "sensor-disagree"),
    ({"raise_rate": 0.4}, "planner-error"), ({"hang_rate": 0.3}, "planner-timeout")])
@pytest.mark.parametrize("mode", ["spem", "sense-plan-act"])
def test_each_fault_is_recovered_from_and_recorded(fault: dict, seen: str, mode: str) -> None:
    recorded, successes = 0, 0
    for seed in range(6):
        ep, ex, _ = faulty_episode(seed, mode=mode, **dict(fault))
        assert ex.inapplicable_dispatched == 0 and ep.inapplicable_dispatched == 0
        recorded += ep.faults.get(seen, 0)
        successes += ep.success
        assert ep.success or ep.failure in ("planner-failed", "sensor-unreliable", "too-many-faults", "action-limit")
    assert recorded > 0  # the faults really happened and were seen
    assert successes >= 4


def test_a_sensor_that_is_always_wrong_stops_the_episode_by_rule() -> None:
    ep, ex, _ = faulty_episode(1, corrupt=1.0)
    assert not ep.success and ep.failure == "sensor-unreliable" and ep.actions == 0
    assert ep.faults["sensor-disagree"] == SENSE_TRIES and ex.inapplicable_dispatched == 0


def test_a_planner_that_always_hangs_stops_the_episode_by_rule() -> None:
    ep, ex, planner = faulty_episode(2, hang_rate=1.0)
    assert not ep.success and ep.failure == "planner-failed" and ep.faults["planner-timeout"] == 5


def test_all_faults_at_once_never_dispatch_an_inapplicable_action() -> None:
    for seed in range(20):
        ep, ex, planner = faulty_episode(100 + seed, action_fail=0.1, action_timeout=0.1, stale=0.1, corrupt=0.1,
                                         raise_rate=0.1, hang_rate=0.05)
        assert ex.inapplicable_dispatched == 0
        assert ep.success or ep.failure is not None
