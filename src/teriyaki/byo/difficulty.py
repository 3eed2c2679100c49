"""How hard generated tasks are next to the user's example, and walk lengths that make them at least as hard.

Why: a random walk of 40 steps in a domain whose goal atoms rarely change reaches a state a few actions from where
it began (measured on untuned domains: held-out generated tasks of mean teacher cost 3.7 and 4.45 against the
examples' 19 and 14), and a policy trained on those fails the user's own task. So before generating, the pipeline
measures the example's teacher cost and a pilot batch's, and doubles the goal walks until the pilot's median cost
is at least the example's (`calibrate`), keeping the walks of the hardest pilot. The figures go to summary.json.
"""

from __future__ import annotations

import statistics
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from ..domains.walks import WalkGenerator, WalkSettings
from ..pddl import Task, TeriyakiError, load_domain, load_problem
from ..pddl.syntax import load_problem_text
from ..planners import PLANNERS, NoPlan, PlannerTimeout
from ..planners.postprocess import eliminate_redundant

PILOT = 8  # tasks per pilot batch
EXAMPLE_GOAL_SHARE = 1 / 3  # of the training tasks: the example's own goal from walked initial states
SOLVABLE_CHECK_S = 1.0  # ff's seconds to show such a task solvable (they are the example's size or a few times it)
ROUNDS = 3  # doublings of the goal walk at most
OPTIMAL_SHARE = 0.25  # of the seconds: an optimal plan first, as the teachers do (generated tasks are small)


def teacher_cost(task: Task, seconds: float) -> float | None:
    """The cost of the cheaper of an optimal plan (breadth-first, within a share of `seconds`) and ff's plan without
    its redundant actions (its length where the task has no metric); None if neither is found."""
    best = None
    for name, limit in (("bfs", OPTIMAL_SHARE * seconds), ("ff", seconds)):
        try:
            plan = PLANNERS[name](task, time_limit=limit).plan
        except (PlannerTimeout, NoPlan, TeriyakiError):
            continue
        if plan is None:
            continue
        if name == "bfs" and not (task.metric and len({a.cost for a in task.actions}) > 1):
            return _cost(task, plan)  # optimal in steps, and steps are costs here
        plan = eliminate_redundant(task, plan, time_limit=seconds)
        best = _cost(task, plan) if best is None else min(best, _cost(task, plan))
    return best


def _cost(task: Task, plan: list) -> float:
    return float(sum(a.cost for a in plan)) if task.metric else float(len(plan))


def object_count(task: Task) -> int:
    return len(task.problem.objects)


def calibrate(domain_file: Path, example: Path, settings: WalkSettings, seed: int,
              seconds: float) -> tuple[WalkSettings, dict]:
    """`settings` with goal walks doubled (at most `ROUNDS` times) until a pilot batch's median teacher cost is at
    least the example's, and the record of each round."""
    domain = load_domain(domain_file)
    example_task = Task(domain, load_problem(example, domain))
    target = teacher_cost(example_task, seconds)
    record: dict = {"example": str(example), "example_cost": target, "example_objects": object_count(example_task),
                    "rounds": []}
    if target is None:
        return settings, record
    for round_ in range(ROUNDS + 1):
        texts = WalkGenerator(domain_file, example, settings).generate_some(PILOT, seed + 104_729)
        costs = [c for c in (teacher_cost(Task(domain, load_problem_text(t, domain)), seconds) for t in texts)
                 if c is not None]
        median = statistics.median(costs) if costs else None
        record["rounds"].append({"goal_steps": list(settings.goal_steps), "pilot_costs": costs, "median": median})
        if median is None or median >= target or round_ == ROUNDS:
            break
        lo, hi = settings.goal_steps
        settings = replace(settings, goal_steps=(2 * lo, 2 * hi))
    # the first round of the highest median: longer walks that made tasks no harder only cost time
    rounds = [r for r in record["rounds"] if r["median"] is not None]
    if rounds:
        chosen = max(rounds, key=lambda r: r["median"])
        settings = replace(settings, goal_steps=tuple(chosen["goal_steps"]))
    record["goal_steps"] = list(settings.goal_steps)
    return settings, record


def distribution(values: list[float]) -> dict | None:
    """min, quartiles, max and mean of `values` (None where there are none)."""
    if not values:
        return None
    v = sorted(values)
    q = statistics.quantiles(v, n=4) if len(v) > 1 else [v[0]] * 3
    return {"n": len(v), "min": v[0], "q1": round(q[0], 2), "median": round(q[1], 2), "q3": round(q[2], 2),
            "max": v[-1], "mean": round(statistics.fmean(v), 2)}


def example_goal_tasks(domain_file: Path, sources: list[tuple[Path, WalkSettings]], n: int, seed: int,
                       say: Callable[[str], None]) -> list[str]:
    """About `n` training tasks with the examples' own goals from walked initial states (`WalkGenerator.example_goal`,
    shared out over `sources`), those that ff shows solvable within `SOLVABLE_CHECK_S`. Why: the walks' own goals
    rarely ask what the user asks (hanoi's tall tower: generated tasks of median cost 3 against the example's 7), and
    a policy trained on them failed the user's example (tyreworld) where the search solved it."""
    domain = load_domain(domain_file)
    share = [n // len(sources) + (i < n % len(sources)) for i in range(len(sources))]
    kept, dropped = [], 0
    for (example, settings), k in zip(sources, share):
        for text in WalkGenerator(domain_file, example, settings).example_goal(k, seed):
            try:
                plan = PLANNERS["ff"](Task(domain, load_problem_text(text, domain)), time_limit=SOLVABLE_CHECK_S).plan
            except (PlannerTimeout, NoPlan, TeriyakiError):
                plan = None
            if plan:
                kept.append(text)
            else:
                dropped += 1
    if dropped:
        say(f"{dropped} tasks with the example's goal left out: ff found no plan within {SOLVABLE_CHECK_S:g} s "
            "(a walk may spend what the goal needs)")
    return kept
