"""The `pddl` library's parsers, with their lark tables cached on disk.

Building a lark LALR parser from the PDDL grammar takes ~0.1 s, and a process needs two (domain,
problem): a fifth of a cold `teriyaki solve`. Lark can cache the tables (`cache=PATH`, keyed inside the
file by a hash of the grammar and the options, so a new grammar or lark version just rebuilds them).
The library builds its `Lark` inside `BaseParser.__init__`; this module does the same with the cache
on, and falls back to the library's own constructor if anything about that differs.
`TERIYAKI_CACHE_DIR` moves the cache (default `$XDG_CACHE_HOME/teriyaki` or `~/.cache/teriyaki`);
`TERIYAKI_CACHE_DIR=off` turns it off.
"""

from __future__ import annotations

import os
from pathlib import Path

from lark import Lark, Transformer
from lark import __version__ as lark_version


def cache_dir() -> Path | None:
    setting = os.environ.get("TERIYAKI_CACHE_DIR")
    if setting == "off":
        return None
    base = Path(setting) if setting else Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "teriyaki"
    try:
        base.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return base if os.access(base, os.W_OK) else None


def new_parser(kind: type):
    """An instance of the library's `DomainParser` or `ProblemParser` whose lark tables come from the cache."""
    folder = cache_dir()
    if folder is None:
        return kind()
    try:
        from pddl.parser.base import GRAMMAR_FILE, PARSERS_DIRECTORY  # noqa: PLC0415

        parser = kind.__new__(kind)
        Transformer.__init__(parser)
        parser._transformer = kind.transformer_cls()
        parser._parser = Lark(GRAMMAR_FILE.read_text(), parser="lalr", import_paths=[PARSERS_DIRECTORY],
                              start=kind.start_symbol, transformer=parser._transformer,
                              cache=str(folder / f"lark-{kind.start_symbol}-{lark_version}.cache"))
        return parser
    except Exception:  # noqa: BLE001 (another pddl version, an unreadable cache: build it the library's way)
        return kind()
