"""Problem -> plan pairs read from a data set folder (`teriyaki dataset build`), for every model family."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from ..domains import domain_tag
from ..pddl import Task, TeriyakiError, load_domain
from ..pddl.plan import read_plan


@dataclass
class Pair:
    """One problem and its teacher plan (ground actions of `task`)."""

    id: str
    task: Task
    plan: list  # GroundActions


def load_pairs(data_dir: str | Path, split: str, limit: int | None = None) -> tuple[list[Pair], str]:
    """The first `limit` pairs of `split` (train, validation, test) and the domain's tag (MACRO, ...)."""
    data_dir = Path(data_dir)
    splits_file = data_dir / "splits.json"
    if not splits_file.exists():
        raise TeriyakiError(f"{data_dir}: not a data set (no splits.json; run `teriyaki dataset build`)")
    ids = json.loads(splits_file.read_text())[split][:limit]
    domain = load_domain(data_dir / "domain.pddl")
    pairs = []
    for pid in ids:
        task = Task.from_files(domain, data_dir / "problems" / f"{pid}.pddl")
        plan = [task.find_action(s.name, s.args) for s in read_plan(data_dir / "plans" / f"{pid}.plan")]
        pairs.append(Pair(pid, task, plan))
    return pairs, domain_tag(domain)
