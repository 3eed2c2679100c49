"""The learned policy alone (greedy, masked, no value search, no fallback) on every task of a suite domain, with a
byo_suite model: the quick check of issue 32's policy-alone target while a model is being changed. The same greedy
phase as `plan-task` (visited states skipped, the dead-end tests on, its step bound), under a time limit per task.

    python benchmarks/policy_alone.py DOMAIN [--model /tmp/byo/DOMAIN/learn.dk] [--limit 30] [--json OUT]

Prints one line per task (reached, steps, why it stopped, seconds) and the count. Nothing is written to reports/:
the figures that count are plan-task's (`byo_suite.py plan`).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from byo_suite import MODELS  # noqa: E402
from pddl_suite import tasks  # noqa: E402

from teriyaki.ipc.config import DEAD_ENDS  # noqa: E402
from teriyaki.model.relational.numpy_net import load_numpy_relational  # noqa: E402
from teriyaki.model.relational.planner import RelationalPlanner  # noqa: E402
from teriyaki.pddl import Task, load_domain, load_problem  # noqa: E402


def run(domain: str, model: Path, limit: float) -> list[dict]:
    net, _ = load_numpy_relational(model)
    rows = []
    for _, problem, dfile in tasks(1, [domain]):
        dom = load_domain(dfile)
        task = Task(dom, load_problem(problem, dom))
        t0 = time.perf_counter()
        planner = RelationalPlanner(net, fallback=None, search=False, deadline=t0 + limit)
        planner.dead_ends = DEAD_ENDS
        stream = planner.plan(task)
        plan = list(stream)
        s = stream.summary
        row = {"task": problem.name, "reached": s.greedy, "steps": len(plan), "stop": s.stop_reason,
               "seconds": round(time.perf_counter() - t0, 2)}
        print(json.dumps(row), flush=True)
        rows.append(row)
    print(f"{domain}: policy alone {sum(r['reached'] for r in rows)} of {len(rows)}", flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("domain")
    ap.add_argument("--model", type=Path)
    ap.add_argument("--limit", type=float, default=30.0, help="seconds per task (plan-task gives the policy half)")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    rows = run(a.domain, a.model or MODELS / a.domain / "learn.dk", a.limit)
    if a.json:
        a.json.write_text("".join(json.dumps(r) + "\n" for r in rows))


if __name__ == "__main__":
    main()
