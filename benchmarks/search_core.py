"""Heuristic search cores side by side: evaluated states per second of search, one run per process.

    python benchmarks/search_core.py [--domains ...] [--tasks medium/p01 hard/p01] [--limit 60]
                                     [--baseline-src DIR]      # e.g. a `git worktree` of an older commit
    python benchmarks/search_core.py --render   # docs/search_core_table.md from reports/search_core.jsonl

Cores: `ff` as it was before the compiled kernel (`--baseline-src`: that commit's src/, numpy FF and the
eager-successor lazy search), `ff` with its numpy kernel today (TERIYAKI_FF=numpy), `ff` on the compiled
kernel (the default), pymimir's C++ lazy GBFS with its FF heuristic (grounded mode; a Python callback counts
expansions) and Fast Downward's lama-first (FF + landmarks; its own log's "Evaluated" and "Search time").
Rate = heuristic evaluations / search seconds (search: after parsing, grounding and heuristic set-up), so
the cores are compared per evaluated state; the set-up times are columns of their own. Each run has
`--limit` seconds of wall clock in all, parsing and grounding included, and 8 GiB (RLIMIT_AS). Results are
appended to reports/search_core.jsonl, one line per (task, core): a killed run resumes where it stopped.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
IPC = Path(os.environ.get("TERIYAKI_IPC2023", ROOT.parent / "shared" / "ipc2023-learning"))
RESULTS = ROOT / "reports" / "search_core.jsonl"
DOC = ROOT / "docs" / "search_core_table.md"
DOMAINS = ["blocksworld", "childsnack", "ferry", "floortile", "miconic", "rovers", "satellite", "sokoban",
           "spanner", "transport"]
CORES = ["ff-before", "ff-numpy", "ff-compiled", "pymimir", "lama-first"]


# ---------------------------------------------------------------- children (one core, one task)
def child_ff(domain: str, task_file: str, limit: float, out: str) -> None:
    t0 = time.perf_counter()
    from teriyaki.pddl import Task
    from teriyaki.planners import PLANNERS, PlannerTimeout, relaxed

    counts = {"evals": 0, "setup_s": 0.0}
    kernels = [relaxed.FF]
    try:
        from teriyaki.planners import compiled_ff
        kernels.append(compiled_ff.CompiledFF)
    except ImportError:  # the baseline commit had no compiled kernel
        pass
    for cls in kernels:
        _count(cls, counts)
    task = Task.from_files(domain, task_file)
    ground_s = time.perf_counter() - t0
    t1 = time.perf_counter()
    solved, steps = False, None
    try:
        result = PLANNERS["ff"](task, time_limit=max(0.1, limit - (time.perf_counter() - t0)))
        solved, steps = result.plan is not None, len(result.plan) if result.plan else None
    except PlannerTimeout:
        pass
    search_s = time.perf_counter() - t1 - counts["setup_s"]
    _write(out, {"ground_s": ground_s, "setup_s": counts["setup_s"], "search_s": search_s,
                 "evals": counts["evals"], "solved": solved, "steps": steps})


def _count(cls: type, counts: dict) -> None:
    init, evaluate = cls.__init__, cls.evaluate

    def timed_init(self, *a, **kw) -> None:
        t = time.perf_counter()
        init(self, *a, **kw)
        counts["setup_s"] += time.perf_counter() - t

    def counted(self, state):
        counts["evals"] += 1
        return evaluate(self, state)

    cls.__init__, cls.evaluate = timed_init, counted


def child_pymimir(domain: str, task_file: str, limit: float, out: str) -> None:
    t0 = time.perf_counter()
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)  # its grounder prints every reachable atom
    import pymimir as pm

    text = Path(domain).read_text()
    if ":typing" not in text.lower():  # pymimir rejects typed objects without the requirement
        text = re.sub(r"\(:requirements", "(:requirements :typing", text, count=1, flags=re.IGNORECASE)
    with tempfile.NamedTemporaryFile("w", suffix=".pddl", delete=False) as f:
        f.write(text)
    problem = pm.Problem(pm.Domain(f.name), task_file, mode="grounded")
    ground_s = time.perf_counter() - t0
    t1 = time.perf_counter()
    heuristic = pm.FFHeuristic(problem)
    setup_s = time.perf_counter() - t1
    expanded = [0]

    def on_expand(_state) -> None:
        expanded[0] += 1

    t2 = time.perf_counter()
    left = max(0.1, limit - (t2 - t0))
    result = pm.gbfs_lazy(problem, problem.get_initial_state(), heuristic, max_time_seconds=left,
                          on_expand_state=on_expand)
    _write(out, {"ground_s": ground_s, "setup_s": setup_s, "search_s": time.perf_counter() - t2,
                 "evals": expanded[0], "solved": result.status == "solved",
                 "steps": len(result.solution) if result.solution else None})


def run_lama(domain: Path, task: Path, limit: float) -> dict:
    from teriyaki.planners.external import fast_downward_driver

    driver = fast_downward_driver()
    if driver is None:
        return {"error": "up-fast-downward not installed"}
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, str(driver), "--overall-time-limit", f"{int(limit)}s", "--alias", "lama-first",
               "--plan-file", f"{tmp}/plan", str(domain), str(task)]
        t0 = time.perf_counter()
        with subprocess.Popen(cmd, cwd=tmp, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              preexec_fn=_memory_cap, start_new_session=True) as proc:
            try:
                log, _ = proc.communicate(timeout=limit + 30)
            except subprocess.TimeoutExpired:  # its --overall-time-limit does not stop a long translation
                os.killpg(proc.pid, 9)
                log, _ = proc.communicate()
                log += f"\n[killed after {limit + 30:g} s]"
        wall = time.perf_counter() - t0
        steps = len([ln for ln in Path(f"{tmp}/plan").read_text().splitlines() if ln.startswith("(")]) \
            if Path(f"{tmp}/plan").exists() else None

    def grab(pattern: str) -> float | None:
        found = re.findall(pattern, log)
        return float(found[-1]) if found else None

    translate = grab(r"translator.*?wall-clock time: ([\d.]+)s") or grab(r"Done! \[[\d.]+s CPU, ([\d.]+)s wall")
    return {"ground_s": translate, "setup_s": None, "search_s": grab(r"Search time: ([\d.]+)s"),
            "evals": grab(r"Evaluated (\d+) state"), "solved": steps is not None, "steps": steps, "wall_s": wall,
            **({"error": "translator over the limit"} if "[killed after" in log else {})}


def _write(path: str, row: dict) -> None:
    Path(path).write_text(json.dumps(row))


def _memory_cap() -> None:
    cap = 8 * 2**30
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))


# ---------------------------------------------------------------- driver
def run_core(core: str, domain: str, task: str, limit: float, baseline_src: str | None) -> dict:
    domain_file, task_file = IPC / domain / "domain.pddl", IPC / domain / "testing" / f"{task}.pddl"
    row: dict = {"domain": domain, "task": task, "core": core, "limit_s": limit}
    if core == "lama-first":
        return {**row, **run_lama(domain_file, task_file, limit)}
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    kind = "pymimir" if core == "pymimir" else "ff"
    if core == "ff-before":
        if not baseline_src:
            return {**row, "error": "no --baseline-src"}
        env["PYTHONPATH"] = baseline_src
    if core == "ff-numpy":
        env["TERIYAKI_FF"] = "numpy"
    with tempfile.TemporaryDirectory() as tmp:
        out = f"{tmp}/result.json"
        cmd = [sys.executable, __file__, "--child", kind, str(domain_file), str(task_file), str(limit), out]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=limit + 30,
                                  preexec_fn=_memory_cap)
            err = proc.stderr.strip().splitlines()[-1:] if proc.returncode else []
        except subprocess.TimeoutExpired:
            err = [f"over {limit + 30:g} s (grounding or set-up did not end)"]
        row["wall_s"] = round(time.perf_counter() - t0, 2)
        if Path(out).exists():
            row.update(json.loads(Path(out).read_text()))
        elif err:
            row["error"] = ("MemoryError: over 8 GiB" if "MemoryError" in err[0] else err[0])[:160]
    return row


def render() -> None:
    rows = [json.loads(line) for line in RESULTS.read_text().splitlines()] if RESULTS.exists() else []
    by = {(r["domain"], r["task"], r["core"]): r for r in rows}
    tasks = sorted({(r["domain"], r["task"]) for r in rows}, key=lambda t: (t[0], t[1]))
    lines = ["# Search cores side by side: evaluated states per second", "",
             "Generated by `python benchmarks/search_core.py --render` from `reports/search_core.jsonl` (this 2-core",
             "CPU, one core per run, each run its own process with 8 GiB). Each cell: evaluated states per second",
             "of search (parsing, grounding and heuristic set-up excluded), then, in brackets, the seconds spent",
             "before search began (parse + ground + set-up); `solved` when the run found a plan within its limit;",
             "`-`: search never began within the limit (the reason follows). ff-before: the `ff` planner at commit",
             "b133a56 (numpy FF, before this work); ff-numpy / ff-compiled: today's lazy search on the numpy or the",
             "compiled kernel; pymimir 0.13.63: C++ lazy GBFS + FF (grounded), a Python callback per expansion;",
             "lama-first: Fast Downward (FF + landmarks, its own counters; set-up = its translator).", "",
             "| domain | task | " + " | ".join(CORES) + " | compiled / before |",
             "|---|---|" + "---|" * (len(CORES) + 1)]
    for domain, task in tasks:
        cells, rates = [], {}
        for core in CORES:
            r = by.get((domain, task, core))
            if r is None:
                cells.append("")
                continue
            if r.get("search_s") and r.get("evals") and r["search_s"] > 0:
                rate = r["evals"] / r["search_s"]
                rates[core] = rate
                before = sum(v or 0 for v in (r.get("ground_s"), r.get("setup_s")))
                cells.append(f"{rate:,.0f} ({before:.1f} s){' solved' if r.get('solved') else ''}")
            else:
                cells.append(f"- ({r.get('error') or 'no search within the limit'})")
        ratio = (f"{rates['ff-compiled'] / rates['ff-before']:.1f}x" if "ff-compiled" in rates and "ff-before"
                 in rates else "")
        lines.append(f"| {domain} | {task} | " + " | ".join(cells) + f" | {ratio} |")
    DOC.write_text("\n".join(lines) + "\n")
    print(f"wrote {DOC}")


def main() -> None:
    if len(sys.argv) > 2 and sys.argv[1] == "--child":
        kind, domain, task, limit, out = sys.argv[2:7]
        (child_pymimir if kind == "pymimir" else child_ff)(domain, task, float(limit), out)
        return
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--domains", nargs="+", default=DOMAINS)
    ap.add_argument("--tasks", nargs="+", default=["medium/p01", "hard/p01"])
    ap.add_argument("--cores", nargs="+", default=CORES, choices=CORES)
    ap.add_argument("--limit", type=float, default=60.0)
    ap.add_argument("--baseline-src", help="src/ of the commit to measure as ff-before")
    ap.add_argument("--render", action="store_true")
    args = ap.parse_args()
    if not args.render:
        done = set()
        if RESULTS.exists():
            done = {(r["domain"], r["task"], r["core"]) for r in map(json.loads, RESULTS.read_text().splitlines())}
        RESULTS.parent.mkdir(parents=True, exist_ok=True)
        for domain in args.domains:
            for task in args.tasks:
                for core in args.cores:
                    if (domain, task, core) in done:
                        continue
                    row = run_core(core, domain, task, args.limit, args.baseline_src)
                    with RESULTS.open("a") as f:
                        f.write(json.dumps(row) + "\n")
                    print(json.dumps(row), flush=True)
    render()


if __name__ == "__main__":
    main()
