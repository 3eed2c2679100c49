"""Optimal labels for the relational policy: every action that stays on a shortest path, and the loss over them."""

from __future__ import annotations

import math

import pytest
import torch

from teriyaki.domains import blocksworld, joint_bar, resolve_domain
from teriyaki.model.pairs import Pair
from teriyaki.model.relational.graph import Vocabulary, collate
from teriyaki.model.relational.labels import LabelCache, optimal_labels
from teriyaki.model.relational.network import RelationalConfig, RelationalNet
from teriyaki.model.relational.train import batch_losses, samples_of
from teriyaki.pddl import Task, load_problem_text
from teriyaki.planners import bfs
from teriyaki.planners.bfs import optimal_actions


def _tasks(domain_name: str, texts: list[str]) -> list[Task]:
    d = resolve_domain(domain_name)
    return [Task(d, load_problem_text(t, d)) for t in texts]


def _distance(task: Task, state: int) -> int:
    plan = bfs(task, state).plan
    assert plan is not None
    return len(plan)


@pytest.mark.parametrize("domain_name,texts", [
    ("blocksworld", blocksworld.generate(6, 11, min_blocks=3, max_blocks=5)),
    ("joint_bar_no_macro", joint_bar.generate_texts(3, 12, links=3)),
])
def test_every_listed_action_is_optimal_and_every_other_is_not(domain_name: str, texts: list[str]) -> None:
    for task in _tasks(domain_name, texts):
        plan, choices = optimal_actions(task)
        assert plan == bfs(task).plan  # the canonical plan is bfs's own
        s = task.init
        for k, (a, good) in enumerate(zip(plan, choices)):
            assert good[0] is a
            left = len(plan) - k
            for b in task.applicable_actions(s):
                optimal = _distance(task, task.apply(s, b)) == left - 1
                assert optimal == (b in good), (b.name, b.args)
            s = task.apply(s, a)
        assert task.is_goal(s)


def test_labels_relabel_a_longer_teacher_plan_and_keep_it_when_the_search_runs_out() -> None:
    task = _tasks("blocksworld", blocksworld.generate(1, 5, min_blocks=4, max_blocks=4))[0]
    best = bfs(task).plan
    assert best
    # A longer valid teacher plan: the optimal plan with a detour (pick up and put back the first block) in front.
    detour = next(a for a in task.applicable_actions(task.init) if a.name.startswith(("pick", "unstack")))
    back = [b for b in task.applicable_actions(task.apply(task.init, detour))
            if task.apply(task.apply(task.init, detour), b) == task.init]
    longer = Pair("p", task, [detour, back[0], *best])
    labels, stats = optimal_labels([longer], workers=1)
    assert labels[0].plan == best and stats["relabelled"] == 1 and stats["teacher_longer"] == 1
    kept, stats = optimal_labels([longer], time_limit=1e-9, workers=1)
    assert kept[0].plan == longer.plan and kept[0].choices is None and stats["kept_teacher"] == 1


def test_forked_workers_give_the_same_labels() -> None:
    tasks = _tasks("blocksworld", blocksworld.generate(10, 21, min_blocks=3, max_blocks=5))
    pairs = [Pair(str(i), t, bfs(t).plan) for i, t in enumerate(tasks)]
    one, _ = optimal_labels(pairs, workers=1)
    two, _ = optimal_labels(pairs, workers=2)
    assert [(x.plan, x.choices) for x in one] == [(x.plan, x.choices) for x in two]


def test_loss_is_minus_log_of_the_right_actions_probability() -> None:
    torch.manual_seed(0)
    tasks = _tasks("blocksworld", blocksworld.generate(4, 31, min_blocks=4, max_blocks=5))
    pairs = [Pair(str(i), t, bfs(t).plan) for i, t in enumerate(tasks)]
    labels, _ = optimal_labels(pairs, workers=1)
    net = RelationalNet(Vocabulary.of_domain(tasks[0].domain), RelationalConfig(16, 2))
    samples = [x for x in samples_of(pairs, net.vocab, labels=labels) if x.target >= 0]
    assert any(len(x.right) > 1 for x in samples)  # some state has several optimal actions
    policy, _, correct, count = batch_losses(net, samples)
    expected, hits = 0.0, 0
    for x in samples:  # one state at a time, by the textbook formula
        _, _, c, _ = batch_losses(net, [x])
        hits += c
        b = collate([x.graph], [x.actions])
        h, ctx = net.embed(b)
        p = torch.softmax(net.action_scores(b, h, ctx), 0)
        right = list(x.right or (x.target,))
        expected += -math.log(float(p[right].sum().detach()))
    assert count == len(samples) and correct == hits
    assert policy.detach().item() == pytest.approx(expected / len(samples), rel=1e-4)


def test_labels_are_cached_beside_the_data_and_reused(tmp_path) -> None:
    tasks = _tasks("blocksworld", blocksworld.generate(6, 41, min_blocks=3, max_blocks=5))
    pairs = [Pair(str(i), t, bfs(t).plan) for i, t in enumerate(tasks)]
    text = tasks[0].domain.text
    first, stats = optimal_labels(pairs, workers=1, caches=[LabelCache(tmp_path, text)] * len(pairs))
    assert stats["from_cache"] == 0 and (tmp_path / LabelCache.FILE).exists()
    again, stats = optimal_labels(pairs, workers=1, caches=[LabelCache(tmp_path, text)] * len(pairs))
    assert stats["from_cache"] == len(pairs) and stats["relabelled"] == len(pairs)
    assert [(x.plan, x.choices) for x in again] == [(x.plan, x.choices) for x in first]
    # another domain text, or a damaged file: searched again, not trusted
    _, stats = optimal_labels(pairs, workers=1, caches=[LabelCache(tmp_path, text + " ")] * len(pairs))
    assert stats["from_cache"] == 0
    (tmp_path / LabelCache.FILE).write_text("{not json")
    _, stats = optimal_labels(pairs, workers=1, caches=[LabelCache(tmp_path, text)] * len(pairs))
    assert stats["from_cache"] == 0
    # a search that ran out of time is reused for the same limit, searched again with a longer one
    cache = LabelCache(tmp_path / "t", text)
    _, stats = optimal_labels(pairs[:1], time_limit=1e-9, workers=1, caches=[cache])
    assert stats["kept_teacher"] == 1
    _, stats = optimal_labels(pairs[:1], time_limit=1e-9, workers=1, caches=[LabelCache(tmp_path / "t", text)])
    assert stats["from_cache"] == 1 and stats["kept_teacher"] == 1
    _, stats = optimal_labels(pairs[:1], time_limit=10, workers=1, caches=[LabelCache(tmp_path / "t", text)])
    assert stats["from_cache"] == 0 and stats["relabelled"] == 1
