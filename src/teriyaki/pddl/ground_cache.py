"""Ground actions kept on disk between processes, per domain text, objects and static facts.

Grounding the paper's MACRO domain (1,224 actions, 27,648 conditional effects) is ~85 ms of a cold
`teriyaki solve` of ~210 ms; reading it back is a fraction of that. Pickling the action objects was measured
and rejected (0.31 s for 3 MB): this stores plain tuples with `marshal` (the atom table, the 192 distinct
conditional effects once, each action's fields with indices into them) and rebuilds the objects, sharing
the identical conditional effects between actions. The key covers the domain's text, the objects in
order, the static and init-only facts, and the source of every module that shapes the result, so a change
to any of them grounds anew. Kept only for tasks that are slow to ground and small to store; in the same
cache folder as the parsed domains (`parsers.cache_dir`, `TERIYAKI_CACHE_DIR=off` turns both off).
"""

from __future__ import annotations

import hashlib
import marshal
import os
from pathlib import Path

from .actions import CondEffect, Condition, GroundAction
from .parsers import cache_dir

MAX_ACTIONS = 50_000  # larger tasks are not stored (the file would be tens of MB)
MIN_SECONDS = 0.02  # nor tasks that ground faster than this (reading would not pay for writing)
MAX_BYTES = 8 << 20  # nor files larger than this: with MAX_FILES, at most 256 MB of cache (MACRO: 0.3 MB)
MAX_FILES = 32
_SOURCES = ("actions.py", "grounding.py", "task.py", "lifted.py", "init_only.py", "ground_cache.py", "axioms.py")
_code_hash: bytes | None = None


def cache_key(domain_text: str, key: tuple) -> str:
    """The file stem for a task's grounding: a hash of the domain text, `key` (objects in order, static and
    init-only facts) and the code."""
    global _code_hash
    if _code_hash is None:
        here = Path(__file__).parent
        _code_hash = hashlib.sha256(b"".join((here / name).read_bytes() for name in _SOURCES)).digest()
    objects, static, init_only, costs = key
    text = repr((objects, sorted(static), sorted(init_only), costs)).encode()
    return hashlib.sha256(_code_hash + domain_text.encode() + b"\x00" + text).hexdigest()[:32]


def load_grounding(stem: str) -> tuple[list[tuple[str, ...]], list[GroundAction]] | None:
    """(atom table, ground actions) stored under `stem`, or None (absent, unreadable, another format)."""
    folder = cache_dir()
    path = folder / f"ground-{stem}.marshal" if folder else None
    if path is None or not path.exists():
        return None
    try:
        atoms, effects, rows = marshal.loads(path.read_bytes())
        shared = []
        for pos, neg, rest, add, delete in effects:
            cond = Condition.__new__(Condition)
            cond.pos, cond.neg, cond.rest = pos, neg, rest
            effect = CondEffect.__new__(CondEffect)
            effect.cond, effect.add, effect.delete = cond, add, delete
            shared.append(effect)
        actions = [GroundAction(i, name, args, pre, add, delete, [shared[j] for j in ce], cost)
                   for i, (name, args, pre, add, delete, ce, cost) in enumerate(rows)]
        return [tuple(a) for a in atoms], actions
    except Exception:  # noqa: BLE001 (a broken or foreign file: ground instead)
        return None


def save_grounding(stem: str, atoms: list[tuple[str, ...]], actions: list[GroundAction], seconds: float) -> None:
    """Store a grounding that took `seconds` (if worth it); written to a temporary file, then renamed."""
    folder = cache_dir()
    if folder is None or seconds < MIN_SECONDS or len(actions) > MAX_ACTIONS:
        return
    index: dict[tuple, int] = {}
    rows = []
    for a in actions:
        ce = []
        for e in a.cond_effects:
            t = (e.cond.pos, e.cond.neg, e.cond.rest, e.add, e.delete)
            ce.append(index.setdefault(t, len(index)))
        rows.append((a.name, a.args, a.pre_formula, a.add_atoms, a.del_atoms, tuple(ce), a.cost))
    try:
        data = marshal.dumps((atoms, list(index), rows))
        if len(data) > MAX_BYTES:
            return
        old = sorted(folder.glob("ground-*.marshal"), key=lambda p: p.stat().st_mtime)
        for p in old[:max(0, len(old) - MAX_FILES + 1)]:
            p.unlink(missing_ok=True)
        import tempfile  # noqa: PLC0415 (only a cache write needs it: 5 ms of a cold start)

        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".ground-")
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, folder / f"ground-{stem}.marshal")
    except (OSError, ValueError):  # a full disk, an unmarshallable value: just not cached
        return
