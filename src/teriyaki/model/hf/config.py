"""Fine-tuning settings for a Hugging Face causal LM and their defaults (the CLI passes only what the user gave)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass
class HFTrainConfig:
    base_model: Path
    data: list[Path]
    out: Path
    n: int | None = None  # training pairs (default: all)
    epochs: float = 3.0
    lr: float = 5e-5
    batch_size: int = 8
    lora: bool = False
    lora_rank: int = 8
    seed: int = 0
    threads: int | None = None
    device: str | None = None  # None: cuda if torch sees a GPU, else cpu
