"""The sequence model's training settings and their defaults (the CLI passes only what the user gave)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class TrainConfig:
    data: Path
    out: Path
    schedule: list[int] = field(default_factory=lambda: [500, 1000, 2000, 4000, 8000])
    init: Path | None = None
    epochs: float = 5.0  # per stage, over that stage's training subset
    seed: int = 0
    batch_size: int = 128
    lr: float = 3e-3
    # Small on purpose: on 2 CPU cores, epochs matter more than width. Measured on 1000 MACRO pairs in the
    # same 5 minutes: d=96, 3 layers, 12 epochs -> 95% free-valid; d=128, 4 layers, 6 epochs -> 13%.
    n_layer: int = 3
    n_head: int = 4
    n_embd: int = 96
    eval_n: int = 200  # validation problems planned after each snapshot
    mix: Path | None = None  # a second data set (e.g. the other domain) whose training pairs join every stage
    mix_n: int = 2000
    threads: int | None = None
    setting: str = "state-fed"  # or "open-loop" (the paper's), "open-loop-notes" (+ the model's own state notes)
