"""Bundled domain families. A built-in name works wherever a DOMAIN path is accepted."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

from ..pddl import DomainModel, load_domain, load_domain_text
from ..pddl.syntax import read_text


def _family(name: str) -> ModuleType:
    """A family's module, imported when one of its domains is asked for (`validate` with a domain file skips both)."""
    return importlib.import_module(f"{__name__}.{name}")


BUILTIN_DOMAINS: dict[str, Callable[[], str]] = {
    "joint_bar_macro": lambda: _family("joint_bar").domain_pddl(macro=True),
    "joint_bar_no_macro": lambda: _family("joint_bar").domain_pddl(macro=False),
    "blocksworld": lambda: _family("blocksworld").domain_pddl(),
}

_loaded: dict[str, DomainModel] = {}


def is_builtin(spec: str | Path) -> bool:
    return str(spec) in BUILTIN_DOMAINS


def domain_text(spec: str | Path) -> str:
    """PDDL text of a built-in domain name or of a domain file."""
    if is_builtin(spec):
        return BUILTIN_DOMAINS[str(spec)]()
    return read_text(spec)


def resolve_domain(spec: str | Path) -> DomainModel:
    """A built-in domain name (e.g. `joint_bar_macro`) or a path to a PDDL domain file."""
    key = str(spec)
    if key in BUILTIN_DOMAINS:
        if key not in _loaded:  # parsed once per process; the model also caches groundings
            _loaded[key] = load_domain_text(BUILTIN_DOMAINS[key](), f"<builtin {key}>")
        return _loaded[key]
    return load_domain(spec)


def is_joint_bar(domain: DomainModel) -> bool:
    return "angle_joint" in domain.predicates and "affected" in domain.predicates


def is_macro(domain: DomainModel) -> bool:
    """joint_bar MACRO vs NO-MACRO: the NO-MACRO domain has `move-link-to-central`."""
    return "move-link-to-central" not in domain.actions


def domain_tag(domain: DomainModel) -> str:
    """The token that tells a model which domain a prompt is in: the paper's MACRO / NO-MACRO for the
    joint_bar family (whose two domains share one PDDL name), the upper-cased domain name otherwise."""
    if is_joint_bar(domain):
        return "MACRO" if is_macro(domain) else "NO-MACRO"
    return domain.name.upper()
