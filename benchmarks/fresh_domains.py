"""First contact, measured (issue 43): ten classical domains from a public collection that are in neither
../shared/fd-benchmarks nor ../shared/ipc2023-learning, never used to develop teriyaki. From each domain's smallest
task alone, `teriyaki pipeline` learns a planner; then every larger test task (up to ~10x the example's objects) is
planned at 60 s by `plan --model --time-limit 60` (ours), next to Fast Downward's lama-first and our own `ff` alone
(no learning), and by the policy alone (`plan --no-fallback --no-search`); VAL checks every plan. Resumable; rows
name their commit.

    python benchmarks/fresh_domains.py prepare --generators DIR [--tarski-python PY]   # the tasks (committed)
    python benchmarks/fresh_domains.py learn [--domains a,b]    # reports/fresh_domains/learn.jsonl, models in /tmp
    python benchmarks/fresh_domains.py plan  [--domains a,b]    # reports/fresh_domains/plan.jsonl
    python benchmarks/fresh_domains.py run   [--domains a,b]    # learn, then plan, one domain after the other
    python benchmarks/fresh_domains.py table                    # the generated part of docs/fresh_domains.md

The source: AI-Planning/pddl-generators (https://github.com/AI-Planning/pddl-generators, the field's generator
collection, from the FF and IPP domain collections): a clone of it is DIR, its generators are built with `make` in
each domain's folder (delivery's needs the `tarski` package: a Python with it is --tarski-python). The tasks they
printed are in benchmarks/fresh_domains/<domain>/ (p00 is the example, p01... the test tasks by size), with the
command that made each in its folder's generated.json. The models are not committed (the learn step rebuilds each
from the domain and its example; its exact command is in its row).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from byo_suite import IPC_LINE, _append  # noqa: E402 (rows with the commit that wrote them; a plan line)
from ipc2023 import head_commit, load_results  # noqa: E402
from pddl_suite import run_child, val_verdict  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TASKS = ROOT / "benchmarks" / "fresh_domains"
OUT = ROOT / "reports" / "fresh_domains"
MODELS = Path(os.environ.get("TERIYAKI_FRESH_MODELS", "/tmp/fresh"))
DOC = ROOT / "docs" / "fresh_domains.md"
TERIYAKI = [sys.executable, "-m", "teriyaki.cli"]
LEARN_BUDGET = 300.0  # seconds of generation, teachers and training (the issue allows up to 15 minutes)
LIMIT = 60.0

# domain -> (its folder in pddl-generators, the domain file there, generator commands: the example first, then the
# test tasks by growing size). Sizes reach ~10x the example's objects where lama-first still solves most in 60 s.
SOURCES: dict[str, tuple[str, str, list[str]]] = {
    "briefcaseworld": ("briefcaseworld", "domain.pddl",
                       [f"./briefcaseworld -o {o} -s {s}" for o, s in
                        [(2, 1), (3, 1), (4, 2), (5, 3), (6, 4), (8, 5), (10, 6), (14, 7), (20, 8)]]),
    "fridge": ("fridge", "domain.pddl",
               [f"./fridge -f {f} -s {s} -r 1" for f, s in
                [(1, 1), (1, 2), (2, 1), (2, 2), (3, 2), (4, 2), (5, 3), (6, 3), (8, 3)]]),
    "goldminer": ("goldminer", "domain.pddl",
                  [f"./gold-miner-generator -r {r} -c {c} -s {s}" for r, c, s in
                   [(3, 3, 1), (3, 4, 2), (4, 4, 3), (4, 5, 4), (5, 5, 5), (6, 6, 6), (7, 7, 7), (8, 8, 8),
                    (9, 9, 9)]]),
    "grippers": ("grippers", "domain.pddl",
                 [f"./grippers -n {n} -r {r} -o {o} -s {s}" for n, r, o, s in
                  [(1, 2, 2, 1), (1, 2, 4, 2), (1, 3, 5, 3), (2, 3, 6, 4), (2, 3, 8, 5), (2, 4, 10, 6),
                   (3, 4, 12, 7), (3, 5, 16, 8), (4, 5, 20, 9)]]),
    "hanoi": ("hanoi", "domain.pddl", [f"./hanoi -n {n}" for n in range(3, 12)]),
    "npuzzle": ("npuzzle", "n-puzzle-typed.pddl",
                [f"./n-puzzle-generator -n {n} -s {s}" for n, s in
                 [(2, 1), (3, 1), (3, 2), (3, 3), (4, 1), (4, 2), (4, 3), (5, 1), (5, 2)]]),
    "tsp": ("tsp", "domain.pddl", [f"./tsp -n {n}" for n in (3, 4, 5, 6, 8, 10, 15, 20, 30)]),
    "tyreworld": ("tyreworld", "domain.pddl", [f"./tyreworld -n {n}" for n in (1, 2, 3, 4, 5, 6, 7, 8, 10)]),
    "minigrid": ("minigrid", "domain.pddl",
                 [f"python3 mini_grid.py --seed {s} --results {{out}}/ --floorplans_path floorplans/ {f}.fpl 0"
                  for f, s in [("room2", 1), ("room4", 1), ("room6", 1), ("2Hroom2", 1), ("2Vroom3", 1),
                               ("3Hroom2", 2), ("4room2", 1), ("4room3", 1), ("9room2", 1)]]),  # seeds it accepts
    "delivery": ("delivery", "domain.pddl",
                 ["{tarski} generate.py --grid_size_splits=2,3,9 --max_nr_packages=4 --nr_instances_per_setup=1"]),
}
# delivery's generator writes every size at once; these are the ones kept, example first: s = grid side, p = packages
DELIVERY = ["train/instance_s-2_p-1_v-0", "test/instance_s-4_p-1_v-0", "test/instance_s-4_p-2_v-0",
            "test/instance_s-5_p-2_v-0", "test/instance_s-5_p-3_v-0", "test/instance_s-6_p-3_v-0",
            "test/instance_s-7_p-3_v-0", "test/instance_s-8_p-4_v-0", "test/instance_s-9_p-4_v-0"]
DOMAINS = list(SOURCES)


def _tyreworld_domain(text: str) -> str:
    """Its actions name `wrench`, `jack`, `pump` and `boot`, which only the problems declare: Fast Downward's
    translator and our reader refuse that ("Got: wrench"; "unknown object or constant"), so they become the domain's
    constants (and leave the problems' objects)."""
    return text.replace("\t  container hub - object)",
                        "\t  container hub - object)\n  (:constants wrench jack pump - tool boot - container)", 1)


def _tyreworld_problem(text: str) -> str:
    return text.replace("wrench jack pump - tool\n", "").replace("boot - container\n", "")


def _closed(text: str) -> str:
    """goldminer's generator leaves the problem's `(define` open: one closing parenthesis, as every reader needs."""
    return text if text.count("(") == text.count(")") else text.rstrip() + "\n)\n"


# what the collection's files need before any planner reads them, each said in the docs
REPAIRS = {"tyreworld": (_tyreworld_domain, _tyreworld_problem), "goldminer": (lambda t: t, _closed)}


# ---------------------------------------------------------------- prepare
def prepare(generators: Path, tarski: str) -> None:
    """Build each generator (`make`), run its commands, and write the domain and the tasks it printed."""
    for name, (folder, domain_name, commands) in SOURCES.items():
        src = generators / folder
        if (src / "Makefile").exists() and name not in ("minigrid", "delivery"):
            subprocess.run(["make", "-s"], cwd=src, check=True, capture_output=True)
        dest = TASKS / name
        dest.mkdir(parents=True, exist_ok=True)
        fix_domain, fix_problem = REPAIRS.get(name, (lambda t: t, lambda t: t))
        (dest / "domain.pddl").write_text(fix_domain((src / domain_name).read_text()))
        made = []
        if name == "delivery":
            with tempfile.TemporaryDirectory() as tmp:
                subprocess.run(["cp", "-r", f"{src}/.", tmp], check=True)
                subprocess.run(shlex.split(commands[0].format(tarski=tarski)), cwd=tmp, check=True,
                               capture_output=True)
                for i, stem in enumerate(DELIVERY):
                    (dest / f"p{i:02d}.pddl").write_text((Path(tmp) / "output" / f"{stem}.pddl").read_text())
                    made.append({"task": f"p{i:02d}", "command": commands[0], "file": f"output/{stem}.pddl"})
        else:
            for i, command in enumerate(commands):
                with tempfile.TemporaryDirectory() as tmp:
                    argv = shlex.split(command.format(out=tmp))
                    text = subprocess.run(argv, cwd=src, check=True, capture_output=True, text=True).stdout
                    written = sorted(Path(tmp).glob("*.pddl"))
                    if written:  # minigrid writes a file
                        text = written[0].read_text()
                (dest / f"p{i:02d}.pddl").write_text(fix_problem(text))
                made.append({"task": f"p{i:02d}", "command": command})
        (dest / "generated.json").write_text(json.dumps({"source": f"AI-Planning/pddl-generators/{folder}",
                                                         "domain": domain_name, "tasks": made}, indent=1) + "\n")
        print(f"{name}: {len(made)} tasks", file=sys.stderr)


def example(domain: str) -> Path:
    return TASKS / domain / "p00.pddl"


def test_tasks(domain: str) -> list[Path]:
    return sorted(p for p in (TASKS / domain).glob("p*.pddl") if p.stem != "p00")


# ---------------------------------------------------------------- learn
def learn(domain: str) -> dict:
    out = MODELS / domain
    cmd = [*TERIYAKI, "pipeline", str(TASKS / domain / "domain.pddl"), str(example(domain)), "--out", str(out),
           "--time-budget", str(LEARN_BUDGET), "--held-out", "10", "--eval-time", "5",
           "--workers", "1", "--quiet"]
    code, text, seconds = run_child(cmd, LEARN_BUDGET + 900)
    row = {"domain": domain, "exit": code, "seconds": round(seconds, 1),
           "command": " ".join(["teriyaki", *cmd[3:]]).replace(str(ROOT) + "/", "")}
    if code == 0:
        s = _summary(text)
        row.update({k: s.get(k) for k in ("generated", "train_tasks", "learning_seconds", "held-out", "example")})
        d = s.get("distribution", {})
        row["example_cost_objects"] = next(iter(d.get("examples", {}).values()), None)
        row["train_teacher_cost"], row["objects"] = d.get("train_teacher_cost"), d.get("objects")
        row["notes"] = d.get("notes")
        row["teachers"], row["samples"] = s["learn"].get("teachers"), s["learn"].get("samples")
    else:
        row["error"] = (text.strip().splitlines() or [f"exit {code}"])[-1][-300:]
    return row


# ---------------------------------------------------------------- plan


def plan(domain: str, task: Path, limit: float = LIMIT) -> list[dict]:
    """Ours, our ff alone, lama-first and the policy alone on one task, one process each, VAL on every plan."""
    from teriyaki.planners.external import fast_downward_driver  # noqa: PLC0415

    dom, model = TASKS / domain / "domain.pddl", MODELS / domain / "model"
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        commands = {
            "teriyaki": [*TERIYAKI, "plan", str(dom), str(task), "--model", str(model), "--time-limit", str(limit),
                         "--json"],
            "ff": [*TERIYAKI, "solve", str(dom), str(task), "--planner", "ff", "--timeout", str(limit), "--output",
                   str(work / "ff.plan")],
            "lama": [sys.executable, str(fast_downward_driver()), "--alias", "lama-first", "--plan-file",
                     str(work / "lama.plan"), str(dom), str(task)],
            "policy": [*TERIYAKI, "plan", str(dom), str(task), "--model", str(model), "--no-fallback", "--no-search",
                       "--json"],
        }
        for planner, cmd in commands.items():
            code, text, seconds = run_child(cmd, limit)
            row: dict = {"task": f"{domain}/{task.stem}", "planner": planner, "seconds": round(seconds, 3),
                         "solved": False}
            plan_file = work / f"{planner}.plan"
            if planner in ("teriyaki", "policy") and code is not None:
                lines = [line for line in text.splitlines() if IPC_LINE.match(line)]
                if code == 0 and lines:
                    plan_file.write_text("\n".join(lines) + "\n")
                info = _summary(text, default={})
                row.update({k: info.get(k) for k in ("winner", "greedy", "first_plan_s", "stop_reason") if k in info})
            if plan_file.exists() and plan_file.read_text().strip():
                row["solved"] = True
                row["steps"] = sum(1 for line in plan_file.read_text().splitlines() if "(" in line and ";" not in line)
                row["val"], row["val_cost"] = val_verdict(dom, task, plan_file)
                row["solved"] = row["val"] is not False  # a plan VAL rejects solves nothing
            else:
                row["error"] = f"timeout ({limit:g} s)" if code is None else \
                    (text.strip().splitlines() or [f"exit {code}"])[-1][-200:]
            rows.append(row)
    return rows


def _summary(text: str, default: dict | None = None) -> dict:
    """A child's summary: its last JSON line (progress and closing messages go to stderr, merged)."""
    for line in reversed(text.splitlines()):
        if line.startswith("{"):
            try:
                return json.loads(line)
            except json.JSONDecodeError:
                continue
    if default is not None:
        return default
    raise ValueError("no JSON summary in the output")


# ---------------------------------------------------------------- table
def table() -> str:
    """Per domain: the example and what was generated from it, coverage at 60 s (ours, lama-first, ff alone), the
    policy alone, costs and times to the first plan (whole processes), VAL's verdicts."""
    learned = {r["domain"]: r for r in load_results(OUT / "learn.jsonl", key=("domain",), newest=True)}
    rows = load_results(OUT / "plan.jsonl", key=("task", "planner"), newest=True)
    lines = ["| domain | example: cost, objects | generated: median cost, objects | learn (s) | tasks | solved: ours / "
             "lama-first / ff | policy alone: example, tests | cost ours <= lama | first plan ours / lama / ff, "
             "median s | ours <= 1.2 x ff + 0.5 s | VAL-rejected | commits |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    totals = {"ours": 0, "lama": 0, "ff": 0, "tasks": 0}
    for d in DOMAINS:
        mine = [r for r in rows if r["task"].split("/")[0] == d]
        lr = learned.get(d, {})
        if not lr and not mine:
            continue
        by = {(r["task"], r["planner"]): r for r in mine}
        names = sorted({r["task"] for r in mine})
        get = {p: [by.get((t, p), {}) for t in names] for p in ("teriyaki", "lama", "ff", "policy")}
        solved = {p: sum(bool(r.get("solved")) for r in v) for p, v in get.items()}
        both = [(o, la) for o, la in zip(get["teriyaki"], get["lama"]) if o.get("solved") and la.get("solved")]
        cheaper = sum(o.get("val_cost") is not None and la.get("val_cost") is not None
                      and o["val_cost"] <= la["val_cost"] for o, la in both)
        bound = [(o, f) for o, f in zip(get["teriyaki"], get["ff"]) if f.get("solved")]
        within = sum(bool(o.get("solved")) and o["seconds"] <= 1.2 * f["seconds"] + 0.5 for o, f in bound)
        ex, cost = lr.get("example_cost_objects") or {}, lr.get("train_teacher_cost") or {}
        objs = lr.get("objects") or {}
        ex_eval = lr.get("example") or {}
        for k, p in (("ours", "teriyaki"), ("lama", "lama"), ("ff", "ff")):
            totals[k] += solved[p]
        totals["tasks"] += len(names)
        lines.append(
            f"| {d} | {ex.get('cost', '-')}, {ex.get('objects', '-')} | {cost.get('median', '-')}, "
            f"{objs.get('min', '-')}-{objs.get('max', '-')} | {lr.get('learning_seconds', lr.get('error', '-'))} | "
            f"{len(names)} | {solved['teriyaki']} / {solved['lama']} / {solved['ff']} | "
            f"{'yes' if ex_eval.get('policy_alone') else 'no' if ex_eval else '-'}, {solved['policy']}/{len(names)} | "
            f"{cheaper}/{len(both)} | {_median(get['teriyaki'])} / {_median(get['lama'])} / {_median(get['ff'])} | "
            f"{within}/{len(bound)} | {sum(r.get('val') is False for r in mine)} | "
            f"{lr.get('commit', '-')}; {', '.join(sorted({r.get('commit') or '?' for r in mine}))} |")
    lines.append(f"| **total** | | | | {totals['tasks']} | {totals['ours']} / {totals['lama']} / {totals['ff']} | "
                 "| | | | | |")
    return "\n".join(lines) + "\n"


def _median(rows: list[dict]) -> str:
    xs = [r["seconds"] for r in rows if r.get("solved")]
    return f"{statistics.median(xs):.2f}" if xs else "-"


def write_table() -> None:
    text = DOC.read_text()
    begin, end = "<!-- fresh_domains: begin -->", "<!-- fresh_domains: end -->"
    head, _, rest = text.partition(begin)
    _, _, tail = rest.partition(end)
    DOC.write_text(head + begin + "\n" + table() + end + tail)


def _learn_once(domain: str, rerun: bool) -> None:
    done = {r["domain"] for r in load_results(OUT / "learn.jsonl", key=("domain",), newest=True)
            if not rerun or r.get("commit") == head_commit()}
    if domain not in done:
        row = learn(domain)
        _append(OUT / "learn.jsonl", [row])
        print(json.dumps(row), file=sys.stderr, flush=True)


def _plan_all(domain: str, limit: float, rerun: bool) -> None:
    done = {r["task"] for r in load_results(OUT / "plan.jsonl", newest=True)
            if not rerun or r.get("commit") == head_commit()}
    if not (MODELS / domain / "model" / "config.json").exists():
        print(f"{domain}: no model at {MODELS / domain} (run learn first)", file=sys.stderr)
        return
    for task in test_tasks(domain):
        if f"{domain}/{task.stem}" not in done:
            rows = plan(domain, task, limit)
            _append(OUT / "plan.jsonl", rows)
            print(json.dumps(rows), file=sys.stderr, flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("kind", choices=["prepare", "learn", "plan", "run", "table"])
    ap.add_argument("--domains", default=",".join(DOMAINS))
    ap.add_argument("--generators", type=Path, help="prepare: a clone of AI-Planning/pddl-generators")
    ap.add_argument("--tarski-python", default=sys.executable, help="prepare: a Python with tarski (delivery)")
    ap.add_argument("--limit", type=float, default=LIMIT)
    ap.add_argument("--rerun", action="store_true", help="rows of an older commit do not count as done")
    args = ap.parse_args()
    domains = [d for d in args.domains.split(",") if d]
    # Start-up is most of a small task's time: measure it as a user's Python has it, with bytecode caches (a shell that
    # sets PYTHONDONTWRITEBYTECODE recompiles every module of ours and of Fast Downward's translator at each start)
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
    if args.kind == "prepare":
        prepare(args.generators, args.tarski_python)
    elif args.kind in ("learn", "plan", "run"):
        for d in domains:
            if args.kind in ("learn", "run"):
                _learn_once(d, args.rerun)
            if args.kind in ("plan", "run"):
                _plan_all(d, args.limit, args.rerun)
    else:
        write_table()
        print(table())


if __name__ == "__main__":
    main()
