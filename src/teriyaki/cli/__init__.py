"""The `teriyaki` command line. Bad input: one line `teriyaki: error: FILE:LINE: what`, exit code 2.

One module per area (`symbolic`, `training`, `planning`, `ipc`, `serving`), one `add_*` and one `run_*`
function per command; shared options in `options.py`. Choices come from the registries' names (`names.py`)
and defaults from the config dataclasses, so neither is written twice. Commands import their work on first
use, so `teriyaki --help` and a cold `teriyaki plan` stay fast.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from ..pddl.errors import TeriyakiError

EXIT_BAD_INPUT = 2
INFERENCE_COMMANDS = ("plan", "evaluate", "simulate", "report", "plan-task", "serve")
# Each area module and the commands its COMMANDS add (tests/test_cli_registry.py checks the two agree); a
# command line imports only its own area, so `teriyaki plan` never builds the training commands' help.
AREAS = {"symbolic": ("validate", "solve", "generate"), "training": ("dataset", "train"),
         "planning": ("plan", "evaluate", "simulate", "report"), "ipc": ("learn", "plan-task"),
         "serving": ("serve",), "byo": ("pipeline",)}


def _inference_threads() -> None:
    """Decoding a 0.35M-parameter model is fastest on one thread, and several processes each using every
    core slow one another ~50x (measured on 2 cores). Set before torch is imported; a user's
    OMP_NUM_THREADS wins."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command (each area's `COMMANDS` add theirs), or of `command` alone (its area's
    module imported, no other: a cold `teriyaki plan` builds one parser)."""
    p = argparse.ArgumentParser(prog="teriyaki", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    for area, commands in AREAS.items():
        if command is None or command in commands:
            for add in importlib.import_module(f"{__name__}.{area}").COMMANDS:
                if command is None or add.__name__ == "add_" + command.replace("-", "_"):
                    add(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Run one command; the exit code: 0 done, 1 no plan / invalid, 2 bad input, 130 interrupted."""
    argv = sys.argv[1:] if argv is None else argv
    known = {c for commands in AREAS.values() for c in commands}
    args = build_parser(argv[0] if argv and argv[0] in known else None).parse_args(argv)
    if args.command in INFERENCE_COMMANDS:
        _inference_threads()
    limit = getattr(args, "wall_limit", lambda a: None)(args)
    if limit is None:
        return _dispatch(args, float("inf"))
    # A limit is kept by a watchdog process, whatever phase the work is in (parse, ground, search, ...).
    from ..watchdog import run_within

    outcome = run_within(limit, lambda deadline: _dispatch(args, deadline))
    return outcome.code if outcome.code is not None else args.on_limit(args, outcome.seconds)


def _dispatch(args: argparse.Namespace, deadline: float) -> int:
    """Runs the command; `deadline` (time.monotonic) is when the watchdog kills it, inf without a limit."""
    args.deadline = deadline
    try:
        return args.func(args)
    except TeriyakiError as e:
        print(f"teriyaki: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MemoryError:
        print("teriyaki: error: out of memory (the task is too large for the memory limit)", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RuntimeError as e:  # torch reports a failed CPU allocation as a RuntimeError
        if "alloc" not in str(e):
            raise
        print("teriyaki: error: out of memory (the task is too large for the memory limit)", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("teriyaki: interrupted", file=sys.stderr)
        return 130
