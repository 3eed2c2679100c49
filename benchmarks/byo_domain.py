"""Bring-your-own-domain results: every planner on one data set's test split, against its teacher.

    python benchmarks/byo_domain.py --data data/blocksworld47 --model models/blocksworld47 --out docs/blocksworld.md

Rows: the model (masked with a gbfs fallback; masked without fallback; free), gbfs, Fast Downward
lama-first; `steps / teacher` compares with the data set's teacher plans (optimal for bfs / fd-opt).
A second table splits the model's free-generation validity by problem size (number of objects).
Prints one JSON line per row; writes the markdown table (and a JSON beside it).
"""

from __future__ import annotations

import argparse
import json
import statistics
from collections import defaultdict
from pathlib import Path

from teriyaki.atomic import atomic_write_json, atomic_write_text
from teriyaki.domains import resolve_domain
from teriyaki.eval.evaluate import problem_files, run_one, summarize
from teriyaki.model.shipped import load_planner
from teriyaki.pddl import Task
from teriyaki.planners.external import fast_downward_driver

COLUMNS = ["solver", "problems", "valid_pct", "reached_without_fallback_pct", "mean_steps", "mean_optimal_steps",
           "optimality_ratio", "t_median_s", "first_action_median_s"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--model", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--data-out", type=Path, default=Path("reports"), help="the rows as JSON (OUT's name, .json)")
    ap.add_argument("--limit", type=int)
    ap.add_argument("--fd-limit", type=int, default=50)
    args = ap.parse_args()
    domain = resolve_domain(args.data / "domain.pddl")
    files, reference, teacher = problem_files(data=args.data)
    tasks = [Task.from_files(domain, f) for f in files[: args.limit]]
    runs = {"model, masked + gbfs fallback": load_planner(str(args.data), domain, args.model, fallback="gbfs"),
            "model, masked, no fallback": load_planner(str(args.data), domain, args.model, fallback=None),
            "model, free (no mask, no fallback)": load_planner(str(args.data), domain, args.model, mask=False,
                                                               fallback=None),
            "gbfs": None}
    if fast_downward_driver() is not None:
        runs["Fast Downward lama-first"] = None
    rows, by_size = [], defaultdict(lambda: [0, 0])
    for label, neural in runs.items():
        kind = "model" if neural else ("fd" if label.startswith("Fast") else "gbfs")
        subset = tasks[: args.fd_limit] if kind == "fd" else tasks
        if neural is not None:
            list(neural.plan(subset[0]))  # untimed warm-up
        outcomes = []
        for t in subset:
            o = run_one(t, kind, neural, 60.0)
            o.optimal = reference.get(o.problem)
            outcomes.append(o)
            if label.startswith("model, free"):
                by_size[len(t.objects)][0] += o.valid
                by_size[len(t.objects)][1] += 1
        row = summarize(outcomes, label, str(args.data))
        rows.append(row)
        print(json.dumps({k: row[k] for k in COLUMNS}), flush=True)
    sizes = {n: round(100 * v / c, 1) for n, (v, c) in sorted(by_size.items())}
    lines = [f"Test split of `{args.data}` ({len(tasks)} problems; teacher: {teacher}; model: `{args.model}`).", "",
             "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join("" if r.get(k) is None else str(r.get(k)) for k in COLUMNS) + " |" for r in rows]
    lines += ["", "Free generation, valid % by number of objects: "
              + ", ".join(f"{n}: {v}" for n, v in sizes.items()),
              f"(mean teacher plan length {statistics.mean(reference.values()):.3f})", ""]
    atomic_write_text(args.out, "\n".join(lines))
    atomic_write_json(args.data_out / args.out.with_suffix(".json").name,
                      {"rows": rows, "free_valid_pct_by_objects": sizes})


if __name__ == "__main__":
    main()
