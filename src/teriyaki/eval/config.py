"""`teriyaki report`'s rows and settings, with their defaults (the CLI passes only what the user gave)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

DOMAINS = ("joint_bar_macro", "joint_bar_no_macro")
# every row by default: the sequence model state-fed and open-loop (the paper's setting), masked and free, the
# relational model, and the symbolic planners
PLANNERS = ("model", "model-free", "open-loop", "open-loop-free", "relational", "bfs", "gbfs", "ff", "fd")
CHOICES = PLANNERS


@dataclass
class ReportConfig:
    problems: Path
    out: Path
    planners: tuple[str, ...] = PLANNERS
    domains: tuple[str, ...] = DOMAINS
    limit: int | None = None
    fd_limit: int = 5  # Fast Downward needs 15 s per NO-MACRO problem and cannot ground MACRO: a sample
    fd_timeout: float = 30.0
    models: dict[str, Path] = field(default_factory=dict)  # domain -> model folder (default: shipped)
    curves: dict[str, Path] = field(default_factory=dict)  # label -> training metrics.csv (Figure 4)
    data_out: Path | None = None  # where results.json goes (None: beside results.md, in `out`)
