"""Bring your own domain, measured: for suite domains that are not IPC 2023 learning-track domains, `teriyaki
pipeline` learns from the domain file and its smallest task alone (tasks by random walks, teachers, training; within
15 minutes), then `plan-task` plans every task of the domain at 60 s next to lama-first at 60 s; VAL checks every
plan. Resumable; rows name their commit.

    python benchmarks/byo_suite.py learn [--domains a,b]     # reports/byo_suite/learn.jsonl, models in /tmp/byo
    python benchmarks/byo_suite.py plan  [--domains a,b]     # reports/byo_suite/plan.jsonl [--rerun --ours-only]
    python benchmarks/byo_suite.py spem  [--domains a,b]     # reports/byo_suite/spem.jsonl: 200 disturbed episodes
    python benchmarks/byo_suite.py table                     # the generated part of docs/byo_domain.md

The models are not committed (each domain's is rebuilt from the domain and its example by the learn step, whose
exact command is in its row).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from ipc2023 import head_commit, load_results  # noqa: E402
from pddl_suite import domain_file, run_child, suite_dir, tasks, val_verdict  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "reports" / "byo_suite"
MODELS = Path(os.environ.get("TERIYAKI_BYO_MODELS", "/tmp/byo"))
DOC = ROOT / "docs" / "byo_domain.md"
DOMAINS = ["gripper", "zenotravel", "driverlog", "depot", "logistics00", "elevators-sat11-strips",
           "scanalyzer-sat11-strips", "woodworking-sat11-strips", "barman-sat11-strips", "parking-sat11-strips"]
LEARN_BUDGET = 900.0  # seconds: the 15 minutes per domain on this CPU
SPEM_EPISODES = 200  # disturbed episodes per domain (the target)
TERIYAKI = [sys.executable, "-m", "teriyaki.cli"]
IPC_LINE = re.compile(r"^\d+(\.\d+)?: \(.*\)\s*$")  # a plan line as `plan` prints it


def smallest_task(domain: str) -> tuple[Path, Path]:
    """(domain file, the domain's smallest task by file size)."""
    folder = suite_dir() / domain
    problems = [p for p in folder.glob("*.pddl") if "domain" not in p.name]
    problem = min(problems, key=lambda p: (p.stat().st_size, p.name))
    return domain_file(folder, problem), problem


def learn(domain: str) -> dict:
    dom, example = smallest_task(domain)
    out = MODELS / domain
    cmd = [*TERIYAKI, "pipeline", str(dom), str(example), "--out", str(out), "--time-budget", str(LEARN_BUDGET),
           "--workers", "1", "--quiet"]
    code, text, seconds = run_child(cmd, LEARN_BUDGET + 900)
    row = {"domain": domain, "example": example.name, "exit": code, "seconds": round(seconds, 1),
           "command": " ".join(["teriyaki", *cmd[3:]])}
    if code == 0:
        summary = _summary(text)
        row.update({k: summary[k] for k in ("generated", "train_tasks", "learning_seconds", "held-out")})
        row["example_eval"] = summary["example"]
        row["teachers"] = summary["learn"].get("teachers")
        row["samples"] = summary["learn"].get("samples")
    else:
        row["error"] = (text.strip().splitlines() or [f"exit {code}"])[-1][-300:]
    return row


def plan(domain: str, problem: Path, limit: float, ours_only: bool = False, only: set[str] | None = None) -> list[dict]:
    """Our plan-task, the policy alone and lama-first (with `ours_only`: ours and the policy, lama-first's rows
    stand) on one task. The policy alone is measured on its own (`plan --no-fallback --no-search`: greedy, masked,
    no search, no fallback): plan-task races `ff` beside the policy, so which of them planned first says nothing of
    what the policy can do (ff wins the small tasks)."""
    dom = domain_file(problem.parent, problem)
    dk = MODELS / domain / "learn.dk"
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        from teriyaki.planners.external import fast_downward_driver  # noqa: PLC0415

        commands = {
            "teriyaki": [*TERIYAKI, "plan-task", str(dk), str(dom), str(problem), str(work / "ours"),
                         "--time-limit", str(limit)],
            "lama": [sys.executable, str(fast_downward_driver()), "--alias", "lama-first", "--plan-file",
                     str(work / "lama.plan"), str(dom), str(problem)],
            "policy": [*TERIYAKI, "plan", str(dom), str(problem), "--model", str(MODELS / domain / "model"),
                       "--no-fallback", "--no-search", "--json"],
        }
        for planner, cmd in commands.items():
            if (ours_only and planner == "lama") or (only and planner not in only):
                continue
            code, text, seconds = run_child(cmd, limit)
            row: dict = {"task": f"{domain}/{problem.stem}", "planner": planner, "seconds": round(seconds, 3),
                         "solved": False}
            if planner == "teriyaki" and code is not None:
                last = next((line for line in reversed(text.splitlines()) if line.startswith("{")), "{}")
                try:
                    info = json.loads(last)
                    row.update(first_plan_s=info.get("first_plan_s"), winner=info.get("winner"),
                               first_action_s=info.get("first_action_s"))
                except json.JSONDecodeError:
                    pass
            if planner == "policy" and code == 0:
                lines = [line for line in text.splitlines() if IPC_LINE.match(line)]
                if lines:
                    (work / "policy.plan").write_text("\n".join(lines) + "\n")
            plans = sorted(work.glob("ours.*")) if planner == "teriyaki" else [work / f"{planner}.plan"]
            plans = [p for p in plans if p.exists() and p.read_text().strip()]
            if plans:
                best = plans[-1]  # plan-task writes PLAN.2 only when it is cheaper
                row["solved"] = True
                row["steps"] = sum(1 for line in best.read_text().splitlines() if "(" in line and ";" not in line)
                row["val"], row["val_cost"] = val_verdict(dom, problem, best)
                row["solved"] = row["val"] is not False  # a plan VAL rejects solves nothing
            else:
                row["error"] = f"timeout ({limit:g} s)" if code is None else \
                    (text.strip().splitlines() or [f"exit {code}"])[-1][-200:]
            rows.append(row)
    return rows


def spem(domain: str, episodes: int = SPEM_EPISODES, fast_replan: bool = False) -> dict:
    """SPEM on the pipeline's model folder, on its held-out generated tasks, with the domain's own disturbances
    (someone else's applicable action; a new goal from a walk): inapplicable actions dispatched must be 0.
    `fast_replan`: each replan is the policy, then `ff` (no value search; the relational default is the value
    search, then gbfs, each up to 60 s: parking took more than 300 s for 4 episodes so, 4.5 s with ff)."""
    out = MODELS / domain
    cmd = [*TERIYAKI, "simulate", "--domain", str(out / "domain.pddl"), "--problems", str(out / "tasks" / "test"),
           "--model", str(out / "model"), "--episodes", str(episodes), "--disturbance-rate", "0.1",
           "--goal-change-rate", "0.02", "--quiet", *(["--fallback", "ff", "--no-search"] if fast_replan else [])]
    code, text, seconds = run_child(cmd, 3600)
    row = {"domain": domain, "exit": code, "seconds": round(seconds, 1),
           "command": " ".join(["teriyaki", *cmd[3:]])}
    if code == 0:
        summary = _summary(text)
        row.update({k: summary.get(k) for k in ("episodes", "inapplicable_dispatched", "success_pct", "disturbances",
                                                 "replans_mean")})
    else:
        row["error"] = (text.strip().splitlines() or [f"exit {code}"])[-1][-300:]
    return row


def _summary(text: str) -> dict:
    """A child's summary: its last JSON line (progress and closing messages go to stderr, merged)."""
    return json.loads(next(line for line in reversed(text.splitlines()) if line.startswith("{")))


def _per_domain(name: str, domains: list[str], rerun: bool, run, ready=lambda d: True) -> None:
    """`run(domain)` -> one row in reports/byo_suite/NAME.jsonl, for each domain without one (with `rerun`:
    without one of this commit) that is `ready`."""
    done = {r["domain"] for r in load_results(OUT / f"{name}.jsonl", key=("domain",), newest=True)
            if not rerun or r.get("commit") == head_commit()}
    for d in domains:
        if d not in done and ready(d):
            row = run(d)
            _append(OUT / f"{name}.jsonl", [row])
            print(json.dumps(row), file=sys.stderr, flush=True)


def _append(path: Path, rows: list[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    commit = head_commit()
    with open(path, "a") as f:
        for r in rows:
            f.write(json.dumps({**r, "commit": commit}) + "\n")


def table() -> str:
    """The per-domain table: coverage, cost and time to the first plan, ours (plan-task on the pipeline's model)
    vs lama-first, both at 60 s; VAL's verdict on every plan."""
    learned = {r["domain"]: r for r in load_results(OUT / "learn.jsonl", key=("domain",), newest=True)}
    simulated = {r["domain"]: r for r in load_results(OUT / "spem.jsonl", key=("domain",), newest=True)}
    rows = load_results(OUT / "plan.jsonl", key=("task", "planner"), newest=True)
    lines = ["| domain | example | learn (s) | tasks | ours solved | lama solved | policy alone | "
             "cost ours <= lama | median first plan ours (from plan-task's start) / lama (whole process), s | "
             "VAL-rejected | SPEM: episodes, reached, inapplicable | commits (learn; plans; SPEM) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for d in DOMAINS:
        mine = [r for r in rows if r["task"].split("/")[0] == d]
        if d not in learned and not mine:
            continue
        by = {(r["task"], r["planner"]): r for r in mine}
        names = sorted({r["task"] for r in mine})
        ours = [by.get((t, "teriyaki"), {}) for t in names]
        lama = [by.get((t, "lama"), {}) for t in names]
        both = [(o, la) for o, la in zip(ours, lama) if o.get("solved") and la.get("solved")]
        cheaper = sum(o.get("val_cost") is not None and la.get("val_cost") is not None
                      and o["val_cost"] <= la["val_cost"] for o, la in both)
        first_o = [o.get("first_plan_s") or o["seconds"] for o in ours if o.get("solved")]
        first_l = [la["seconds"] for la in lama if la.get("solved")]
        rejected = sum(r.get("val") is False for r in mine)
        lr, sp = learned.get(d, {}), simulated.get(d, {})
        spem_cell = f"{sp['episodes']}, {sp['success_pct']:g} %, {sp['inapplicable_dispatched']}" \
            if sp.get("episodes") else sp.get("error", "-")
        lines.append(f"| {d} | {lr.get('example', '')} | {lr.get('learning_seconds', lr.get('error', ''))} | "
                     f"{len(names)} | {sum(o.get('solved', False) for o in ours)} | "
                     f"{sum(la.get('solved', False) for la in lama)} | "
                     f"{_policy_alone(by, names)} | {cheaper}/{len(both)} | "
                     f"{_median(first_o)} / {_median(first_l)} | {rejected} | {spem_cell} | {lr.get('commit', '')}; "
                     f"{', '.join(sorted({r.get('commit') or '?' for r in mine}))}; {sp.get('commit', '-')} |")
    return "\n".join(lines) + "\n"


def _policy_alone(by: dict, names: list[str]) -> str:
    """Tasks the policy alone planned (its own rows); rows of before the policy was measured on its own said whether
    plan-task's first plan was the policy's, marked `*`."""
    own = [by[(t, "policy")] for t in names if (t, "policy") in by]
    if own:
        return f"{sum(r.get('solved', False) for r in own)}/{len(own)}"
    ours = [by.get((t, "teriyaki"), {}) for t in names]
    return f"{sum(bool(o.get('policy_alone')) for o in ours if o.get('solved'))}*"


def _median(xs: list[float]) -> str:
    return f"{statistics.median(xs):.2f}" if xs else "-"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("kind", choices=["learn", "plan", "spem", "table"])
    ap.add_argument("--domains", default=",".join(DOMAINS))
    ap.add_argument("--limit", type=float, default=60.0)
    ap.add_argument("--rerun", action="store_true", help="re-run what rows of another commit measured")
    ap.add_argument("--ours-only", action="store_true",
                    help="plan: run plan-task and the policy alone (lama-first's rows stand)")
    ap.add_argument("--only", help="plan: these planners alone (teriyaki, policy, lama), the others' rows stand")
    ap.add_argument("--fast-replan", action="store_true", help="spem: replan with the policy, then ff (see spem)")
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    if args.kind == "table":
        from pddl_suite_table import replace_generated  # noqa: PLC0415

        replace_generated(DOC, table(), "benchmarks/byo_suite.py table")
        return
    domains = args.domains.split(",")
    if args.kind == "learn":
        _per_domain("learn", domains, args.rerun, learn)
        return
    if args.kind == "spem":
        _per_domain("spem", domains, args.rerun, lambda d: spem(d, fast_replan=args.fast_replan),
                    ready=lambda d: (MODELS / d / "model").exists())
        return
    only = set(args.only.split(",")) if args.only else None
    done = {r["task"] for r in load_results(OUT / "plan.jsonl", key=("task", "planner"), newest=True)
            if (not args.rerun or r.get("commit") == head_commit()) and (not args.ours_only or
                                                                         r["planner"] != "lama")
            and (not only or r["planner"] in only)}
    for d in domains:
        if not (MODELS / d / "learn.dk").exists():
            print(f"{d}: no model in {MODELS / d} (run the learn step first)", file=sys.stderr)
            continue
        for name, problem, _ in tasks(1, [d]):
            if name not in done:
                rows = plan(d, problem, args.limit, args.ours_only, only)
                _append(OUT / "plan.jsonl", rows)
                print(name, " ".join(f"{r['planner']}={r['seconds'] if r['solved'] else 'no'}" for r in rows),
                      file=sys.stderr, flush=True)


if __name__ == "__main__":
    main()
