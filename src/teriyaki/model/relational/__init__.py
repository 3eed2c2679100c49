"""The relational model family: a policy over the engine's ground atoms and actions with no per-object
identity, so one model plans problems with any object names and any number of objects.

Names are imported on first use: planning (`RelationalPlanner`, the numpy forward pass) never imports torch;
training and the torch checkpoints (`load_relational`, `save_relational`) do.
"""

from __future__ import annotations

import importlib

_EXPORTS = {"RelationalPlanner": ".planner", "load_numpy_relational": ".numpy_net", "checkpoint_arch": ".checkpoint",
            "load_relational": ".checkpoint", "save_relational": ".checkpoint"}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name], __name__), name)
