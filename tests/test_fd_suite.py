"""A few tasks of Fast Downward's satisficing suite (../shared/fd-benchmarks), one per feature the field's files use:
upper-case files (blocks, schedule), upper-case object names in a lower-case plan (satellite p16), `either`
(storage), `object` re-declared (assembly), derived predicates (psr-middle; optical-telegraphs, which does not
declare them), action costs (elevators, woodworking). Each is read and grounded; Fast Downward's lama-first plan
(stored in tests/data/fd_suite, written by `fast-downward.py --alias lama-first`) is valid at the cost FD printed
(and VAL's, where VAL is installed), and a damaged copy (its middle action dropped) is invalid for both.
The suite's own figures come from benchmarks/pddl_suite.py, not from here."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REFERENCE

from teriyaki.pddl import Task
from teriyaki.pddl.plan import parse_plan
from teriyaki.pddl.validate import validate

ARCHIVE = REFERENCE.parent / "fd-benchmarks" / "fd-benchmarks.tar.xz"
PLANS = sorted((Path(__file__).parent / "data" / "fd_suite").glob("*.plan"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from pddl_suite import domain_file, val_verdict  # noqa: E402 (the benchmark's helpers: one way to find and check)


@pytest.fixture(scope="module")
def suite(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if not ARCHIVE.exists():
        pytest.skip(f"the suite's archive is not at {ARCHIVE}")
    out = tmp_path_factory.mktemp("suite")
    domains = sorted({p.name.split("--")[0] for p in PLANS})
    subprocess.run(["tar", "-xJf", str(ARCHIVE), "-C", str(out), *(f"fd-benchmarks/{d}" for d in domains)],
                   check=True, timeout=300)
    return out / "fd-benchmarks"


def files(suite: Path, plan: Path) -> tuple[Path, Path]:
    name, task = plan.stem.split("--")
    problem = suite / name / f"{task}.pddl"
    return domain_file(suite / name, problem), problem


def test_the_stored_plans_cover_every_feature() -> None:
    names = {p.name.split("--")[0] for p in PLANS}
    assert {"blocks", "satellite", "storage", "assembly", "psr-middle", "optical-telegraphs",
            "elevators-sat08-strips", "woodworking-sat08-strips", "schedule"} <= names


@pytest.mark.parametrize("plan", PLANS, ids=lambda p: p.stem)
def test_fd_plans_valid_at_fds_cost_and_damaged_copies_invalid(suite: Path, plan: Path, tmp_path: Path) -> None:
    domain, problem = files(suite, plan)
    task = Task.from_files(domain, problem)
    text = plan.read_text()
    fd_cost = float(re.search(r"; cost = (\d+)", text).group(1))
    result = validate(task, parse_plan(text))
    assert result.valid, result.failure
    assert result.cost == fd_cost
    verdict = val_verdict(domain, problem, plan)  # (None, None) without VAL
    if verdict[0] is not None:
        assert verdict == (True, fd_cost)
    steps = [line for line in text.splitlines() if line.startswith("(")]
    damaged = tmp_path / "damaged.plan"
    damaged.write_text("\n".join(steps[:len(steps) // 2] + steps[len(steps) // 2 + 1:]) + "\n")
    assert not validate(task, parse_plan(damaged.read_text())).valid
    verdict = val_verdict(domain, problem, damaged)
    assert verdict[0] in (None, False)
