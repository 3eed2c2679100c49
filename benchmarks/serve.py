"""Serving figures: first action seen by an HTTP client of a warm `teriyaki serve`, concurrent streaming
clients, and the cold-process breakdown of `teriyaki plan` and `teriyaki solve`.

    python benchmarks/serve.py [--problems N] [--clients 50] [--json reports/serve.json]

Prints side-by-side figures against the issue's targets and the paper's (GPT-3: 0.815 s mean to the
first action; Probe: 1.57 s median per MACRO problem as a process). Nothing here is asserted in tests.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx

from teriyaki.domains import resolve_domain
from teriyaki.pddl import Task
from teriyaki.pddl.plan import parse_plan
from teriyaki.pddl.validate import validate

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = Path(os.environ.get("TERIYAKI_REFERENCE", ROOT.parent / "shared" / "reference"))
PROBLEMS = sorted((REFERENCE / "test" / "problems").glob("*.pddl"))


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q / 100 * (len(xs) - 1))))]


def start_server() -> tuple[subprocess.Popen, str]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "teriyaki.cli", "serve", "--port", str(port)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    while True:
        try:
            if httpx.get(url + "/healthz", timeout=1).status_code == 200:
                return proc, url
        except httpx.TransportError:
            time.sleep(0.1)


def one_plan(client: httpx.Client, url: str, domain: str, problem: Path) -> tuple[float, float, list[str], dict]:
    """(first action s, whole plan s, IPC lines, summary), timed at the client from the request's start."""
    t0 = time.perf_counter()
    first, lines, summary = None, [], {}
    with client.stream("POST", url + "/v1/plan", json={"domain": domain, "problem": problem.read_text()}) as r:
        r.raise_for_status()
        for line in r.iter_lines():
            if not line:
                continue
            event = json.loads(line)
            if event["type"] == "action":
                first = first if first is not None else time.perf_counter() - t0
                lines.append(event["line"])
            else:
                summary = event
    return first if first is not None else float("nan"), time.perf_counter() - t0, lines, summary


def sequential(url: str, domain: str, problems: list[Path]) -> dict:
    task_domain = resolve_domain(domain)
    firsts, totals, invalid, empty = [], [], 0, 0
    with httpx.Client(timeout=60) as client:
        one_plan(client, url, domain, problems[0])  # connection and caches warm
        for f in problems:
            first, total, lines, summary = one_plan(client, url, domain, f)
            if lines:
                firsts.append(first)
            empty += not lines  # the goal already holds: no first action to time
            totals.append(total)
            invalid += not (summary.get("reached_goal") and
                            validate(Task.from_files(task_domain, f), parse_plan("\n".join(lines))).valid)
    return {"domain": domain, "problems": len(problems), "invalid": invalid, "empty_plans": empty,
            "first_ms_median": 1000 * statistics.median(firsts), "first_ms_p99": 1000 * pct(firsts, 99),
            "first_ms_mean": 1000 * statistics.mean(firsts), "plan_ms_median": 1000 * statistics.median(totals)}


def concurrent(url: str, domain: str, problems: list[Path], clients: int) -> dict:
    task_domain = resolve_domain(domain)
    firsts: list[float] = []
    errors: list[str] = []
    invalid = 0
    lock = threading.Lock()
    barrier = threading.Barrier(clients)

    def run(i: int) -> None:
        nonlocal invalid
        f = problems[i % len(problems)]
        try:
            with httpx.Client(timeout=120) as client:
                barrier.wait()
                first, _, lines, summary = one_plan(client, url, domain, f)
            ok = summary.get("reached_goal") and validate(Task.from_files(task_domain, f),
                                                          parse_plan("\n".join(lines))).valid
            with lock:
                if lines:
                    firsts.append(first)
                invalid += not ok
        except Exception as e:  # noqa: BLE001 (counted and printed)
            with lock:
                errors.append(f"{type(e).__name__}: {e}")

    t0 = time.perf_counter()
    threads = [threading.Thread(target=run, args=(i,)) for i in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return {"clients": clients, "errors": len(errors), "error_examples": errors[:3], "invalid": invalid,
            "first_ms_median": 1000 * statistics.median(firsts) if firsts else None,
            "first_ms_p99": 1000 * pct(firsts, 99) if firsts else None, "wall_s": time.perf_counter() - t0}


COLD = r"""
import time, sys
t0 = time.perf_counter()
from teriyaki.domains import resolve_domain
from teriyaki.pddl import Task
t_imports_pddl = time.perf_counter()
from teriyaki.model.shipped import load_planner
t_imports = time.perf_counter()
domain = resolve_domain("joint_bar_macro")
task = Task.from_files(domain, sys.argv[1])
t_ground = time.perf_counter()
planner = load_planner("joint_bar_macro", domain)
t_load = time.perf_counter()
stream = planner.plan(task)
next(stream)
t_first = time.perf_counter()
print(t_imports_pddl - t0, t_imports - t_imports_pddl, t_ground - t_imports, t_load - t_ground, t_first - t_load,
      int("torch" in sys.modules))
"""


def cold(problems: list[Path], n: int = 10) -> dict:
    """Per phase, medians over `n` cold processes; and whole `teriyaki plan` / `solve` processes."""
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    phases = []
    for f in problems[:n]:
        out = subprocess.run([sys.executable, "-c", COLD, str(f)], capture_output=True, text=True, env=env,
                             check=True).stdout.split()
        phases.append([float(x) for x in out])
    names = ["import_teriyaki_pddl", "import_model", "parse_and_ground", "load_model", "first_action"]
    breakdown = {k: 1000 * statistics.median(p[i] for p in phases) for i, k in enumerate(names)}
    breakdown["torch_imported"] = any(p[-1] for p in phases)

    def process_ms(cmd: list[str], marker: str | None) -> float:
        times = []
        for f in problems[:n]:
            t0 = time.perf_counter()
            proc = subprocess.Popen([*cmd, str(f)], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                                    env=env)
            if marker is not None:
                proc.stdout.readline()  # the first printed action
                times.append(time.perf_counter() - t0)
                proc.communicate()
            else:
                proc.communicate()
                times.append(time.perf_counter() - t0)
        return 1000 * statistics.median(times)

    teriyaki = [str(Path(sys.executable).parent / "teriyaki")]
    return {"breakdown_ms": breakdown,
            "plan_first_action_ms": process_ms(teriyaki + ["plan", "joint_bar_macro"], "first"),
            "solve_gbfs_process_ms": process_ms(teriyaki + ["solve", "--planner", "gbfs", "joint_bar_macro"], None)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--problems", type=int, default=1000)
    ap.add_argument("--clients", type=int, default=50)
    ap.add_argument("--cold", type=int, default=10, help="cold processes per figure")
    ap.add_argument("--json", help="write the figures here")
    ap.add_argument("--cold-only", action="store_true", help="only the cold-process figures")
    args = ap.parse_args()
    problems = PROBLEMS[: args.problems]
    if args.cold_only:
        print(json.dumps(cold(PROBLEMS, args.cold)))
        return
    proc, url = start_server()
    try:
        seq = {d: sequential(url, d, problems) for d in ("joint_bar_macro", "joint_bar_no_macro")}
        conc = concurrent(url, "joint_bar_macro", problems, args.clients)
    finally:
        proc.terminate()
        proc.wait()
    cold_figures = cold(PROBLEMS, args.cold)
    report = {"sequential": seq, "concurrent": conc, "cold": cold_figures, "cpu_count": os.cpu_count()}
    m = seq["joint_bar_macro"]
    print(f"warm server, MACRO, {m['problems']} problems: first action median {m['first_ms_median']:.1f} ms "
          f"(target <= 20), p99 {m['first_ms_p99']:.1f} ms (target <= 50); paper GPT-3 mean 815 ms -> "
          f"{815 / m['first_ms_mean']:.0f}x; invalid {m['invalid']}")
    n = seq["joint_bar_no_macro"]
    print(f"warm server, NO-MACRO: first action median {n['first_ms_median']:.1f} ms, p99 {n['first_ms_p99']:.1f} ms;"
          f" invalid {n['invalid']}")
    print(f"{conc['clients']} concurrent streams: {conc['errors']} errors, {conc['invalid']} invalid, first action "
          f"median {conc['first_ms_median']:.1f} ms, p99 {conc['first_ms_p99']:.1f} ms, {conc['wall_s']:.2f} s in all")
    c = cold_figures
    phases = ", ".join(f"{k} {v:.0f}" for k, v in c["breakdown_ms"].items() if k != "torch_imported")
    phases += f"; torch imported: {c['breakdown_ms']['torch_imported']}"
    print(f"cold `teriyaki plan` phases (ms, median): {phases}")
    print(f"cold `teriyaki plan` to the first printed action: {c['plan_first_action_ms']:.0f} ms (target <= 500)")
    print(f"cold `teriyaki solve --planner gbfs`: {c['solve_gbfs_process_ms']:.0f} ms per process (target <= 200; "
          f"Probe 1570 ms -> {1570 / c['solve_gbfs_process_ms']:.1f}x)")
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    main()
