"""The `pddl` library's parsers, with their lark tables cached on disk; parsed domains cached too.

Building a lark LALR parser from the PDDL grammar takes ~0.1 s, and a process needs two (domain,
problem): a fifth of a cold `teriyaki solve`. Lark can cache the tables (`cache=PATH`, keyed inside the
file by a hash of the grammar and the options, so a new grammar or lark version just rebuilds them).
The library builds its `Lark` inside `BaseParser.__init__`; this module does the same with the cache
on, and falls back to the library's own constructor if anything about that differs.
A parsed domain is also kept, pickled, under the hash of its text and of the code that converts it
(`domain_cache_get` / `domain_cache_put`): the paper's MACRO domain takes ~60 ms to parse, 0.5 ms to load.
`TERIYAKI_CACHE_DIR` moves the cache (default `$XDG_CACHE_HOME/teriyaki` or `~/.cache/teriyaki`);
`TERIYAKI_CACHE_DIR=off` turns it off.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
from pathlib import Path


def cache_dir() -> Path | None:
    """Where parsed domains are cached between processes (TERIYAKI_CACHE_DIR; `off`: nowhere), created if missing; None
    if unusable."""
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
        from lark import Lark, Transformer  # noqa: PLC0415 (only when a parser is built: a cold start may need none)
        from lark import __version__ as lark_version  # noqa: PLC0415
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


# The converter's and the model's sources are part of the cache key (a changed converter or model class must
# not read old pickles); named by path so that this module, which they import, does not import them back.
CONVERTER_SOURCES = tuple(Path(__file__).with_name(name) for name in ("library_syntax.py", "lifted.py"))


def _domain_cache_file(text: str) -> Path | None:
    folder = cache_dir()
    if folder is None:
        return None
    sources = b"".join(p.read_bytes() for p in CONVERTER_SOURCES)
    key = hashlib.sha256(sources + b"\x00" + text.encode()).hexdigest()[:32]
    return folder / f"domain-{key}.pickle"


def domain_cache_get(text: str):
    """The parsed domain of `text` if a previous process cached it, else None (any failure: None)."""
    path = _domain_cache_file(text)
    if path is None or not path.exists():
        return None
    try:
        with open(path, "rb") as f:
            model = pickle.load(f)
        return model if getattr(model, "text", None) == text else None
    except Exception:  # noqa: BLE001 (a truncated or stale file: parse again)
        return None


MAX_DOMAINS = 64  # cached domains kept; the least recently written go first


def domain_cache_put(text: str, model) -> None:
    """Write atomically (temp file, then rename), without the in-memory grounding cache; keep at most
    MAX_DOMAINS files (a fuzzer or a stream of generated domains must not fill the disk)."""
    path = _domain_cache_file(text)
    if path is None:
        return
    try:
        old = sorted(path.parent.glob("domain-*.pickle"), key=lambda f: f.stat().st_mtime)
        for f in old[: max(0, len(old) - MAX_DOMAINS + 1)]:
            f.unlink(missing_ok=True)
    except OSError:
        pass
    groundings, model.grounding_cache = model.grounding_cache, {}
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            pickle.dump(model, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
    except OSError:
        Path(tmp).unlink(missing_ok=True)
    finally:
        model.grounding_cache = groundings
