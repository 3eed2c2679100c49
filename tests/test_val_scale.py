"""VAL agreement at scale: valid plans from our planners (ff, and Fast Downward lama-first where it is
installed) on the ten IPC 2023 domains and joint_bar NO-MACRO, and as many corrupted copies (an action
dropped, two swapped, one duplicated, an argument changed, the plan truncated): every verdict of our
validator must be VAL's. VAL's output is read (it exits 0 on a bad plan line, see test_val_agreement)."""

from __future__ import annotations

import os
import random
from pathlib import Path

import pytest
from conftest import PROBLEMS, REF_DOMAINS
from test_val_agreement import val_verdict

from teriyaki.pddl import Task, load_domain
from teriyaki.pddl.plan import Step, format_plan, read_plan
from teriyaki.pddl.validate import validate
from teriyaki.planners import PLANNERS
from teriyaki.planners.external import fast_downward_driver

IPC = Path(os.environ.get("TERIYAKI_IPC2023", Path(__file__).resolve().parents[2] / "shared" / "ipc2023-learning"))
IPC_DOMAINS = ["blocksworld", "childsnack", "ferry", "floortile", "miconic", "rovers", "satellite", "sokoban",
               "spanner", "transport"]
TASKS_PER_DOMAIN = 10  # training tasks p01..p10: small, solved in well under a second


def corrupt(task: Task, plan: list[Step], rng: random.Random) -> list[Step]:
    kind = rng.choice(["drop", "swap", "duplicate", "argument", "truncate"])
    out = list(plan)
    i = rng.randrange(len(out))
    if kind == "drop" or len(out) < 2:
        del out[i]
    elif kind == "swap":
        j = rng.randrange(len(out))
        out[i], out[j] = out[j], out[i]
    elif kind == "duplicate":
        out.insert(i, out[i])
    elif kind == "argument":
        objects = sorted(task.objects)
        args = list(out[i].args)
        k = rng.randrange(len(args)) if args else None
        if k is not None:
            args[k] = rng.choice([o for o in objects if o != args[k]] or objects)
        out[i] = Step(out[i].name, tuple(args))
    else:
        out = out[: rng.randrange(len(out))]
    return out


def cases(fd: bool) -> list[tuple[str, Path, Path, list[str]]]:
    """(name, domain, problem, planners). Fast Downward grounds joint_bar's conditional effects slowly
    (~8 s a problem), so joint_bar gets ff only, on twice as many problems."""
    ipc_planners = ["ff", "fd"] if fd else ["ff"]
    per_domain = TASKS_PER_DOMAIN if fd else 2 * TASKS_PER_DOMAIN
    out = []
    for d in IPC_DOMAINS:
        for k in range(1, per_domain + 1):
            out.append((d, IPC / d / "domain.pddl", IPC / d / "training" / "easy" / f"p{k:02d}.pddl", ipc_planners))
    for problem in sorted(PROBLEMS.glob("*.pddl"))[:2 * TASKS_PER_DOMAIN]:
        out.append(("joint_bar_no_macro", REF_DOMAINS["no_macro"], problem, ["ff"]))
    return out


@pytest.mark.slow
def test_val_agrees_on_hundreds_of_valid_and_corrupted_plans(tmp_path: Path) -> None:
    if not IPC.is_dir():
        pytest.skip(f"IPC 2023 data not found at {IPC}")
    rng = random.Random(0)
    counts = {"valid": 0, "invalid": 0}
    domains = set()
    for n, (name, domain_file, problem, planners) in enumerate(cases(fast_downward_driver() is not None)):
        task = Task.from_files(load_domain(domain_file), problem)
        for planner in planners:
            plan = PLANNERS[planner](task, time_limit=30).plan
            if not plan:
                continue
            steps = [Step(a.name, a.args) for a in plan]
            for k, variant in enumerate([steps, corrupt(task, steps, rng), corrupt(task, steps, rng)]):
                f = tmp_path / f"{n}.{planner}.{k}.plan"
                f.write_text(format_plan(variant))
                ours = validate(task, read_plan(f)).valid
                assert ours == val_verdict(domain_file, problem, f), f"{name} {problem.name} {f.name}: ours={ours}"
                counts["valid" if ours else "invalid"] += 1
                domains.add(name)
    assert counts["valid"] >= 200 and counts["invalid"] >= 200, counts
    assert len(domains) == 11
