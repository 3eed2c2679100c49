"""The one compiled kernel: the FF heuristic's inner loop (src/teriyaki/planners/_ffcore.c).

`optional=True`: where no C compiler is found the install still succeeds and `ff` falls back to its numpy
version (same results, ~20x slower per state); `teriyaki solve --planner ff` says which one ran.
Everything else is configured in pyproject.toml.
"""

from setuptools import Extension, setup

setup(ext_modules=[Extension("teriyaki.planners._ffcore", ["src/teriyaki/planners/_ffcore.c"],
                             extra_compile_args=["-O2"], optional=True)])
