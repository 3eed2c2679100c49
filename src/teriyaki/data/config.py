"""`teriyaki dataset build`'s settings and their defaults (the CLI passes only what the user gave)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class BuildConfig:
    domain: str
    n: int
    out: Path
    seed: int = 1
    planner: str = "bfs"
    exclude: list[Path] = field(default_factory=list)
    workers: int = max(1, os.cpu_count() or 1)
    executor: str = "local"
    ray_address: str | None = None  # an existing Ray cluster (else RAY_ADDRESS, else a private local one)
    timeout: float | None = 60.0
    n_validation: int = 500
    n_test: int = 500
    generator: str | None = None  # FILE.py:FUNCTION or MODULE:FUNCTION; None: the built-in family's
    params: dict = field(default_factory=dict)  # keyword arguments of the generator (links=5, max_blocks=8, ...)
    problems: Path | None = None  # a folder of problem files to use instead of a generator

    def identity(self) -> dict:
        """The settings that define the data; a rerun in the same folder must match them."""
        return {"domain": str(self.domain), "seed": self.seed, "planner": self.planner, "generator": self.generator,
                "params": self.params, "problems": str(Path(self.problems).resolve()) if self.problems else None,
                "exclude": sorted(str(Path(p).resolve()) for p in self.exclude)}


# ------------------------------------------------------------------ driver
