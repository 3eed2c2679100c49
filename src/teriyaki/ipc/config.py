"""`teriyaki learn`'s settings and their defaults (the CLI passes only what the user gave)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path


@dataclass
class LearnConfig:
    """What `teriyaki learn` does: teachers' time per task, the whole run's budget and the relational model's training
    settings."""

    dk: Path
    domain: Path
    tasks: list[Path]
    teacher_time: float = 20.0  # seconds per training task and teacher planner
    optimal_time: float = 0.0  # seconds for an optimal plan by bfs first (0: none; the pipeline's small tasks: 2)
    time_budget: float = 3600.0  # seconds for the whole learn run (teacher + training)
    epochs: int = 40
    hidden: int = 64
    iterations: int = 6
    batch_size: int = 32
    lr: float = 1e-3
    value_weight: float = 0.1
    workers: int = os.cpu_count() or 1
    seed: int = 0
    threads: int | None = None
    max_actions: int | None = 256  # applicable actions scored per training state (sampled softmax)
    teacher_share: float = 0.5  # of the time budget at most; the tasks not solved by then are left out
    # where at least this share of the solved tasks has optimal (bfs) labels, the rest go (learn._optimal_only)
    optimal_only: float = 0.8


# plan-task's defaults (the function's signature and the CLI both read these)
TIME_LIMIT = 1800.0  # seconds, the competition's
IMPROVE_TIME = 0.1  # share of the time limit for a second plan by ff from the initial state
PREFERRED_K = 0  # the policy's best actions per state that ff's third queue takes (0: none); see docs/hard_sizes.md
DEAD_ENDS = True  # whether the greedy policy skips successors the state equation proves dead (planners.deadends)
VALUE_QUEUE = False  # whether ff also keeps a queue ordered by the policy's value head; see docs/hard_sizes.md
# ff from where the policy stopped without lama-first's landmark queues (as every IPC 2023 row before issue 31), the
# restart from the initial state with them: a portfolio of the two (sokoban medium p01: 3.7 s without, no plan in
# 40 s with; visit-all 12x12 of the suite: no plan in 60 s without, 0.04 s with)
FALLBACK_LANDMARKS = False
# The restart from the initial state first runs ff with the landmark count's preferred operators in a boosted queue of
# their own, for this share of its time (depot p06 / p12 / p14: 1,544 / 665 / 178 expansions, no plan in 30 s without;
# blocksworld medium p01: 18,414 expansions instead of 2,166, so not for all of it)
RESTART_LM_PREFERRED = 0.25
# With the race, ff from where the policy stopped gets this share of the time left, then ff from the initial state with
# the landmark count's preferred operators the rest (plan_task._portfolio: the restart never came, as the rival runs
# to the limit; depot lost p06, p12, p14 and p20 of 22)
BESIDE_FIRST_SHARE = 0.5
