"""Ground actions read back from the disk cache are the ones grounding makes, and a broken file is ignored."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import PROBLEMS, REFERENCE

from teriyaki.domains import resolve_domain
from teriyaki.pddl import Task, load_domain

IPC = REFERENCE.parent / "ipc2023-learning"


def fields(task: Task) -> tuple:
    actions = [(a.id, a.name, a.args, a.pre_formula, a.add_atoms, a.del_atoms,
                [(e.cond.pos, e.cond.neg, e.cond.rest, e.add, e.delete) for e in a.cond_effects])
               for a in task.actions]
    return task.atoms, actions, task.init, task.goal.pos, task.goal.neg


def fresh(domain_source, problem: Path, cache: Path, monkeypatch: pytest.MonkeyPatch) -> Task:
    """A task grounded in a new domain object (no in-memory grounding), with the disk cache at `cache`."""
    monkeypatch.setenv("TERIYAKI_CACHE_DIR", str(cache))
    domain = resolve_domain(domain_source) if isinstance(domain_source, str) else load_domain(domain_source)
    domain.grounding_cache.clear()
    return Task.from_files(domain, problem)


@pytest.mark.parametrize("source", ["joint_bar_macro", "joint_bar_no_macro", "ipc"])
def test_the_cached_grounding_is_the_grounding(source: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    if source == "ipc":
        if not IPC.is_dir():
            pytest.skip(f"no IPC data at {IPC}")
        source = IPC / "ferry" / "domain.pddl"
        problem = sorted((IPC / "ferry" / "testing" / "medium").glob("*.pddl"))[0]
    else:
        problem = sorted(PROBLEMS.glob("*.pddl"))[7]
    monkeypatch.setattr("teriyaki.pddl.ground_cache.MIN_SECONDS", 0.0)  # store even a fast grounding
    grounded = fresh(source, problem, tmp_path / "cache", monkeypatch)
    assert list((tmp_path / "cache").glob("ground-*.marshal"))  # it was stored
    again = fresh(source, problem, tmp_path / "cache", monkeypatch)  # read back
    assert fields(again) == fields(grounded)
    state = grounded.init
    for _ in range(5):  # the simulator agrees along a path
        assert [str(a) for a in again.applicable_actions(state)] == [str(a) for a in grounded.applicable_actions(state)]
        a = grounded.applicable_actions(state)[0]
        assert again.apply(state, again.action_index[(a.name, a.args)]) == grounded.apply(state, a)
        state = grounded.apply(state, a)


def test_a_broken_cache_file_is_ground_again(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    problem = sorted(PROBLEMS.glob("*.pddl"))[3]
    first = fresh("joint_bar_macro", problem, tmp_path, monkeypatch)
    (stored,) = tmp_path.glob("ground-*.marshal")
    stored.write_bytes(b"\x00not marshal")
    assert fields(fresh("joint_bar_macro", problem, tmp_path, monkeypatch)) == fields(first)
    monkeypatch.setenv("TERIYAKI_CACHE_DIR", "off")
    domain = resolve_domain("joint_bar_macro")
    domain.grounding_cache.clear()
    assert fields(Task.from_files(domain, problem)) == fields(first)
