"""The names the registries answer to, in one module that imports nothing: the CLI builds its choices and help
from these, so start-up stays fast and help cannot drift; tests/test_cli_registry.py checks each tuple against
its registry."""

SYMBOLIC_PLANNERS = ("bfs", "gbfs", "ff", "fd", "fd-opt")  # planners.PLANNERS
FALLBACK_PLANNERS = ("bfs", "gbfs", "ff")  # those that plan from any state (the model's fallback; fd cannot)
BUILTIN_DOMAINS = ("joint_bar_macro", "joint_bar_no_macro", "blocksworld")  # domains.BUILTIN_DOMAINS
MODEL_FAMILIES = ("sequence", "open-loop", "open-loop-notes", "relational")  # model.families.FAMILIES
TRAINED_ARCHS = ("sequence", "relational")  # what `teriyaki train --arch` trains (open-loop: --open-loop)
SPEM_MODES = ("spem", "sense-plan-act", "naive")  # execution.spem.MODES
