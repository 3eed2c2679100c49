"""Parsed domains kept on disk between processes, pickled under the hash of their text and of the reader's
code (`domain_cache_get` / `domain_cache_put`).
`TERIYAKI_CACHE_DIR` moves the cache (default `$XDG_CACHE_HOME/teriyaki` or `~/.cache/teriyaki`);
`TERIYAKI_CACHE_DIR=off` turns it off.
"""

from __future__ import annotations

import hashlib
import os
import pickle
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


# The reader's and the model's sources are part of the cache key (a changed reader or model class must not
# read old pickles); named by path so that this module, which they import, does not import them back.
CONVERTER_SOURCES = tuple(Path(__file__).with_name(name) for name in (
    "sexpr.py", "read_common.py", "read_domain.py", "lifted.py"))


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
        import tempfile  # noqa: PLC0415 (only a cache write needs it: 5 ms of a cold start)

        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            pickle.dump(model, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
    except OSError:
        Path(tmp).unlink(missing_ok=True)
    finally:
        model.grounding_cache = groundings
