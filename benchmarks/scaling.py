"""Scaling: joint_bar MACRO with 4-8 links (and a 10 deg angle step), every planner, time and validity.

    python benchmarks/scaling.py --data-root DATA --model-root MODELS [--n 100] [--out docs]

Each size is a data set made by `teriyaki dataset build --links L` (or `--step 10`) under DATA
(`links5`, ..., `step10`; `links4` may point at any 4-link MACRO set) and a model under MODELS with
the same name (`links4` defaults to the shipped model). Planners run on the first `--n` test problems:
bfs (optimal) and Fast Downward only on a few, and not again at a size once they failed on all of them at
a smaller one; gbfs and the model (masked with a gbfs fallback, and free) on all. Prints one JSON line per
(size, planner), writes reports/scaling.json, and `scaling_table.md` and two plots into --out (docs).
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from teriyaki.atomic import atomic_write_json, atomic_write_text
from teriyaki.domains import resolve_domain
from teriyaki.eval.evaluate import problem_files, run_one
from teriyaki.model.shipped import load_planner
from teriyaki.pddl import Task
from teriyaki.plots import line_plot

SIZES = ["links4", "links5", "links6", "links7", "links8", "step10"]


def measure(outcomes: list, reference: dict[str, int]) -> dict:
    ok = [o for o in outcomes if o.valid]
    ref = sum(reference[o.problem] for o in ok)
    times = [o.seconds for o in outcomes]
    return {"problems": len(outcomes), "valid_pct": round(100 * len(ok) / max(1, len(outcomes)), 1),
            "mean_steps": round(statistics.mean(o.steps for o in ok), 3) if ok else None,
            "steps_over_teacher": round(sum(o.steps for o in ok) / ref, 4) if ok and ref else None,
            "t_median_s": round(statistics.median(times), 4) if times else None,
            "t_max_s": round(max(times), 4) if times else None,
            "first_action_median_s": round(statistics.median([o.first_action_s for o in ok if o.first_action_s]), 4)
            if ok else None}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data-root", type=Path, required=True)
    ap.add_argument("--model-root", type=Path, required=True)
    ap.add_argument("--sizes", nargs="+", default=SIZES)
    ap.add_argument("--n", type=int, default=100, help="test problems per size for gbfs and the model")
    ap.add_argument("--n-exact", type=int, default=5, help="test problems per size for bfs and Fast Downward")
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--out", type=Path, default=Path("docs"), help="tables and plots")
    ap.add_argument("--data-out", type=Path, default=Path("reports"), help="scaling.json")
    ap.add_argument("--gave-up", nargs="*", default=[], help="planners already known to fail at a smaller size "
                    "(from an earlier run): not tried again")
    args = ap.parse_args()
    rows, gave_up = [], set(args.gave_up)
    for size in args.sizes:
        data = args.data_root / size
        if not (data / "splits.json").exists():
            print(json.dumps({"size": size, "skipped": f"no data set at {data}"}))
            continue
        domain = resolve_domain(data / "domain.pddl")
        files, reference, teacher = problem_files(data=data)
        tasks = [Task.from_files(domain, f) for f in files[: args.n]]
        links = len([o for o in tasks[0].objects if o.startswith("link")])
        model_dir = args.model_root / size
        model = model_dir if (model_dir / "model.safetensors").exists() else None
        planners = {"bfs": None, "fd": None, "gbfs": None}
        if model is not None or size == "links4":
            planners["model"] = load_planner("joint_bar_macro", domain, model, mask=True, fallback="gbfs")
            planners["model-free"] = load_planner("joint_bar_macro", domain, model, mask=False, fallback=None)
        for name, neural in planners.items():
            exact = name in ("bfs", "fd")
            if name in gave_up:
                rows.append({"size": size, "links": links, "planner": name, "skipped": "failed at a smaller size"})
                print(json.dumps(rows[-1]))
                continue
            subset = tasks[: args.n_exact] if exact else tasks
            if neural is not None:
                list(neural.plan(subset[0]))  # untimed warm-up
            outcomes = [run_one(t, "model" if neural else name, neural, args.timeout) for t in subset]
            row = {"size": size, "links": links, "planner": name, "teacher": teacher, **measure(outcomes, reference)}
            rows.append(row)
            print(json.dumps(row), flush=True)
            if exact and row["valid_pct"] == 0:
                gave_up.add(name)
    args.out.mkdir(parents=True, exist_ok=True)
    previous = args.data_out / "scaling.json"
    if previous.exists():  # sizes measured by an earlier run and not re-run now are kept
        kept = [r for r in json.loads(previous.read_text())["rows"] if r["size"] not in args.sizes]
        rows = sorted(kept + rows, key=lambda r: SIZES.index(r["size"]) if r["size"] in SIZES else len(SIZES))
    args.data_out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(args.data_out / "scaling.json", {"rows": rows, "timeout_s": args.timeout})
    args.sizes = list(dict.fromkeys([*SIZES, *args.sizes]))
    chain = [s for s in args.sizes if s.startswith("links")]
    by = {(r["size"], r["planner"]): r for r in rows}
    names = ["bfs", "fd", "gbfs", "model", "model-free"]
    xs = [int(s[5:]) for s in chain]
    line_plot(args.out / "scaling_time.png", xs,
              {p: [by.get((s, p), {}).get("t_median_s") if by.get((s, p), {}).get("valid_pct") else None
                   for s in chain] for p in names}, "links", "median time per plan (s)", log=True)
    line_plot(args.out / "scaling_validity.png", xs,
              {p: [by.get((s, p), {}).get("valid_pct") for s in chain] for p in names}, "links",
              f"valid plans within {args.timeout:g} s (%)")
    head = ("| size | planner | problems | valid % | mean steps | steps / teacher | t_median s | t_max s "
            "| first action s |")
    lines = [head, "|" + "---|" * 9]
    for r in rows:
        if "skipped" in r:
            lines.append(f"| {r['size']} | {r['planner']} | skipped: {r['skipped']} |||||||")
            continue
        lines.append("| " + " | ".join(str(r.get(k, "")) if r.get(k) is not None else "" for k in
                                       ("size", "planner", "problems", "valid_pct", "mean_steps", "steps_over_teacher",
                                        "t_median_s", "t_max_s", "first_action_median_s")) + " |")
    atomic_write_text(args.out / "scaling_table.md", "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
