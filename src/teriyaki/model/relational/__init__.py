"""The relational model family: a policy over the engine's ground atoms and actions with no per-object
identity, so one model plans problems with any object names and any number of objects."""

from .checkpoint import checkpoint_arch, load_relational, save_relational
from .planner import RelationalPlanner

__all__ = ["RelationalPlanner", "checkpoint_arch", "load_relational", "save_relational"]
