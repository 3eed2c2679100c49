"""Fuzzed domain, problem and plan files: always a one-line error (exit 2 from the CLI), never a
traceback, a hang or a memory blow-up. The fuzzer runs as its own process under a 1 GiB memory limit
with a per-input time cap (tests/fuzz_readers.py); TERIYAKI_FUZZ_INPUTS sets its budget (CI: 400; the
nightly run in docs/testing.md: 10,000 and more)."""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
from pathlib import Path

import pytest
from fuzz_readers import mutate

HERE = Path(__file__).resolve().parent
IPC = Path(os.environ.get("TERIYAKI_IPC2023", HERE.parents[1] / "shared" / "ipc2023-learning"))


def test_fuzzed_readers_fail_only_by_rule() -> None:
    n = os.environ.get("TERIYAKI_FUZZ_INPUTS", "400")
    r = subprocess.run([sys.executable, str(HERE / "fuzz_readers.py"), n, "7"], capture_output=True, text=True,
                       timeout=1800)
    assert r.returncode == 0, r.stderr[-2000:]
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["inputs"] == int(n) and min(summary["counts"].values()) > 0
    assert summary["n_failures"] == 0, summary["failures"]


@pytest.mark.parametrize("seed", range(6))
def test_fuzzed_files_through_the_cli_are_one_line_errors(tmp_path: Path, seed: int) -> None:
    if not IPC.is_dir():
        pytest.skip(f"IPC 2023 data not found at {IPC}")
    rng = random.Random(seed)
    domain = IPC / "ferry" / "domain.pddl"
    problem = IPC / "ferry" / "training" / "easy" / "p01.pddl"
    plan = tmp_path / "plan"
    plan.write_text("0.001: (board car1 loc1)\n")
    target = [domain, problem, plan][seed % 3]
    for _ in range(50):  # a mutation that breaks the file (some leave it readable)
        broken = tmp_path / target.name
        broken.write_text(mutate(target.read_text(), rng) + " )(")
        files = [broken if f == target else f for f in (domain, problem, plan)]
        r = subprocess.run([sys.executable, "-m", "teriyaki.cli", "validate", *map(str, files)], capture_output=True,
                           text=True, timeout=120)
        if r.returncode == 2:
            break
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("teriyaki: error: ") and "Traceback" not in r.stderr
