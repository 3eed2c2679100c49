"""Planning validity of a model on a set of problems, measured with the validator's simulator."""

from __future__ import annotations

import statistics

from ..pddl.plan import Step
from ..pddl.validate import validate
from .planner import NeuralPlanner


def planning_metrics(planner: NeuralPlanner, pairs: list) -> dict:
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
