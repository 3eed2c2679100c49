"""`teriyaki simulate`: many disturbed episodes, waiting times, replans, and the box plot (Figure 6)."""

from __future__ import annotations

import json
import random
import statistics
import sys
from dataclasses import asdict
from pathlib import Path

from tqdm import tqdm

from ..atomic import atomic_write_text
from ..domains import is_joint_bar, resolve_domain
from ..domains.family import problem_source
from ..domains.joint_bar import JointBarConfig
from ..pddl import Task, load_domain_text, load_problem_text
from ..plots import box_plot
from .simulated import Durations, SimulatedJointBar, SimulatedWorld
from .spem import Episode, run_episode


def simulate(domain_spec: str, episodes: int, planner, mode: str, disturbance_rate: float = 0.0,
             goal_change_rate: float = 0.0, seed: int = 0, durations: Durations | None = None,
             progress: bool = True, cold: bool = False, generator: str | None = None,
             params: dict | None = None, problem_texts: list[str] | None = None) -> list[Episode]:
    """`episodes` problems from the domain's generator (built-in family or plug-in), or from `problem_texts`
    (taken in turn: a pipeline's held-out tasks, any domain), each run on a simulated world; the joint_bar family
    gets the articulated-object simulator."""
    params = params or {}
    if problem_texts:
        domain = resolve_domain(domain_spec)
        problems = [problem_texts[i % len(problem_texts)] for i in range(episodes)]
    else:
        text, generate = problem_source(domain_spec, generator, params)
        domain = resolve_domain(domain_spec) if not params else load_domain_text(text, str(domain_spec))
        problems = generate(episodes, seed)
    out = []
    label = planner if isinstance(planner, str) else "model"
    for i, problem in enumerate(tqdm(problems, desc=f"simulate {label} {mode}", disable=not progress,
                                     file=sys.stderr)):
        task = Task(domain, load_problem_text(problem, domain, f"<episode {i}>"))
        goal = task.goal_literals()
        rng = random.Random(seed * 100_003 + i)
        if is_joint_bar(domain):
            cfg = JointBarConfig(**{k: v for k, v in params.items() if k in ("links", "step")})
            executor = SimulatedJointBar(task, goal, rng, disturbance_rate, goal_change_rate, durations, cfg)
        else:
            executor = SimulatedWorld(task, goal, rng, disturbance_rate, goal_change_rate, durations)
        out.append(run_episode(task, executor, planner, mode, cold=cold))
    return out


def summarize(episodes: list[Episode], label: str) -> dict:
    waits = [w for e in episodes for w in e.waits]
    first = [e.waits[0] for e in episodes if e.waits]
    n = max(1, len(episodes))
    return {
        "planner": label, "episodes": len(episodes),
        "success_pct": round(100.0 * sum(e.success for e in episodes) / n, 2),
        "loop_pct": round(100.0 * sum(e.failure == "loop" for e in episodes) / n, 2),
        "failure_pct": round(100.0 * sum(not e.success for e in episodes) / n, 2),
        "inapplicable_dispatched": sum(e.inapplicable_dispatched for e in episodes),
        "replans_mean": round(statistics.mean(e.replans for e in episodes), 3) if episodes else None,
        "wait_mean_s": round(statistics.mean(waits), 5) if waits else None,
        "wait_std_s": round(statistics.pstdev(waits), 5) if waits else None,
        "wait_median_s": round(statistics.median(waits), 5) if waits else None,
        "first_wait_mean_s": round(statistics.mean(first), 5) if first else None,
        "idle_mean_s": round(statistics.mean(e.idle for e in episodes), 5) if episodes else None,
        "actions_mean": round(statistics.mean(e.actions for e in episodes), 3) if episodes else None,
        "disturbances": sum(e.disturbances for e in episodes), "goal_changes": sum(e.goal_changes for e in episodes),
        "clock": "execution on a simulated clock; planner time is real",
    }


def write_report(path: str | Path, summaries: list[dict], runs: dict[str, list[Episode]],
                 plot: str | Path | None = None) -> None:
    """Summaries and episodes as JSON at `path`, and the waiting-time box plot at `plot` (default: beside it)."""
    path = Path(path)
    atomic_write_text(path, json.dumps({"summaries": summaries,
                                        "episodes": {k: [asdict(e) for e in v] for k, v in runs.items()}}) + "\n")
    waits = {k: [w for e in v for w in e.waits] for k, v in runs.items()}
    box_plot(Path(plot) if plot else path.with_suffix(".png"), waits,
             "waiting time before execution starts (s)")  # the paper's Figure 6
