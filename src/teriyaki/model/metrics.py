"""What every model family's training reports: planning validity on a set of problems (measured with the
validator's simulator) and the run's metrics.csv."""

from __future__ import annotations

import statistics
from pathlib import Path

from ..atomic import atomic_write_text
from ..pddl.plan import Step
from ..pddl.validate import validate
from .base import Planner


def planning_metrics(planner: Planner, pairs: list) -> dict:
    """Share of plans that are valid (every step applicable and the goal reached, checked again by the
    validator), mean plan length, and mean optimal length of the reference plans, on `pairs`."""
    valid, lengths, optimal = 0, [], []
    for p in pairs:
        stream = planner.plan(p.task)
        plan = list(stream)
        ok = validate(p.task, [Step(a.name, a.args) for a in plan]).valid and stream.summary.valid
        valid += ok
        if ok:
            lengths.append(len(plan))
            optimal.append(len(p.plan))
    n = max(1, len(pairs))
    return {"valid_pct": 100.0 * valid / n, "mean_steps": statistics.mean(lengths) if lengths else None,
            "mean_optimal_steps": statistics.mean(optimal) if optimal else None}


def write_metrics(path: Path, rows: list[dict], fields: list[str]) -> None:
    """metrics.csv of a training run (both model families), written atomically."""
    lines = [",".join(fields)]
    lines += [",".join("" if r.get(k) is None else str(r.get(k)) for k in fields) for r in rows]
    atomic_write_text(path, "\n".join(lines) + "\n")
