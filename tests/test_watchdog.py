"""The watchdog keeps a wall-clock limit whatever the work does: the child and everything it started are
killed, what was written atomically before the kill stays, and plan-task / solve keep their limits."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from teriyaki.pddl import Task, load_domain, load_problem
from teriyaki.pddl.plan import read_plan
from teriyaki.pddl.validate import validate
from teriyaki.watchdog import process_age, run_within

IPC = Path(os.environ.get("TERIYAKI_IPC", Path(__file__).resolve().parents[2] / "shared" / "ipc2023-learning"))
DK = Path(__file__).resolve().parents[1] / "trained" / "ipc2023"


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not hasattr(os, "fork") or not Path("/proc").is_dir(), reason="needs fork and /proc")
def test_a_child_stuck_anywhere_is_killed_with_its_descendants(tmp_path: Path) -> None:
    marker = tmp_path / "pid"

    def stuck(deadline: float) -> int:
        sleeper = subprocess.Popen(["sleep", "60"], start_new_session=True)  # its own session, like FD's
        marker.write_text(str(sleeper.pid))
        while True:  # ignores the deadline, as a long grounding would
            time.sleep(0.01)

    # The limit counts from this process's start; the kill comes kill_margin (<= 2 s) before it, so >= 1 s from now.
    outcome = run_within(process_age() + 3.0, stuck)
    assert outcome.code is None
    pid = int(marker.read_text())
    for _ in range(100):
        if not _alive(pid):
            break
        time.sleep(0.01)
    assert not _alive(pid)


def test_a_child_that_finishes_returns_its_exit_code(tmp_path: Path) -> None:
    out = tmp_path / "out"
    outcome = run_within(process_age() + 30.0, lambda deadline: out.write_text(str(deadline > time.monotonic()))
                         and 3)
    assert outcome.code == 3 and out.read_text() == "True"
    assert run_within(None, lambda deadline: 5).code == 5


def test_plan_task_keeps_a_tiny_limit_on_a_hard_task(tmp_path: Path) -> None:
    domain, task_file = IPC / "transport" / "domain.pddl", IPC / "transport" / "testing" / "hard" / "p01.pddl"
    if not task_file.exists():
        pytest.skip(f"IPC 2023 hard tasks not found at {IPC}")
    stale = tmp_path / "plan.1"
    stale.write_text("an old file: not this run's plan\n")
    os.utime(stale, (0, 0))
    r = subprocess.run([sys.executable, "-m", "teriyaki.cli", "plan-task", str(DK / "transport.dk"), str(domain),
                        str(task_file), str(tmp_path / "plan"), "--time-limit", "3"],
                       capture_output=True, text=True, timeout=120)
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    # Grounding this task takes far longer than 3 s here: the watchdog stops it and no plan of this run exists.
    assert r.returncode == 1 and not summary["solved"] and "watchdog" in summary["stop_reason"]
    assert stale.read_text().startswith("an old file") and not list(tmp_path.glob(".*.tmp"))


def test_plan_task_reports_the_plan_it_wrote_before_the_limit(tmp_path: Path) -> None:
    domain, task_file = IPC / "ferry" / "domain.pddl", IPC / "ferry" / "testing" / "easy" / "p01.pddl"
    if not task_file.exists():
        pytest.skip(f"IPC 2023 data not found at {IPC}")
    r = subprocess.run([sys.executable, "-m", "teriyaki.cli", "plan-task", str(DK / "ferry.dk"), str(domain),
                        str(task_file), str(tmp_path / "plan"), "--time-limit", "20", "--improve-time", "5"],
                       capture_output=True, text=True, timeout=120)
    # --improve-time 5 asks for more than the limit: the improvement phase is cut by the deadline or the
    # watchdog, and whichever ended it, PLAN.1 is there and valid.
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    d = load_domain(domain)
    task = Task(d, load_problem(task_file, d))
    assert summary["solved"] and validate(task, read_plan(tmp_path / "plan.1")).valid
    assert summary["steps"] == len(read_plan(summary["plan_file"]))
