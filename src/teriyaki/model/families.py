"""The model families a checkpoint can hold: name -> "module:Class", imported on first use.

A checkpoint folder's config.json names its family (`"arch"`; the sequence checkpoints, which predate the
field, have none and say `"setting": "open-loop"` for the open-loop variant). `load_model` reads the name,
imports the class only then (so the paper's problems never import the relational model, torch or
transformers) and calls its `from_checkpoint`. A new family: a `Planner` subclass with `from_checkpoint`,
registered here with `register_family`, or by a package through the `teriyaki.model_families` entry point.
"""

from __future__ import annotations

import importlib
from pathlib import Path

from ..pddl import DomainModel, TeriyakiError
from .arch import checkpoint_arch, checkpoint_setting
from .base import Planner

AUTO = "auto"  # the fallback planner each family prefers (its `default_fallback`)
ENTRY_POINTS = "teriyaki.model_families"

FAMILIES: dict[str, str | type[Planner]] = {
    "sequence": "teriyaki.model.sequence.planner:NeuralPlanner",  # state-fed GPT over PDDL tokens
    "open-loop": "teriyaki.model.sequence.open_loop:OpenLoopPlanner",  # the paper's setting
    "open-loop-notes": "teriyaki.model.sequence.open_loop_notes:OpenLoopNotesPlanner",  # + its own state notes
    "relational": "teriyaki.model.relational.planner:RelationalPlanner",  # message passing over atoms
}


def register_family(name: str, target: str | type[Planner]) -> None:
    """Make checkpoints whose config says `"arch": name` load with `target` ("module:Class" or the class)."""
    FAMILIES[name] = target


def checkpoint_family(path: str | Path) -> str:
    """The family name of the checkpoint at `path` (a folder with config.json, or a relational DK file)."""
    arch = checkpoint_arch(path)
    if arch == "sequence":  # the open-loop variants share the sequence model's files, their setting says which
        setting = checkpoint_setting(path)
        return setting if setting in ("open-loop", "open-loop-notes") else arch
    return arch


def family_class(name: str) -> type[Planner]:
    """The planner class of family `name`, imported now."""
    target = FAMILIES.get(name)
    if target is None:
        from importlib.metadata import entry_points  # noqa: PLC0415 (~25 ms: only for a name not registered here)

        found = [ep for ep in entry_points(group=ENTRY_POINTS) if ep.name == name]
        if not found:
            raise TeriyakiError(f"model family {name!r} is not known (known: {', '.join(sorted(FAMILIES))})")
        target = FAMILIES[name] = found[0].value
    if isinstance(target, str):
        module, _, cls = target.partition(":")
        target = FAMILIES[name] = getattr(importlib.import_module(module), cls)
    return target


def load_model(path: str | Path, domain: DomainModel, fallback: str | None = AUTO, **options) -> Planner:
    """The planner saved at `path` for problems of `domain`. `fallback`: a symbolic planner's name, None, or
    "auto" (the family's own choice). Options the family does not take (e.g. `search` for a sequence model)
    and a `max_steps` of None (the family's own bound) are left out."""
    cls = family_class(checkpoint_family(path))
    kept = {k: v for k, v in options.items() if k in cls.options and not (k == "max_steps" and v is None)}
    return cls.from_checkpoint(Path(path), domain, cls.default_fallback if fallback == AUTO else fallback, **kept)
