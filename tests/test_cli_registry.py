"""The CLI's choices are the registries' keys, and a model family registered under a new name is found by
`teriyaki plan --model DIR` through the checkpoint's config alone."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from teriyaki import names
from teriyaki.cli import build_parser, main
from teriyaki.domains import BUILTIN_DOMAINS
from teriyaki.execution.spem import MODES
from teriyaki.model.base import Planner, PlanStream
from teriyaki.model.families import FAMILIES, register_family
from teriyaki.planners import PLANNERS

PROBLEM = next(iter(sorted(Path(__file__).resolve().parents[2].glob("shared/reference/test/problems/*.pddl"))),
               None)


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """Every (sub)command's parser by its path, e.g. 'dataset build'."""
    out = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                out[name] = sub
                out.update({f"{name} {k}": v for k, v in _subcommands(sub).items()})
    return out


def _choices(parser: argparse.ArgumentParser, option: str) -> set[str] | None:
    for action in parser._actions:
        if option in action.option_strings:
            return set(action.choices) if action.choices is not None else None
    return None


def test_areas_list_the_commands_they_add() -> None:
    from teriyaki.cli import AREAS

    for area, commands in AREAS.items():
        for command in commands:  # each command's parser alone: the add function named after it exists
            assert set(_subcommands(build_parser(command))) - {"dataset build"} == {command}, area
    assert set(_subcommands(build_parser())) - {"dataset build"} == {c for cs in AREAS.values() for c in cs}


def test_names_are_the_registries_keys() -> None:
    assert names.SYMBOLIC_PLANNERS == tuple(PLANNERS)
    assert names.BUILTIN_DOMAINS == tuple(BUILTIN_DOMAINS)
    assert names.MODEL_FAMILIES == tuple(FAMILIES)
    assert names.SPEM_MODES == MODES
    assert set(names.FALLBACK_PLANNERS) <= set(PLANNERS)


def test_cli_choices_come_from_the_registries() -> None:
    commands = _subcommands(build_parser())
    planners = set(PLANNERS)
    assert _choices(commands["solve"], "--planner") == planners | {"external"}
    assert _choices(commands["dataset build"], "--planner") == planners
    assert _choices(commands["evaluate"], "--planner") == planners | {"model"}
    assert _choices(commands["simulate"], "--planner") == planners | {"model"}
    assert _choices(commands["simulate"], "--mode") == set(MODES)
    assert _choices(commands["train"], "--arch") == set(names.TRAINED_ARCHS) <= set(FAMILIES)
    for name in ("plan", "evaluate", "simulate"):  # the model options: the same on every command that plans
        assert _choices(commands[name], "--fallback") == {"auto", *names.FALLBACK_PLANNERS}
        for option in ("--model", "--open-loop", "--no-mask", "--no-fallback", "--max-steps", "--no-search"):
            assert any(option in a.option_strings for a in commands[name]._actions), (name, option)
    for name in ("validate", "solve", "plan"):  # built-in names in the help, all of them
        domain_help = next(a.help for a in commands[name]._actions if a.dest == "domain")
        assert all(d in domain_help for d in BUILTIN_DOMAINS), name


def test_an_option_the_family_lacks_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    code = main(["train", "--data", str(tmp_path), "--out", str(tmp_path / "m"), "--hidden", "32"])
    assert code == 2
    assert "--hidden does not apply here" in capsys.readouterr().err


class _ToyStream(PlanStream):
    """Plans with bfs (the toy family's 'model'), through the shared fallback path."""

    def _run(self):
        t0 = 0.0
        yield from self._fallback(t0, None)
        self.summary.stop_reason = "goal" if self.summary.reached_goal else "no-plan"


class ToyPlanner(Planner):
    stream_type = _ToyStream
    default_fallback = "gbfs"
    options = frozenset({"mask"})
    loaded: list[tuple[Path, str | None, dict]] = []

    def __init__(self, fallback: str | None) -> None:
        self.fallback = fallback

    @classmethod
    def from_checkpoint(cls, path, domain, fallback, **options) -> ToyPlanner:
        cls.loaded.append((path, fallback, options))
        return cls("bfs")


@pytest.mark.skipif(PROBLEM is None, reason="needs ../shared/reference")
def test_a_new_family_is_found_through_its_checkpoint_config(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    (tmp_path / "config.json").write_text(json.dumps({"arch": "toy-family"}))
    register_family("toy-family", ToyPlanner)
    try:
        code = main(["plan", "joint_bar_macro", str(PROBLEM), "--model", str(tmp_path), "--no-search", "--json"])
    finally:
        del FAMILIES["toy-family"]
    out = capsys.readouterr().out.splitlines()
    assert code == 0
    assert ToyPlanner.loaded == [(tmp_path, "gbfs", {"mask": True})]  # auto -> the family's own; no `search`
    assert json.loads(out[-1])["reached_goal"] and out[0].startswith("0.00100: (")


def test_an_unknown_family_is_one_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    if PROBLEM is None:
        pytest.skip("needs ../shared/reference")
    (tmp_path / "config.json").write_text(json.dumps({"arch": "no-such-family"}))
    assert main(["plan", "joint_bar_macro", str(PROBLEM), "--model", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "model family 'no-such-family' is not known" in err
