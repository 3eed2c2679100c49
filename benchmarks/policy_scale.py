"""Time per action of the learned policy (greedy steps of `plan-task`'s relational planner) against task size.

    python benchmarks/policy_scale.py [--domains ...] [--tasks easy/p01 medium/p01 hard/p01] [--steps 20]
    python benchmarks/policy_scale.py --render      # the plot again from reports/policy_scale.json

Per task: the committed domain knowledge (numpy forward pass, one thread), the first `--steps` greedy steps
from the initial state, each timed from the state to the chosen action (`RelationalPlanner.choose`: applicable
actions, graph encoding, forward pass, the best action with an unvisited successor); the median and the
largest. Writes reports/policy_scale.json, prints a table and draws docs/policy_time_vs_size.png (median ms per
action against the graph's atoms, per domain).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

from teriyaki.atomic import atomic_write_json  # noqa: E402
from teriyaki.model.relational import RelationalPlanner, load_numpy_relational  # noqa: E402
from teriyaki.pddl import Task  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REPORT = ROOT / "reports" / "policy_scale.json"
IPC = Path(os.environ.get("TERIYAKI_IPC2023", ROOT.parent / "shared" / "ipc2023-learning"))
DOMAINS = ["blocksworld", "childsnack", "ferry", "floortile", "miconic", "rovers", "satellite", "sokoban",
           "spanner", "transport"]


def step_times(domain: str, task_name: str, steps: int) -> dict:
    net, _ = load_numpy_relational(ROOT / "trained" / "ipc2023" / f"{domain}.dk")
    task = Task.from_files(IPC / domain / "domain.pddl", IPC / domain / "testing" / f"{task_name}.pddl")
    planner = RelationalPlanner(net)
    graphs = planner.graphs(task)
    state, visited, times, applicable = task.init, {task.init}, [], []
    for _ in range(steps):
        if task.is_goal(state):
            break
        t0 = time.perf_counter()
        action = planner.choose(graphs, state, visited)
        if action is None:
            break
        times.append(time.perf_counter() - t0)
        applicable.append(len(task.applicable_actions(state)))
        state = task.apply(state, action)
        visited.add(state)
    atoms = sum(len(codes) for codes, _ in graphs.encode(task.init).atoms.values())
    return {"domain": domain, "task": task_name, "objects": len(task.objects), "graph_atoms": atoms,
            "applicable_median": statistics.median(applicable) if applicable else None, "steps": len(times),
            "median_ms": round(1000 * statistics.median(times), 1) if times else None,
            "max_ms": round(1000 * max(times), 1) if times else None}


def plot(rows: list[dict]) -> None:
    import matplotlib  # noqa: PLC0415 (only to draw)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for domain in dict.fromkeys(r["domain"] for r in rows):
        mine = sorted((r for r in rows if r["domain"] == domain and r["median_ms"]), key=lambda r: r["graph_atoms"])
        ax.plot([r["graph_atoms"] for r in mine], [r["median_ms"] for r in mine], marker="o", label=domain)
    ax.axhline(50, color="grey", linestyle=":", label="50 ms (issue 20's target)")
    ax.set(xscale="log", yscale="log", xlabel="atoms in the state's graph (p01 of easy, medium, hard)",
           ylabel="ms per greedy action (median of 20)",
           title="The relational policy's time per action vs task size (numpy + C, one thread, this CPU)")
    ax.title.set_fontsize(9)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    out = ROOT / "docs" / "policy_time_vs_size.png"
    tmp = out.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    tmp.replace(out)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--domains", nargs="+", default=DOMAINS)
    ap.add_argument("--tasks", nargs="+", default=["easy/p01", "medium/p01", "hard/p01"])
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--render", action="store_true", help="only draw the plot from the JSON")
    args = ap.parse_args()
    if args.render:
        plot(json.loads(REPORT.read_text()))
        return
    rows = [step_times(d, t, args.steps) for d in args.domains for t in args.tasks]
    atomic_write_json(REPORT, rows)
    plot(rows)
    print("| domain | task | objects | graph atoms | applicable (median) | ms per action (median) | max ms |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['domain']} | {r['task']} | {r['objects']} | {r['graph_atoms']:,} | {r['applicable_median']} | "
              f"{r['median_ms']} | {r['max_ms']} |")


if __name__ == "__main__":
    main()
