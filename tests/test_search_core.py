"""The search core at scale: the compiled FF kernel equals the numpy one state by state, the index-keyed
successor generator equals a brute-force scan in both of its modes, and lazily built action masks equal
masks built from the index tuples, on random walks over all ten IPC domains and joint_bar."""

from __future__ import annotations

import pytest
from conftest import PROBLEMS
from test_relaxed import DOMAINS, ipc_task, random_states

from teriyaki.domains import resolve_domain
from teriyaki.pddl import Task, actions
from teriyaki.pddl.plan import Step
from teriyaki.pddl.validate import validate
from teriyaki.planners import PLANNERS
from teriyaki.planners.compiled_ff import CompiledFF, compiled_available
from teriyaki.planners.relaxed import FF

needs_kernel = pytest.mark.skipif(not compiled_available(), reason="the _ffcore extension was not built")


def joint_bar_task() -> Task:
    return Task.from_files(resolve_domain("joint_bar_macro"), sorted(PROBLEMS.glob("*.pddl"))[0])


@needs_kernel
@pytest.mark.parametrize("domain", DOMAINS)
def test_compiled_ff_equals_numpy_ff(domain: str) -> None:
    task = ipc_task(domain, "medium" if domain in ("blocksworld", "ferry", "miconic") else "easy")
    numpy_ff, compiled = FF(task), CompiledFF(task)
    for s in random_states(task, 60, seed=3):
        assert compiled.evaluate(s) == numpy_ff.evaluate(s)


@needs_kernel
def test_compiled_ff_on_conditional_effects(reference) -> None:
    task = joint_bar_task()
    numpy_ff, compiled = FF(task), CompiledFF(task)
    for s in random_states(task, 60, seed=4):
        assert compiled.evaluate(s) == numpy_ff.evaluate(s)


@pytest.mark.parametrize("domain", DOMAINS)
@pytest.mark.parametrize("small", [True, False])
def test_successor_generator_equals_a_scan(domain: str, small: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    # small=False forces the large-task mode (atom-index keys, bits read from one to_bytes copy).
    monkeypatch.setattr(actions, "_SMALL_TASK_ATOMS", 10**9 if small else 0)
    monkeypatch.setattr(actions, "MASK_CACHE_BITS", 10**9 if small else 8)  # large: masks rebuilt per use
    first = ipc_task(domain)
    first.domain.grounding_cache.clear()
    try:
        task = Task(first.domain, first.problem)  # a fresh grounding under the patched constants
        assert task._generator.small is small
        for s in random_states(task, 40, seed=5):
            scan = [a for a in task.actions if a.pre.holds(s)]
            assert task.applicable_actions(s) == scan
            for a in scan[:20]:
                assert a.add == sum(1 << i for i in a.add_atoms) and a.delete == sum(1 << i for i in a.del_atoms)
    finally:
        first.domain.grounding_cache.clear()  # no other test may see a grounding made under the patch


@needs_kernel
@pytest.mark.parametrize("domain", ["childsnack", "rovers", "floortile"])
def test_ff_plans_on_the_compiled_kernel_are_valid(domain: str) -> None:
    task = ipc_task(domain)
    result = PLANNERS["ff"](task, time_limit=60)
    assert result.plan is not None and result.stats["kernel"] == "c"
    assert validate(task, [Step(a.name, a.args) for a in result.plan]).valid


def test_a_missing_compiled_kernel_is_a_one_line_error(tmp_path) -> None:
    import os
    import subprocess
    import sys

    from test_relaxed import IPC

    task = IPC / "ferry" / "testing" / "easy" / "p01.pddl"
    if not task.exists():
        pytest.skip(f"IPC 2023 data not found at {IPC}")
    # The extension made unimportable, as on a machine that had no C compiler at install time.
    code = ("import sys; sys.modules['teriyaki.planners._ffcore'] = None; from teriyaki.cli import main; "
            "sys.exit(main(sys.argv[1:]))")
    args = [sys.executable, "-c", code, "solve", str(IPC / "ferry" / "domain.pddl"), str(task), "--planner", "ff"]
    forced = subprocess.run(args, capture_output=True, text=True, timeout=120, env={**os.environ, "TERIYAKI_FF": "c"})
    assert forced.returncode == 2 and forced.stderr.count("\n") == 1 and "_ffcore" in forced.stderr
    fallback = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert fallback.returncode == 0 and "numpy FF kernel" in fallback.stderr
