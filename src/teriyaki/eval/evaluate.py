"""`teriyaki evaluate`: run a planner on a folder of problems and report the paper's Table 2 metrics."""

from __future__ import annotations

import json
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from ..atomic import atomic_write_json, atomic_write_text
from ..pddl import Task, TeriyakiError
from ..pddl.plan import Step, read_plan
from ..pddl.syntax import problem_files as problem_files_in
from ..pddl.validate import validate
from ..planners import PLANNERS, NoPlan, PlannerTimeout


@dataclass
class Outcome:
    problem: str
    valid: bool
    steps: int | None
    optimal: int | None
    seconds: float
    first_action_s: float | None
    fallback_actions: int = 0
    model_actions: int = 0
    reached_without_fallback: bool = False
    all_applicable: bool = True
    error: str | None = None


def run_one(task: Task, planner: str, neural=None, time_limit: float | None = 60.0) -> Outcome:
    name = Path(task.problem.file or "?").name
    t0 = time.perf_counter()
    if planner == "model":
        stream = neural.plan(task)
        plan = list(stream)
        s = stream.summary
        ok = validate(task, [Step(a.name, a.args) for a in plan]).valid and s.valid
        return Outcome(name, ok, len(plan), None, s.total_s, s.first_action_s, s.fallback_actions, s.model_actions,
                       ok and s.fallback_actions == 0, s.valid, s.error)
    try:
        result = PLANNERS[planner](task, time_limit=time_limit)
    except (PlannerTimeout, NoPlan) as e:
        return Outcome(name, False, None, None, time.perf_counter() - t0, None, error=str(e))
    seconds = time.perf_counter() - t0
    plan = result.plan or []
    ok = result.plan is not None and validate(task, [Step(a.name, a.args) for a in plan]).valid
    # a symbolic planner delivers its whole plan at once: the first action comes with the last
    return Outcome(name, ok, len(plan) if ok else None, None, seconds, seconds, 0, 0, ok, ok)


def summarize(outcomes: list[Outcome], planner: str, domain: str) -> dict:
    n = len(outcomes)
    valid = [o for o in outcomes if o.valid]
    times = [o.seconds for o in outcomes]
    firsts = [o.first_action_s for o in outcomes if o.first_action_s is not None]
    gaps = [o.steps / o.optimal for o in valid if o.optimal]
    return {
        "solver": planner, "domain": domain, "problems": n,
        "valid_pct": round(100.0 * len(valid) / max(1, n), 2),
        "reached_without_fallback_pct": round(100.0 * sum(o.reached_without_fallback for o in outcomes) / max(1, n), 2),
        "all_actions_applicable_pct": round(100.0 * sum(o.all_applicable for o in outcomes) / max(1, n), 2),
        "mean_steps": round(statistics.mean(o.steps for o in valid), 3) if valid else None,
        "mean_optimal_steps": round(statistics.mean(o.optimal for o in valid if o.optimal is not None), 3)
        if any(o.optimal is not None for o in valid) else None,
        "optimality_ratio": round(sum(o.steps for o in valid if o.optimal) / max(1, sum(o.optimal for o in valid
                                                                                      if o.optimal)), 4)
        if gaps else None,
        "t_max_s": round(max(times), 4) if times else None,
        "t_avg_s": round(statistics.mean(times), 4) if times else None,
        "t_median_s": round(statistics.median(times), 4) if times else None,
        "t_std_s": round(statistics.pstdev(times), 4) if times else None,
        "first_action_median_s": round(statistics.median(firsts), 4) if firsts else None,
        "first_action_std_s": round(statistics.pstdev(firsts), 4) if firsts else None,
        "fallback_plans": sum(o.fallback_actions > 0 for o in outcomes),
        "fallback_actions": sum(o.fallback_actions for o in outcomes),
    }


TABLE_COLUMNS = [("solver", "solver"), ("domain", "domain"), ("valid %", "valid_pct"),
                 ("goal w/o fallback %", "reached_without_fallback_pct"), ("mean steps", "mean_steps"),
                 ("optimal steps", "mean_optimal_steps"), ("steps/optimal", "optimality_ratio"),
                 ("t_max s", "t_max_s"), ("t_avg s", "t_avg_s"), ("t_std s", "t_std_s"),
                 ("first action median s", "first_action_median_s"), ("first action std s", "first_action_std_s"),
                 ("fallback plans", "fallback_plans")]


def markdown_table(rows: list[dict]) -> str:
    head = "| " + " | ".join(c for c, _ in TABLE_COLUMNS) + " |"
    sep = "|" + "---|" * len(TABLE_COLUMNS)
    body = ["| " + " | ".join("" if r.get(k) is None else str(r.get(k)) for _, k in TABLE_COLUMNS) + " |"
            for r in rows]
    return "\n".join([head, sep, *body]) + "\n"


def problem_files(problems_dir: str | Path | None = None, data: str | Path | None = None,
                  split: str = "test") -> tuple[list[Path], dict[str, int], str | None]:
    """Problems to evaluate: a folder's `*.pddl`, or one split of a data set with its teacher's plan
    lengths as the reference (`bfs` / `fd-opt` teachers are optimal)."""
    if data is not None:
        data = Path(data)
        splits = data / "splits.json"
        if not splits.exists():
            raise TeriyakiError(f"{data}: not a data set (no splits.json)")
        ids = json.loads(splits.read_text()).get(split)
        if ids is None:
            raise TeriyakiError(f"{splits}: no split {split!r}")
        teacher = json.loads((data / "manifest.json").read_text()).get("planner")
        lengths = {f"{pid}.pddl": len(read_plan(data / "plans" / f"{pid}.plan")) for pid in ids}
        return [data / "problems" / f"{pid}.pddl" for pid in ids], lengths, teacher
    return problem_files_in(problems_dir), {}, None


OPTIMAL_TEACHERS = ("bfs", "fd-opt")


def evaluate(domain_spec: str, problems_dir: str | Path | None, planner: str, model_path: str | None = None,
             out: str | Path | None = None, limit: int | None = None, mask: bool = True, fallback: bool = True,
             optimal: bool = True, progress: bool = True, time_limit: float | None = 60.0,
             data: str | Path | None = None, split: str = "test", fallback_planner: str = "auto",
             open_loop: bool = False, model_options: dict | None = None) -> dict:
    """Table 2 metrics of one planner. Reference lengths: a data set's teacher plans when `data` is given,
    else bfs's optimum (`optimal=False` skips them). `model_options`: more of `load_planner`'s options
    (max_steps, search)."""
    from ..domains import resolve_domain  # noqa: PLC0415

    domain = resolve_domain(domain_spec) if data is None else resolve_domain(Path(data) / "domain.pddl")
    files, reference, teacher = problem_files(problems_dir, data, split)
    files = files[:limit]
    neural = None
    if planner == "model":
        from ..model.shipped import load_planner  # noqa: PLC0415

        neural = load_planner(domain_spec, domain, model_path, mask=mask,
                              fallback=fallback_planner if fallback else None, open_loop=open_loop,
                              **(model_options or {}))
    outcomes = []
    for f in tqdm(files, desc=f"evaluate {planner}", disable=not progress, file=sys.stderr):
        task = Task.from_files(domain, f)
        o = run_one(task, planner, neural, time_limit)
        if f.name in reference:
            o.optimal = reference[f.name]
        elif optimal:
            best = PLANNERS["bfs"](task).plan
            o.optimal = len(best) if best is not None else None
        outcomes.append(o)
    flags = "".join(f for f, on in ((" --open-loop", open_loop), (" --no-mask", not mask),
                                     (" --no-fallback", not fallback)) if on)
    label = planner if planner != "model" else "model" + flags
    summary = summarize(outcomes, label, str(domain_spec))
    summary["reference"] = (f"teacher {teacher}" + (" (optimal)" if teacher in OPTIMAL_TEACHERS else "")
                            if data is not None else ("bfs (optimal)" if optimal else None))
    if out is not None:
        out = Path(out)
        atomic_write_json(out / "summary.json", summary)
        atomic_write_text(out / "outcomes.jsonl", "".join(json.dumps(o.__dict__) + "\n" for o in outcomes))
        atomic_write_text(out / "table.md", markdown_table([summary]))
    return summary
