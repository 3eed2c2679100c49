"""What several commands share: argument helpers whose choices come from the registries' names (`names.py`),
the model options of every command that plans, and `given`, which passes on only what the user gave, so
that every default lives in one config dataclass (or function signature) and nowhere here."""

from __future__ import annotations

import argparse
import dataclasses
import time

from ..names import BUILTIN_DOMAINS, FALLBACK_PLANNERS
from ..pddl.errors import TeriyakiError

DOMAIN_HELP = f"domain file or built-in name ({', '.join(BUILTIN_DOMAINS)})"
FAMILY_HELP = f"built-in family ({', '.join(BUILTIN_DOMAINS)}) or a domain file"
FALLBACK_CHOICES = ("auto", *FALLBACK_PLANNERS)


def default_of(config: type, name: str) -> object:
    """The default of field `name` of the dataclass `config` (for help texts)."""
    f = next(f for f in dataclasses.fields(config) if f.name == name)
    return f.default_factory() if f.default is dataclasses.MISSING else f.default  # type: ignore[misc]


def given(args: argparse.Namespace, config: type, options: tuple[str, ...],
          rename: dict[str, str] | None = None) -> dict:
    """The `options` the user gave (not None), as `config` field names (CLI name -> field via `rename`). One
    given that `config` has no field for is an error, not silently ignored (e.g. --hidden for a sequence model)."""
    rename = rename or {}
    fields = {f.name for f in dataclasses.fields(config)}
    out = {}
    for dest in options:
        value = getattr(args, dest, None)
        if value is None or value is False:
            continue
        name = rename.get(dest, dest)
        if name not in fields:
            option = "--" + dest.replace("_", "-")
            raise TeriyakiError(f"{option} does not apply here ({config.__name__} has no such setting)")
        out[name] = value
    return out


def add_source_options(parser: argparse.ArgumentParser) -> None:
    """Where problems come from: a generator plug-in and its parameters (generate, dataset build, simulate)."""
    g = parser.add_argument_group("problem source")
    g.add_argument("--generator", metavar="FILE.py:FUNCTION", help="problem generator plug-in, "
                   "generate(n, seed, **params) -> list of PDDL texts (default: the built-in family's)")
    g.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                   help="generator parameter, e.g. links=6 or max_blocks=8 (repeatable)")
    g.add_argument("--links", type=int, help="joint_bar: links in the chain (default 4)")
    g.add_argument("--step", type=int, help="joint_bar: angle step in degrees (default 15)")


def generator_params(args: argparse.Namespace) -> dict:
    """--param KEY=VALUE pairs, with --links and --step as shorthands for the joint_bar family's."""
    from ..domains.family import parse_params  # noqa: PLC0415

    params = parse_params(args.param)
    for name in ("links", "step"):
        if getattr(args, name, None) is not None:
            params[name] = getattr(args, name)
    return params


def add_model_options(parser: argparse.ArgumentParser, search: bool = True) -> argparse._ArgumentGroup:
    """The options of every command that plans with a model (plan, evaluate, simulate), the same everywhere."""
    g = parser.add_argument_group("model")
    g.add_argument("--model", help="model folder (default: the shipped model of a built-in domain)")
    g.add_argument("--open-loop", action="store_true", help="the shipped open-loop model: the paper's setting "
                   "(reads the problem once, writes the whole plan; default: the state-fed model)")
    g.add_argument("--no-mask", action="store_true", help="free generation: no action mask (the engine only "
                   "judges; with a state-fed model still state-fed)")
    g.add_argument("--no-fallback", action="store_true", help="no symbolic completion if the model fails")
    g.add_argument("--fallback", choices=FALLBACK_CHOICES, default="auto", help="symbolic completion planner "
                   "(auto: each model family's own: bfs for sequence models, gbfs for relational ones)")
    g.add_argument("--max-steps", type=int, help="model steps before giving up (default: the family's own, 64 "
                   "for sequence models, 5 x objects + 20 for relational ones)")
    if search:
        g.add_argument("--no-search", action="store_true", help="relational: no value-guided search when the "
                       "greedy policy stalls (straight to the fallback)")
    return g


def model_planner(args: argparse.Namespace, domain) -> object:
    """The planner the model options ask for (`load_planner`: a model folder or the shipped default)."""
    from ..model.shipped import load_planner  # noqa: PLC0415

    kw = {"search": False} if getattr(args, "no_search", False) else {}
    return load_planner(args.domain, domain, args.model, mask=not args.no_mask,
                        fallback=None if args.no_fallback else args.fallback, max_steps=args.max_steps,
                        open_loop=args.open_loop, **kw)


def label_pairs(items: list[str], what: str) -> dict:
    """LABEL=PATH items (repeatable options) as a dict of paths."""
    from pathlib import Path  # noqa: PLC0415

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key or not value:
            raise TeriyakiError(f"{what} {item!r}: expected LABEL=PATH")
        out[key] = Path(value)
    return out


def time_left(args: argparse.Namespace) -> float | None:
    """Seconds until the watchdog's deadline, less a reserve for writing the result; None without a limit."""
    if args.deadline == float("inf"):
        return None
    left = args.deadline - time.monotonic()
    return max(0.05, left - min(1.0, 0.02 * left))
