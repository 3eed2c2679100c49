"""The PDDL engine: reading (our own reader, pddl/read_*.py), grounding, the simulator, plans, validation.

This package is the ground floor: it imports nothing else of teriyaki.
"""

from .errors import PDDLError, PlanError, TeriyakiError
from .lifted import DomainModel, ProblemModel
from .syntax import load_domain, load_domain_text, load_problem, load_problem_text
from .task import GroundAction, State, Task, atom_ids

__all__ = [
    "DomainModel", "GroundAction", "PDDLError", "PlanError", "ProblemModel", "State", "Task", "TeriyakiError",
    "atom_ids", "load_domain", "load_domain_text", "load_problem", "load_problem_text",
]
