"""A fast reader for the common shape of a PDDL problem, for the server's and the CLI's hot path.

The `pddl` library's lark parser takes ~3 ms for a paper problem, more than grounding it from the cache and
deciding its first action together. Most problems are a name, a domain, a typed object list, ground atoms
in `:init` and a conjunction of (negated) ground atoms as the goal; this reads exactly that, with the checks
of `syntax.py` (known predicates and objects, arities, types, the domain's name). Anything else, or anything
wrong, returns None and the caller parses with the library, so every error message and every other
construct still comes from one place (`syntax.py`); tests check that both give the same model.
"""

from __future__ import annotations

import re

from .lifted import And, Atom, DomainModel, Formula, Not, ProblemModel

_TOKEN = re.compile(r"[()]|[^\s()]+")
_COMMENT = re.compile(r";[^\n]*")
_SECTIONS = (":domain", ":objects", ":init", ":goal")


def read_problem(text: str, domain: DomainModel, file: str | None) -> ProblemModel | None:
    """The problem of `text`, or None if it is not of the common shape or not valid (the library decides)."""
    tree = _tree(_COMMENT.sub("", text))
    if tree is None or len(tree) < 2 or tree[0] != "define" or not _is_form(tree[1], "problem", 2):
        return None
    name = tree[1][1]
    sections = {}
    for part in tree[2:]:
        if not isinstance(part, list) or not part or part[0] not in _SECTIONS or part[0] in sections:
            return None
        sections[part[0]] = part[1:]
    if [k for k in _SECTIONS if k in sections] != list(sections) or set(sections) < {":domain", ":goal"}:
        return None  # another order or section, or none of the domain: the library's way
    if sections[":domain"] != [domain.name]:
        return None
    objects = _objects(sections.get(":objects", []), domain)
    if objects is None:
        return None
    known = {**domain.constants, **objects}
    init = []
    for item in sections.get(":init", []):
        atom = _atom(item, domain, known)
        if atom is None:
            return None
        init.append(atom)
    if len(sections[":goal"]) != 1:
        return None
    goal = _goal(sections[":goal"][0], domain, known)
    if goal is None:
        return None
    return ProblemModel(name, domain.name, objects, frozenset(init), goal, file, text)


def _tree(text: str) -> list | None:
    stack: list[list] = [[]]
    for tok in _TOKEN.findall(text):
        if tok == "(":
            stack.append([])
        elif tok == ")":
            if len(stack) == 1:
                return None
            done = stack.pop()
            stack[-1].append(done)
        else:
            stack[-1].append(tok)
    if len(stack) != 1 or len(stack[0]) != 1 or not isinstance(stack[0][0], list):
        return None
    return stack[0][0]


def _is_form(x, head: str, length: int) -> bool:
    return isinstance(x, list) and len(x) == length and x[0] == head and all(isinstance(y, str) for y in x[1:])


def _objects(items: list, domain: DomainModel) -> dict[str, str] | None:
    """A typed list `a b - t c`; None for `either`, an unknown type, a repeated or clashing name."""
    out: dict[str, str] = {}
    pending: list[str] = []
    i = 0
    while i < len(items):
        x = items[i]
        if not isinstance(x, str):
            return None
        if x == "-":
            if i + 1 >= len(items) or not isinstance(items[i + 1], str) or not pending:
                return None
            kind = items[i + 1]
            if kind != "object" and kind not in domain.types:
                return None
            for o in pending:
                out[o] = kind
            pending = []
            i += 2
            continue
        if x in out or x in pending or x in domain.constants or x.startswith(("?", ":")):
            return None
        pending.append(x)
        i += 1
    for o in pending:
        out[o] = "object"
    # `syntax.py` orders objects by where their names first appear after :objects; that is the declaration
    # order unless a name is also a type's or differs from another only in case: leave those to it
    lowered = {o.lower() for o in out}
    if len(lowered) != len(out) or lowered & {t.lower() for t in out.values()}:
        return None
    return out


def _atom(x, domain: DomainModel, known: dict[str, str]) -> Atom | None:
    if not isinstance(x, list) or not x or not all(isinstance(y, str) for y in x):
        return None
    pred, *args = x
    sig = domain.predicates.get(pred)
    if sig is None or len(sig) != len(args) or any(a not in known for a in args):
        return None
    return Atom(pred, tuple(args))


def _goal(x, domain: DomainModel, known: dict[str, str]) -> Formula | None:
    """A (negated) atom or a conjunction of them, nested conjunctions flattened as the library does."""
    if isinstance(x, list) and x and x[0] == "and":
        parts: list[Formula] = []
        for y in x[1:]:
            f = _goal(y, domain, known)
            if f is None:
                return None
            parts.extend(f.args if isinstance(f, And) else (f,))
        return parts[0] if len(parts) == 1 else And(tuple(parts))
    if isinstance(x, list) and len(x) == 2 and x[0] == "not":
        inner = _atom(x[1], domain, known)
        return None if inner is None else Not(inner)
    return _atom(x, domain, known)
