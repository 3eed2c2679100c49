"""Neural planner latency on the paper's test problems, side by side with the targets (issue: neural planner).

    python benchmarks/bench_model.py [--domain joint_bar_macro] [--model DIR] [--limit 200] [--threads 1]
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import torch

from teriyaki.domains import resolve_domain
from teriyaki.model.shipped import load_planner
from teriyaki.pddl import Task


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--reference", type=Path, default=Path(__file__).resolve().parents[2] / "shared" / "reference")
    ap.add_argument("--domain", default="joint_bar_macro")
    ap.add_argument("--model")
    ap.add_argument("--limit", type=int, default=200)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    domain = resolve_domain(args.domain)
    files = sorted((args.reference / "test" / "problems").glob("*.pddl"))[: args.limit]
    tasks = [Task.from_files(domain, f) for f in files]
    for mask in (True, False):
        planner = load_planner(args.domain, domain, args.model, mask=mask, fallback="bfs" if mask else None)
        list(planner.plan(tasks[0]))  # warm-up (first call allocates)
        first, total = [], []
        for t in tasks:
            s = planner.plan(t)
            list(s)
            if s.summary.first_action_s is not None:
                first.append(s.summary.first_action_s)
            total.append(s.summary.total_s)
        mode = "masked+fallback" if mask else "free (--no-mask --no-fallback)"
        print(f"{args.domain} {mode:<32} first action median {statistics.median(first) * 1e3:7.2f} ms "
              f"(target <= 20, ratio {statistics.median(first) * 1e3 / 20:.2f}) | full plan median "
              f"{statistics.median(total):.4f} s (target <= 0.25, ratio {statistics.median(total) / 0.25:.2f}; "
              f"Probe 2.40 s mean, paper's GPT-3 8.99 s) | {len(tasks)} problems, {args.threads} thread(s)")


if __name__ == "__main__":
    main()
