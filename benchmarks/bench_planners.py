"""bfs and gbfs on the paper's 1000 test problems, side by side with Probe (issue: planners + dataset).

    python benchmarks/bench_planners.py [--limit N] [--cold]

`--cold` clears the successor cache before every problem (no state space shared across problems).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from teriyaki.domains import resolve_domain
from teriyaki.pddl import Task
from teriyaki.pddl.plan import Step, read_plan
from teriyaki.pddl.validate import validate
from teriyaki.planners import bfs, gbfs

PROBE_MEAN_S = {"macro": 2.40}  # measured here (DESIGN.md): 2.40 s mean, 1.57 s median, 14.2 s max
OPTIMAL_MEAN = {"macro": 9.153, "no_macro": 14.739}  # DESIGN.md
PAPER_MODEL = {"macro": 10.953, "no_macro": 19.158}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--reference", type=Path, default=Path(__file__).resolve().parents[2] / "shared" / "reference")
    ap.add_argument("--limit", type=int)
    ap.add_argument("--cold", action="store_true")
    args = ap.parse_args()
    files = sorted((args.reference / "test" / "problems").glob("*.pddl"))[: args.limit]
    for kind in ("macro", "no_macro"):
        domain = resolve_domain(f"joint_bar_{kind}")
        probe_lengths = []
        res = {"bfs": ([], []), "gbfs": ([], [])}
        for f in files:
            task = Task.from_files(domain, f)
            probe = args.reference / "test" / f"probe_{kind}" / (f.stem + ".plan")
            if probe.exists():
                probe_lengths.append(len(read_plan(probe)))
            for name, planner in (("bfs", bfs), ("gbfs", gbfs)):
                if args.cold:
                    task.successor_cache_clear()
                t = time.perf_counter()
                plan = planner(task).plan
                res[name][0].append(time.perf_counter() - t)
                assert validate(task, [Step(a.name, a.args) for a in plan]).valid
                res[name][1].append(len(plan))
        print(f"== {kind}: {len(files)} problems ({'cold' if args.cold else 'shared'} successor cache)")
        print(f"   Probe plans (solved {len(probe_lengths)}): mean {statistics.mean(probe_lengths):.3f} steps; "
              f"paper's GPT-3 {PAPER_MODEL[kind]}")
        for name, (times, lengths) in res.items():
            line = (f"   {name:<5} mean {statistics.mean(lengths):.3f} steps | time median "
                    f"{statistics.median(times):.4f} s, mean {statistics.mean(times):.4f} s, max {max(times):.3f} s")
            if name == "bfs":
                line += f" | optimum per DESIGN.md {OPTIMAL_MEAN[kind]}"
            if kind in PROBE_MEAN_S:
                ratio = PROBE_MEAN_S[kind] / statistics.mean(times)
                line += f" | Probe mean {PROBE_MEAN_S[kind]} s -> {ratio:.0f}x faster"
            print(line)


if __name__ == "__main__":
    main()
