"""The plug-in point for bring-your-own-domain: a problem generator.

A generator is any function

    def generate(n: int, seed: int, **params) -> list[str]

returning `n` distinct PDDL problem texts, deterministic for `seed` and prefix-stable (the list for a
larger `n` starts with the list for a smaller one: resumable dataset builds rely on it). A build asks
for a margin more than `--n` (`n + max(10, n // 200)`). On the
command line it is named `path/to/file.py:function` or `package.module:function`, and its keyword
parameters come from `--param key=value`. The built-in families are registered below.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path

from ..pddl import TeriyakiError
from . import blocksworld, joint_bar

Generator = Callable[..., list[str]]


@dataclass(frozen=True)
class Family:
    domain: Callable[..., str]  # params -> domain PDDL text (joint_bar names its macros after the angle step)
    generate: Generator


BUILTIN_FAMILIES: dict[str, Family] = {
    "joint_bar_macro": Family(partial(joint_bar.domain_for, macro=True), joint_bar.generate_texts),
    "joint_bar_no_macro": Family(partial(joint_bar.domain_for, macro=False), joint_bar.generate_texts),
    "blocksworld": Family(blocksworld.domain_pddl, blocksworld.generate),
}


def distinct_texts(n: int, draw: Callable[[int, int], tuple[str, str] | None], tries: int,
                   stuck: Callable[[int], str]) -> list[str]:
    """`n` texts with distinct keys: `draw(k, found)` -> (key, text) or None for k = 0, 1, ... (`found`: how many
    are kept so far); after `tries` draws in a row give nothing new, TeriyakiError(stuck(found)). Deterministic and
    prefix-stable where `draw` is."""
    out: list[str] = []
    seen: set[str] = set()
    k = 0
    while len(out) < n:
        for _ in range(tries):
            made = draw(k, len(out))
            k += 1
            if made is not None and made[0] not in seen:
                seen.add(made[0])
                out.append(made[1])
                break
        else:
            raise TeriyakiError(stuck(len(out)))
    return out


def load_generator(spec: str) -> Generator:
    """`file.py:function` or `package.module:function` -> the function (one-line error otherwise)."""
    where, sep, name = spec.rpartition(":")
    if not sep or not where or not name:
        raise TeriyakiError(f"--generator {spec!r}: expected FILE.py:FUNCTION or MODULE:FUNCTION")
    try:
        if where.endswith(".py"):
            path = Path(where)
            if not path.exists():
                raise TeriyakiError(f"{where}: no such generator file")
            mod_spec = importlib.util.spec_from_file_location(f"teriyaki_generator_{path.stem}", path)
            module = importlib.util.module_from_spec(mod_spec)
            mod_spec.loader.exec_module(module)
        else:
            module = importlib.import_module(where)
    except TeriyakiError:
        raise
    except Exception as e:  # a user's file: any error in it is bad input, reported on one line
        raise TeriyakiError(f"{where}: cannot load generator module: {type(e).__name__}: {e}") from None
    fn = getattr(module, name, None)
    if not callable(fn):
        raise TeriyakiError(f"{where}: has no function {name!r}")
    return fn


def parse_params(items: list[str]) -> dict[str, object]:
    """`key=value` strings; values that look like numbers become numbers."""
    out: dict[str, object] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.isidentifier():
            raise TeriyakiError(f"--param {item!r}: expected KEY=VALUE")
        for cast in (int, float):
            try:
                out[key] = cast(value)
                break
            except ValueError:
                continue
        else:
            out[key] = value
    return out


def problem_source(domain_spec: str, generator: str | None, params: dict[str, object]) -> tuple[str, Generator]:
    """The domain text and a `(n, seed) -> problem texts` function for a built-in family or a plug-in."""
    from . import domain_text  # noqa: PLC0415 (the package imports this module)

    family = BUILTIN_FAMILIES.get(str(domain_spec))
    if generator is None and family is None:
        raise TeriyakiError(f"{domain_spec}: no problem generator for this domain; pass --generator FILE.py:FUNCTION "
                            f"(built-in families: {', '.join(BUILTIN_FAMILIES)})")
    fn = load_generator(generator) if generator else family.generate
    _check_params(fn, params, generator or str(domain_spec))
    text = family.domain(**params) if family and generator is None else domain_text(domain_spec)

    def generate(n: int, seed: int) -> list[str]:
        try:
            problems = fn(n, seed, **params)
        except (ValueError, TypeError) as e:
            raise TeriyakiError(f"{generator or domain_spec}: {e}") from None
        except Exception as e:  # a plug-in's own bug: still one line, naming the plug-in
            raise TeriyakiError(f"{generator or domain_spec}: generator failed: {type(e).__name__}: {e}") from None
        if not isinstance(problems, list) or len(problems) < n or not all(isinstance(p, str) for p in problems):
            raise TeriyakiError(f"{generator or domain_spec}: a generator must return a list of {n} PDDL texts")
        return problems[:n]

    return text, generate


def _check_params(fn: Generator, params: dict[str, object], who: str) -> None:
    sig = inspect.signature(fn)
    if any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values()):
        return
    unknown = sorted(set(params) - set(sig.parameters) - {"n", "seed"})
    if unknown:
        accepted = [p for p in sig.parameters if p not in ("n", "seed")]
        raise TeriyakiError(f"{who}: unknown parameter(s) {', '.join(unknown)} (accepted: {', '.join(accepted)})")
