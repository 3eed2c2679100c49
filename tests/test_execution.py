"""SPEM under disturbance: never dispatches an inapplicable action, always reaches the goal."""

from __future__ import annotations

import random

import pytest
import torch

from teriyaki.domains import resolve_domain
from teriyaki.domains.joint_bar import JointBarConfig, generate, problem_pddl
from teriyaki.execution.experiment import simulate, summarize
from teriyaki.execution.simulated import Durations, SimulatedJointBar
from teriyaki.execution.spem import run_episode
from teriyaki.model.pairs import Pair
from teriyaki.model.sequence.data import symbols_of
from teriyaki.model.sequence.gpt import GPT, GPTConfig
from teriyaki.model.sequence.planner import NeuralPlanner
from teriyaki.model.sequence.tokenizer import Tokenizer
from teriyaki.pddl import Task, load_problem_text


def episode_task(seed: int) -> tuple[Task, frozenset]:
    cfg = JointBarConfig()
    p = generate(1, seed, cfg)[0]
    domain = resolve_domain("joint_bar_macro")
    task = Task(domain, load_problem_text(problem_pddl(p, cfg), domain))
    return task, frozenset(("angle_joint", a, f"joint{j + 1}") for j, a in enumerate(p.goal))


def test_executor_disturbs_and_changes_goal() -> None:
    task, goal = episode_task(1)
    ex = SimulatedJointBar(task, goal, random.Random(0), disturbance_rate=5.0, goal_change_rate=5.0)
    before = ex.observe()
    ex.wait(1.0)
    assert ex.disturbances > 0 and ex.goal_changes > 0 and ex.now == 1.0
    assert ex.observe() != before


@pytest.mark.parametrize("mode", ["spem", "sense-plan-act"])
def test_heavy_disturbance_never_dispatches_inapplicable_actions(mode: str) -> None:
    episodes = simulate("joint_bar_macro", 15, "gbfs", mode, disturbance_rate=0.15, goal_change_rate=0.02, seed=3,
                        progress=False)
    s = summarize(episodes, mode)
    assert s["inapplicable_dispatched"] == 0
    assert s["success_pct"] == 100.0
    assert s["disturbances"] > 15 and s["replans_mean"] > 0.5  # the monitor really had work to do


def test_streaming_model_under_spem(tmp_path) -> None:
    """An untrained model (masked, with fallback) driven by SPEM under disturbance: safe and successful."""
    torch.manual_seed(0)
    task, goal = episode_task(2)
    tok = Tokenizer.build(symbols_of([Pair("x", task, [])]))
    model = GPT(GPTConfig(len(tok), block_size=96, n_layer=1, n_head=2, n_embd=32))
    planner = NeuralPlanner(model, tok, "MACRO", max_steps=2)  # untrained: 2 arbitrary steps, then bfs
    for i in range(4):
        task, goal = episode_task(10 + i)
        ex = SimulatedJointBar(task, goal, random.Random(i), disturbance_rate=0.1, goal_change_rate=0.02,
                               durations=Durations(default=1.0))
        ep = run_episode(task, ex, planner, "spem")
        assert ep.success and ep.inapplicable_dispatched == 0
        assert len(ep.waits) == ep.replans + 1


def test_naive_restart_mode_runs_and_reports() -> None:
    episodes = simulate("joint_bar_macro", 5, "bfs", "naive", seed=4, progress=False)
    s = summarize(episodes, "naive")
    assert s["inapplicable_dispatched"] == 0
    assert s["success_pct"] + s["failure_pct"] == 100.0
    # one (re)start per executed action: the robot waits for the planner before every single action
    assert all(len(e.waits) >= e.actions for e in episodes)


def test_unknown_mode() -> None:
    task, goal = episode_task(1)
    with pytest.raises(ValueError, match="unknown mode"):
        run_episode(task, SimulatedJointBar(task, goal, random.Random(0)), "bfs", "yolo")
