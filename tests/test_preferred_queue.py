"""The lazy ff search's third queue: preferred operators from outside the search (the learned policy's best actions)
and plan-task's --policy-preferred, which puts the relational policy there."""

from __future__ import annotations

import functools
import json
import random
import subprocess
import sys
from pathlib import Path

import pytest
from test_relaxed import IPC, ipc_task

from teriyaki.model.relational import RelationalPlanner, load_numpy_relational
from teriyaki.pddl.plan import Step, read_plan
from teriyaki.pddl.validate import validate
from teriyaki.planners.bfs import bfs
from teriyaki.planners.lazy import lazy_ff

DK = Path(__file__).resolve().parents[1] / "trained" / "ipc2023"


@functools.cache
def _optimal(domain: str, name: str) -> tuple:
    """bfs's plan (a shortest one), computed once for the tests below: ~8 s on blocksworld p05."""
    return tuple(bfs(ipc_task(domain, name=name)).plan)


@pytest.mark.parametrize("domain", ["blocksworld", "childsnack", "sokoban", "spanner"])
def test_an_empty_outside_source_changes_nothing(domain: str) -> None:
    """An empty third queue is skipped: the search is FD's two-queue lazy search, state for state."""
    task = ipc_task(domain, name="p05")
    plain = lazy_ff(task, time_limit=60)
    empty = lazy_ff(task, time_limit=60, preferred=lambda s, actions: ())
    assert (plain.plan, plain.expanded, plain.generated) == (empty.plan, empty.expanded, empty.generated)
    assert empty.stats["preferred_calls"] == plain.expanded


def test_a_perfect_outside_source_leads_the_search_and_a_bad_one_cannot_break_it() -> None:
    task = ipc_task("blocksworld", name="p05")
    optimal = _optimal("blocksworld", "p05")
    on_path = {}
    s = task.init
    for a in optimal:
        on_path[s] = a.id
        s = task.apply(s, a)
    plain = lazy_ff(task, time_limit=60)
    guided = lazy_ff(task, time_limit=60, preferred=lambda s, actions: {on_path[s]} if s in on_path else ())
    assert len(guided.plan) <= len(plain.plan) and guided.expanded <= plain.expanded
    rng = random.Random(0)
    noisy = lazy_ff(task, time_limit=60, preferred=lambda s, actions: {rng.choice(actions).id} if actions else ())
    for result in (guided, noisy):
        assert validate(task, [Step(a.name, a.args) for a in result.plan]).valid


def test_the_outside_source_keeps_to_its_share_of_the_time() -> None:
    task = ipc_task("floortile", name="p03")  # thousands of expansions
    calls = []
    result = lazy_ff(task, time_limit=60, preferred=lambda s, actions: calls.append(s) or (), preferred_share=0.0)
    assert len(calls) == 1 and result.stats["preferred_calls"] == 1  # asked once (0 s spent <= 0), then never


def test_the_policy_as_preferred_operators_through_plan_task(tmp_path: Path) -> None:
    """plan-task --policy-preferred 2 on a task the greedy policy does not solve alone: the ff fallback runs with
    the policy's queue, and the plan written is valid."""
    domain, task = IPC / "sokoban" / "domain.pddl", IPC / "sokoban" / "testing" / "easy" / "p01.pddl"
    if not task.exists():
        pytest.skip(f"IPC 2023 data not found at {IPC}")
    net, _ = load_numpy_relational(DK / "sokoban.dk")
    planner = RelationalPlanner(net)
    planner.preferred_k = 2
    t = ipc_task("sokoban")
    best = planner.search_options(t, "ff")["preferred"]
    actions = t.applicable_actions(t.init)
    assert 1 <= len(best(t.init, actions)) <= 2 and best(t.init, actions) <= {a.id for a in actions}
    assert planner.search_options(t, "bfs") == {}
    r = subprocess.run([sys.executable, "-m", "teriyaki.cli", "plan-task", str(DK / "sokoban.dk"), str(domain),
                        str(task), str(tmp_path / "plan"), "--time-limit", "60", "--policy-preferred", "2"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["solved"]
    plan = read_plan(tmp_path / "plan.1")
    assert validate(t, plan).valid


def test_a_value_queue_with_the_true_distance_leads_the_search_and_a_random_one_cannot_break_it() -> None:
    """The fourth queue, ordered by an outside value (lower is better): with the exact goal distance on the optimal
    path (and a large value off it) the search is no longer than without; with random values it stays valid."""
    task = ipc_task("blocksworld", name="p05")
    optimal = _optimal("blocksworld", "p05")
    distance, s = {}, task.init
    for i, a in enumerate(optimal):
        distance[s] = len(optimal) - i
        s = task.apply(s, a)
    distance[s] = 0
    plain = lazy_ff(task, time_limit=60)
    guided = lazy_ff(task, time_limit=60, value=lambda s: distance.get(s, 1000.0))
    assert guided.expanded <= plain.expanded and guided.stats["value_calls"] == guided.expanded
    rng = random.Random(0)
    noisy = lazy_ff(task, time_limit=60, value=lambda s: rng.random())
    for result in (guided, noisy):
        assert validate(task, [Step(a.name, a.args) for a in result.plan]).valid
    once = lazy_ff(ipc_task("floortile", name="p03"), time_limit=60, value=lambda s: 0.0, value_share=0.0)
    assert once.stats["value_calls"] == 1  # asked once (0 s spent <= 0), then never: its queue empties


def test_the_policy_value_queue_through_plan_task(tmp_path: Path) -> None:
    """plan-task --value-queue on a task the greedy policy does not solve alone writes a valid plan; the planner
    hands ff the value head as `value` (a float per state) only when asked."""
    domain, task = IPC / "sokoban" / "domain.pddl", IPC / "sokoban" / "testing" / "easy" / "p01.pddl"
    if not task.exists():
        pytest.skip(f"IPC 2023 data not found at {IPC}")
    net, _ = load_numpy_relational(DK / "sokoban.dk")
    planner = RelationalPlanner(net)
    t = ipc_task("sokoban")
    assert "value" not in planner.search_options(t, "ff")
    planner.value_queue = True
    assert isinstance(planner.search_options(t, "ff")["value"](t.init), float)
    r = subprocess.run([sys.executable, "-m", "teriyaki.cli", "plan-task", str(DK / "sokoban.dk"), str(domain),
                        str(task), str(tmp_path / "plan"), "--time-limit", "60", "--value-queue"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1])["solved"]
    assert validate(t, read_plan(tmp_path / "plan.1")).valid


def test_bucketed_open_lists_pop_in_the_order_of_one_entry_per_successor() -> None:
    """_Queues keeps one entry per expanded state and list; popped one action at a time, the order must be the one
    a heap of (key, tie, parent, action) per successor gives, in every list, boosted or not."""
    import heapq
    import itertools

    from teriyaki.planners.lazy import _next_queue, _Queues

    rng = random.Random(7)
    queues = _Queues(policy=True, landmarks=True, value=True)
    naive: list[list] = [[(0.0, 0, None, None)]] + [[] for _ in range(len(queues.lists) - 1)]
    tie = itertools.count(1)
    popped, expected = [], []
    for state in range(300):
        # pop from both with the same queue choice, then push a random state's successors into both
        queues.bonus = rng.choice([0, 0, 3])
        use = _next_queue(queues.lists, queues.bonus, queues.turn, queues.boosted)
        assert use == _next_queue(naive, queues.bonus, queues.turn, queues.boosted)
        expected.append(heapq.heappop(naive[use])[2:])
        popped.append(queues.pop())
        actions = [type("A", (), {"id": i})() for i in range(rng.randint(0, 6))]
        h, h_lm, v = rng.randint(0, 5), rng.randint(0, 5), rng.random()
        helpful = {a.id for a in actions if rng.random() < 0.4}
        liked = {a.id for a in actions if rng.random() < 0.3}
        queues.push_successors(state, actions, h, helpful, liked, h_lm, v)
        for a in actions:
            t = next(tie)
            heapq.heappush(naive[0], (h, t, state, a))
            if a.id in helpful:
                heapq.heappush(naive[1], (h, t, state, a))
                heapq.heappush(naive[queues.lm_preferred], (h_lm, t, state, a))
            if a.id in liked:
                heapq.heappush(naive[queues.policy], (h, t, state, a))
            heapq.heappush(naive[queues.value], (v, t, state, a))
            heapq.heappush(naive[queues.lm_all], (h_lm, t, state, a))
        if not queues:
            break
    assert popped == [tuple(e) for e in expected]
    assert len(popped) > 100


@pytest.mark.parametrize(("domain", "split"), [("miconic", "hard"), ("childsnack", "easy")])
def test_the_landmark_count_equals_the_size_of_its_future_set_in_both_ways_of_counting(domain: str,
                                                                                        split: str) -> None:
    """LandmarkCount.h counts without building the set `_future` returns (bit by bit for few lost landmarks,
    through numpy for many): on random walks, accepting landmarks as the search does, both must agree."""
    from test_relaxed import ipc_task

    from teriyaki.planners.landmarks import LandmarkCount

    task = ipc_task(domain, split)
    lm, rng = LandmarkCount(task), random.Random(3)
    many = 0
    for _ in range(4):
        state, acc = task.init, lm.accepted(None, task.init)
        for _ in range(150):
            facts = lm.relaxed.extend(state)
            lost = lm._lost(acc, facts, lm.goal & acc & ~facts)
            many += lost.bit_count() > lm._orders.WALK
            assert lm.h(acc, state) == lm._future(acc, facts).bit_count()
            actions = task.applicable_actions(state)
            if not actions:
                break
            state = task.apply(state, rng.choice(actions))
            acc = lm.accepted(acc, state)
    if domain == "miconic":
        assert many > 50  # the numpy way was taken
