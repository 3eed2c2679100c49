"""The relational model's training settings and their defaults (the CLI passes only what the user gave)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class RelationalTrainConfig:
    data: list[Path]
    out: Path
    schedule: list[int] = field(default_factory=lambda: [500, 1000, 2000])
    init: Path | None = None
    epochs: float = 10.0  # per stage, over that stage's samples
    seed: int = 0
    batch_size: int = 32
    lr: float = 1e-3
    hidden: int = 64
    iterations: int = 6
    value_weight: float = 0.1
    eval_n: int = 100
    threads: int | None = None
    optimal_labels: bool = False  # every optimal action of a state is a right answer (labels.optimal_labels)
    label_time_limit: float = 10.0  # seconds of breadth-first search per pair for those labels
