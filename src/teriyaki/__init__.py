"""teriyaki: a PDDL domain in, a learned streaming action planner out."""

__version__ = "0.1.0"
