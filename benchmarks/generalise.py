"""Generalisation: one relational model per domain, trained on small problems, planning larger ones,
side by side with the sequence model, gbfs, bfs (where it copes) and Fast Downward lama-first.

    python benchmarks/generalise.py --domain blocksworld --model src/teriyaki/model/shipped/relational/blocksworld
    python benchmarks/generalise.py --domain joint_bar_macro --exclude-fd
    python benchmarks/generalise.py --domain joint_bar_no_macro --exclude-fd
    python benchmarks/generalise.py --render          # docs/generalisation.md + plots from the JSON

Every size is a set of fresh problems from the domain's generator (seed 7000 + size, none equal to a
training problem of --train-data), except joint_bar's 4 links: the paper's 1000 shared test problems.
All plans are checked by the validator. Setting: state-fed (the engine gives the model the state
before each action). Results merge into reports/generalisation.json (one entry per domain, size and
planner), so an interrupted run is resumed by running it again. Times: one torch thread.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

from tqdm import tqdm  # noqa: E402

from teriyaki.atomic import atomic_write_json, atomic_write_text  # noqa: E402
from teriyaki.domains import blocksworld, joint_bar, resolve_domain  # noqa: E402
from teriyaki.model.shipped import load_planner, shipped_model, shipped_relational  # noqa: E402
from teriyaki.pddl import Task, TeriyakiError, load_problem_text  # noqa: E402
from teriyaki.pddl.plan import Step  # noqa: E402
from teriyaki.pddl.syntax import problem_files  # noqa: E402
from teriyaki.pddl.validate import validate  # noqa: E402
from teriyaki.planners import PLANNERS, NoPlan, PlannerTimeout  # noqa: E402

OUT = Path("docs")
RESULTS = Path("reports") / "generalisation.json"
SIZES = {"blocksworld": ["4-7", "10", "15", "20", "30"], "joint_bar_macro": ["4", "5", "6", "7", "8"],
         "joint_bar_no_macro": ["4", "5", "6", "7", "8"]}
REFERENCE = Path(os.environ.get("TERIYAKI_REFERENCE", "../shared/reference"))


def problems(domain: str, size: str, n: int, exclude: set[str]) -> list[tuple[str, str]]:
    if domain.startswith("joint_bar") and size == "4":  # the shared files serve both domains
        files = problem_files(REFERENCE / "test" / "problems")[:n]
        return [(f.name, f.read_text()) for f in files]
    lo, _, hi = size.partition("-")
    lo, hi = int(lo), int(hi or lo)
    seed = 7000 + hi
    texts = (blocksworld.generate(n + len(exclude), seed, min_blocks=lo, max_blocks=hi) if domain == "blocksworld"
             else joint_bar.generate_texts(n + 50, seed, links=lo))
    fresh = [t for t in texts if t not in exclude][:n]
    return [(f"{domain}_{size}_{i:03d}", t) for i, t in enumerate(fresh, 1)]


def run(planner: str, task: Task, model, timeout: float) -> dict:
    t0 = time.perf_counter()
    if planner in ("relational", "sequence"):
        try:
            stream = model.plan(task)
            plan = list(stream)
        except TeriyakiError as e:  # e.g. the sequence model meets an object it was not trained on
            return {"valid": False, "error": str(e).split(": ", 1)[-1][:120], "seconds": time.perf_counter() - t0}
        s = stream.summary
        ok = s.reached_goal and s.valid and validate(task, [Step(a.name, a.args) for a in plan]).valid
        greedy = ok and s.fallback_actions == 0 and getattr(s, "search_actions", 0) == 0
        return {"valid": ok, "steps": len(plan) if ok else None, "seconds": s.total_s,
                "first_action_s": s.first_action_s, "per_step_s": s.total_s / max(1, len(plan)),
                "no_fallback": ok and s.fallback_actions == 0, "greedy": greedy,
                "error": None if ok else (s.error or s.stop_reason)}
    name = "fd" if planner == "lama-first" else planner
    try:
        result = PLANNERS[name](task, time_limit=timeout)
    except (PlannerTimeout, NoPlan, TeriyakiError) as e:
        return {"valid": False, "error": str(e)[:120], "seconds": time.perf_counter() - t0}
    plan = result.plan or []
    ok = result.plan is not None and validate(task, [Step(a.name, a.args) for a in plan]).valid
    seconds = time.perf_counter() - t0
    return {"valid": ok, "steps": len(plan) if ok else None, "seconds": seconds, "first_action_s": seconds,
            "no_fallback": ok, "greedy": ok, "error": None if ok else "no plan"}


def summarise(outcomes: list[dict]) -> dict:
    n = max(1, len(outcomes))
    ok = [o for o in outcomes if o["valid"]]

    def med(key: str) -> float | None:
        values = [o[key] for o in ok if o.get(key) is not None]  # an empty plan has no first action
        return round(statistics.median(values), 4) if values else None

    return {"problems": len(outcomes), "valid_pct": round(100 * len(ok) / n, 1),
            "no_fallback_pct": round(100 * sum(o.get("no_fallback", False) for o in outcomes) / n, 1),
            "greedy_pct": round(100 * sum(o.get("greedy", False) for o in outcomes) / n, 1),
            "mean_steps": round(statistics.mean(o["steps"] for o in ok), 3) if ok else None,
            "t_median_s": med("seconds"), "first_action_median_s": med("first_action_s"),
            "per_step_median_s": round(statistics.median(o["per_step_s"] for o in ok), 5)
            if ok and "per_step_s" in ok[0] else None,
            "errors": sorted({o["error"] for o in outcomes if o.get("error")})[:3]}


def ratio(outcomes: list[dict], reference: list[dict]) -> float | None:
    """Sum of steps over the reference's, on the problems both solved."""
    pairs = [(o["steps"], r["steps"]) for o, r in zip(outcomes, reference) if o["valid"] and r["valid"]]
    return round(sum(a for a, _ in pairs) / sum(b for _, b in pairs), 4) if pairs else None


def bench(args: argparse.Namespace) -> None:
    domain_spec = args.domain
    domain = resolve_domain(domain_spec)
    exclude = {f.read_text() for d in args.train_data for f in problem_files(Path(d) / "problems")}
    rel = load_planner(domain_spec, domain, args.model or shipped_relational(domain_spec), fallback="gbfs")
    seq_path = args.sequence_model or shipped_model(domain_spec)
    seq = load_planner(domain_spec, domain, seq_path, fallback="bfs") if seq_path else None
    planners = ["relational", "sequence", "gbfs", "bfs", "lama-first"]
    planners = [p for p in planners if (not args.planners or p in args.planners)
                and not (p == "sequence" and seq is None) and not (p == "lama-first" and args.exclude_fd)]
    results = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    table = results.setdefault(domain_spec, {})
    gave_up: set[str] = set()
    for size in args.sizes or SIZES[domain_spec]:
        items = problems(domain_spec, size, args.n, exclude)
        tasks = [Task(domain, load_problem_text(text, domain, name)) for name, text in items]
        entry = table.setdefault(size, {})
        for planner in planners:
            if planner in entry and entry[planner].get("problems") == len(tasks) and not args.force:
                continue
            if planner in gave_up or (planner == "bfs" and size not in args.bfs_sizes):
                continue
            model = rel if planner == "relational" else seq
            outs = [run(planner, t, model, args.timeout)
                    for t in tqdm(tasks, desc=f"{domain_spec} {size} {planner}", file=sys.stderr)]
            entry[planner] = {**summarise(outs), "outcomes": outs}
            if not any(o["valid"] for o in outs):
                gave_up.add(planner)
            print(json.dumps({"domain": domain_spec, "size": size, "planner": planner,
                              **{k: v for k, v in entry[planner].items() if k != "outcomes"}}), flush=True)
            _save(domain_spec, table)
        for ref, key in (("bfs", "steps_over_optimal"), ("lama-first", "steps_over_lama-first"),
                         ("gbfs", "steps_over_gbfs")):
            for r in entry.values():
                if ref in entry:
                    r[key] = ratio(r["outcomes"], entry[ref]["outcomes"])
        _save(domain_spec, table)
    render()


def _save(domain_spec: str, table: dict) -> None:
    """This domain's table into the JSON as it is now on disk (a run for another domain may be writing it too)."""
    results = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    results[domain_spec] = table
    atomic_write_json(RESULTS, results)


COLS = [("planner", None), ("valid %", "valid_pct"), ("goal w/o fallback %", "no_fallback_pct"),
        ("greedy policy alone %", "greedy_pct"), ("mean steps", "mean_steps"),
        ("steps / optimal", "steps_over_optimal"),
        ("steps / lama-first", "steps_over_lama-first"), ("steps / gbfs", "steps_over_gbfs"),
        ("full plan median s", "t_median_s"), ("first action median s", "first_action_median_s"),
        ("time per action median ms", "per_step_median_s")]


def render() -> None:
    from teriyaki.plots import line_plot  # noqa: PLC0415

    results = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    lines = ["# Generalisation: trained small, planning large (generated by benchmarks/generalise.py)", "",
             "State-fed setting (the engine gives the model the state before each action). Relational model: "
             "greedy policy over the applicable actions, then value-guided search if the policy stalls, then "
             "the gbfs fallback; 'greedy policy alone' counts plans that needed neither. All plans validated.", ""]
    order = ["relational", "sequence", "gbfs", "bfs", "lama-first"]
    for domain_spec, table in results.items():
        sizes = [s for s in SIZES.get(domain_spec, []) if s in table] + sorted(set(table) - set(SIZES[domain_spec]))
        table = {s: {p: table[s][p] for p in sorted(table[s], key=order.index)} for s in sizes}
        lines += [f"## {domain_spec}", ""]
        for size in sizes:
            entry = table[size]
            cols = [c for c in COLS if c[1] is None or any(r.get(c[1]) is not None for r in entry.values())]
            lines += [f"### {size} {'blocks' if domain_spec == 'blocksworld' else 'links'} "
                      f"({max(r['problems'] for r in entry.values())} problems)", "",
                      "| " + " | ".join(c[0] for c in cols) + " |", "|" + "---|" * len(cols)]
            for planner, r in entry.items():
                cells = [planner] + [_cell(r.get(k), k) for _, k in cols[1:]]
                lines.append("| " + " | ".join(cells) + " |")
                if r.get("errors") and not r["valid_pct"]:
                    lines.append(f"| ↳ {r['errors'][0]} |" + " |" * (len(cols) - 1))
            lines.append("")
        planners = sorted({p for e in table.values() for p in e}, key=order.index)
        for key, label, log in [("valid_pct", "valid plans (%)", False), ("mean_steps", "mean plan length", False),
                                ("t_median_s", "full plan, median (s)", True)]:
            series = {p: [table[s].get(p, {}).get(key) for s in sizes] for p in planners}
            name = f"generalisation_{domain_spec}_{key}.png"
            line_plot(OUT / name, sizes, series, "problem size", label, log=log)
            lines += [f"![{label}]({name})", ""]
    curves = sample_efficiency()
    if curves:
        lines += ["## Sample efficiency", "", "| model | training pairs | valid % on its validation split |",
                  "|---|---|---|"]
        lines += [f"| {label} | {', '.join(map(str, xs))} | {', '.join(map(str, ys))} |"
                  for label, (xs, ys) in curves.items()]
        lines.append("")
    atomic_write_text(OUT / "generalisation_table.md", "\n".join(lines) + "\n")


# (label, metrics CSV written by `teriyaki train`, column): validity on the run's own validation split
CURVES = [("blocksworld relational, greedy alone (4-9 blocks)", "train_blocksworld_relational_curve_metrics.csv",
           "greedy_valid_pct"),
          ("blocksworld sequence, masked no fallback (4-7 blocks)", "train_blocksworld47_metrics.csv",
           "masked_no_fallback_valid_pct"),
          ("joint_bar relational, greedy alone (4+5 links)", "train_joint_bar_relational_metrics.csv",
           "greedy_valid_pct"),
          ("joint_bar sequence, masked no fallback (4 links)", "train_macro_metrics.csv",
           "masked_no_fallback_valid_pct")]


def sample_efficiency() -> dict[str, tuple[list[int], list[float]]]:
    import csv  # noqa: PLC0415

    from teriyaki.plots import xy_plot  # noqa: PLC0415

    curves = {}
    for label, name, key in CURVES:
        path = Path("reports") / name
        if path.exists():
            rows = list(csv.DictReader(path.open()))
            curves[label] = ([int(r["train_pairs"]) for r in rows], [float(r[key]) for r in rows])
    if curves:
        xy_plot(OUT / "generalisation_sample_efficiency.png", curves, "training pairs",
                "valid plans without fallback, validation split (%)", logx=True, ylim=(0, 102),
                dashed=("sequence",))
    return curves


def _cell(v, key: str) -> str:
    if v is None:
        return "—"
    if key == "per_step_median_s":
        return f"{1000 * v:.2f}"
    return str(v)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--domain", choices=list(SIZES))
    ap.add_argument("--model", help="relational model (default: the shipped one)")
    ap.add_argument("--sequence-model", help="sequence model (default: the shipped one, if any)")
    ap.add_argument("--train-data", nargs="*", default=[], help="data sets whose problems are excluded")
    ap.add_argument("--sizes", nargs="+")
    ap.add_argument("--bfs-sizes", nargs="*", default=["4-7", "4"], help="sizes where bfs is run")
    ap.add_argument("--n", type=int, default=50)
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds per problem for symbolic planners")
    ap.add_argument("--exclude-fd", action="store_true", help="skip lama-first (joint_bar MACRO never grounds)")
    ap.add_argument("--force", action="store_true", help="rerun entries already in the JSON")
    ap.add_argument("--planners", nargs="+", help="only these rows (e.g. relational after retraining it)")
    ap.add_argument("--render", action="store_true", help="only rewrite the markdown and plots")
    args = ap.parse_args()
    if args.render or not args.domain:
        render()
    else:
        bench(args)


if __name__ == "__main__":
    main()
