"""A/B of two code versions of `plan-task` on a 1-in-4 sample of the competition benchmark (IPC 2023 learning
track: every 8th easy and medium task, every 12th hard one, all ten domains; 109 tasks), each task one process
under benchmarks/ipc2023.py's `plan_one` at 60 s, with the committed domain knowledge.

    python benchmarks/ipc2023_ab.py run LABEL PYTHONPATH [--only FILE]   # rows to reports/ipc2023_ab/LABEL.jsonl
    python benchmarks/ipc2023_ab.py summary A B                          # side by side, with the competition rows

LABEL's code is the `src` folder named by PYTHONPATH (a git worktree of the commit to measure, with its C
extensions built: `python setup.py build_ext --inplace`; a commit before issue 31 also needs the `pddl` 0.5.1
library and lark on that path). Run the two versions at the same time, one per core, so that both see the same
machine. Resumable: a task already in LABEL's file is skipped.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from ipc2023 import DOMAINS, IPC, load_results, plan_one  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "reports" / "ipc2023_ab"
COMPETITION = ROOT / "reports" / "ipc2023_competition.jsonl"


def sample() -> list[tuple[str, Path]]:
    """Every 8th easy and medium task and every 12th hard one, interleaved across domains and splits."""
    tasks = []
    for d in DOMAINS:
        for split, every in (("easy", 8), ("medium", 8), ("hard", 12)):
            ts = sorted((IPC / d / "testing" / split).glob("p*.pddl"))[::every]
            tasks += [(i, d, t) for i, t in enumerate(ts)]
    tasks.sort(key=lambda x: (x[0], x[2].parent.name, DOMAINS.index(x[1])))
    return [(d, t) for _, d, t in tasks]


def rows(label: str) -> dict[str, dict]:
    return {r["task"]: r for r in load_results(OUT / f"{label}.jsonl")}


def run(label: str, pythonpath: str, only: Path | None) -> None:
    os.environ["PYTHONPATH"] = pythonpath  # plan_one's processes import this code
    OUT.mkdir(parents=True, exist_ok=True)
    wanted = set(only.read_text().split()) if only else None
    done = rows(label)
    for d, t in sample():
        name = str(t.relative_to(IPC))
        if name in done or (wanted is not None and name not in wanted):
            continue
        row = {**plan_one(d, t, "teriyaki", 60.0, 8.0), "label": label}
        with (OUT / f"{label}.jsonl").open("a") as f:
            f.write(json.dumps(row) + "\n")


def summary(a: str, b: str) -> None:
    ra, rb = rows(a), rows(b)
    # the newest row per task counts, as in the competition benchmark's table
    comp = {r["task"]: r for r in load_results(COMPETITION, newest=True) if r["planner"] == "teriyaki"}
    both = sorted(set(ra) & set(rb))
    print(f"tasks in both: {len(both)}")
    for split in ("easy", "medium", "hard", None):
        ts = [t for t in both if split is None or f"/{split}/" in t]
        in_rows = sum(bool(comp.get(t, {}).get("solved")) for t in ts)
        print(f"{split or 'all':>6}: {len(ts)} tasks, {a} {sum(ra[t]['solved'] for t in ts)}, "
              f"{b} {sum(rb[t]['solved'] for t in ts)}, competition rows {in_rows}")
    solved = [t for t in both if ra[t]["solved"] and rb[t]["solved"]]
    if solved:
        fa, fb = [ra[t]["first_plan_s"] for t in solved], [rb[t]["first_plan_s"] for t in solved]
        print(f"solved by both: {len(solved)}; first plan median {statistics.median(fa):.2f} / "
              f"{statistics.median(fb):.2f} s, sum {sum(fa):.1f} / {sum(fb):.1f} s")
    for t in both:
        x, y = ra[t], rb[t]
        if x["solved"] != y["solved"] or (x["solved"] and abs(x["first_plan_s"] - y["first_plan_s"]) > 5):
            show = [r["first_plan_s"] if r["solved"] else "no plan" for r in (x, y)]
            print(f"  {t}: {a} {show[0]}, {b} {show[1]} (row: {comp.get(t, {}).get('first_plan_s', 'no plan')})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="kind", required=True)
    r = sub.add_parser("run")
    r.add_argument("label")
    r.add_argument("pythonpath")
    r.add_argument("--only", type=Path, default=None, help="a file of task names (domain/testing/split/pNN.pddl)")
    s = sub.add_parser("summary")
    s.add_argument("a")
    s.add_argument("b")
    args = ap.parse_args()
    if args.kind == "run":
        run(args.label, args.pythonpath, args.only)
    else:
        summary(args.a, args.b)


if __name__ == "__main__":
    main()
