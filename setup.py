"""The two compiled kernels: the FF heuristic's inner loop (src/teriyaki/planners/_ffcore.c) and the relational
network's message layer (src/teriyaki/model/relational/_mpcore.c).

`optional=True`: where no C compiler is found the install still succeeds and both fall back to numpy (same
results; ff ~20x, a greedy policy step on hard tasks ~3x slower); `teriyaki solve --planner ff` says which ran.
Everything else is configured in pyproject.toml.
"""

from setuptools import Extension, setup

setup(ext_modules=[Extension("teriyaki.planners._ffcore", ["src/teriyaki/planners/_ffcore.c"],
                             extra_compile_args=["-O2"], optional=True),
                   Extension("teriyaki.model.relational._mpcore", ["src/teriyaki/model/relational/_mpcore.c"],
                             extra_compile_args=["-O3"], optional=True)])
