"""Reading a PDDL problem against its domain: objects (typed, `either`, a domain constant declared again),
initial atoms and static function values (`(= (road-length a b) 10)`), the goal formula and the metric.
"""

from __future__ import annotations

import re

from .errors import PDDLError
from .lifted import TRUE, Atom, DomainModel, Formula, ProblemModel
from .read_common import UNSUPPORTED, Reader, sections, unsupported
from .sexpr import Node, check_trailing, parse_tree

_NUMBER = re.compile(r"^[+-]?(\d+(\.\d*)?|\.\d+)$")
_SECTIONS = (":domain", ":requirements", ":objects", ":init", ":goal", ":metric")


def read_problem(text: str, domain: DomainModel, file: str | None) -> ProblemModel:
    """The problem of `text` (any case) against `domain`; bad input is a one-line PDDLError naming `file`, line."""
    tree = parse_tree(text, file)
    header = tree[1] if len(tree) > 1 else None
    if tree[:1] != ["define"] or not (isinstance(header, Node) and len(header) == 2 and header[0] == "problem"
                                      and isinstance(header[1], str)):
        raise PDDLError("expected '(define (problem NAME) ...)'", file, tree.line)
    parts = dict[str, Node]()
    found = sections(tree, 2, file)
    check_trailing(tree)
    for key, part in found:
        if key == ":constraints":
            raise unsupported("state trajectory constraints", file, part.line)
        if key not in _SECTIONS:
            raise PDDLError(f"unknown problem section '{key}'", file, part.line)
        if key in parts:
            raise PDDLError(f"section '{key}' given twice", file, part.line)
        parts[key] = part
    domain_name = domain.name
    if ":domain" in parts:
        d = parts[":domain"]
        if len(d) != 2 or not isinstance(d[1], str):
            raise PDDLError("expected '(:domain NAME)'", file, d.line)
        if d[1] != domain.name:
            raise PDDLError(f"problem is for domain '{d[1]}', not '{domain.name}'", file, d.line)
    for x in parts.get(":requirements", [])[1:]:
        if isinstance(x, str) and x[1:] in UNSUPPORTED:
            raise unsupported(f"{UNSUPPORTED[x[1:]]} ({x})", file, parts[":requirements"].line)
    r = Reader(file, dict(domain.types), domain.predicates, dict(domain.constants))
    r.functions = domain.functions
    objects: dict[str, str] = {}
    if ":objects" in parts:
        part = parts[":objects"]
        for name, t in r.typed_list(part[1:], part, "object"):
            old = objects.get(name) or domain.constants.get(name)
            if old is not None and old != t:
                raise r.error(f"object '{name}' declared twice, as '{old}' and as '{t}'", part)
            if name not in domain.constants:
                objects[name] = t
    r.objects.update(objects)
    init, functions = _init(r, parts.get(":init"))
    if ":goal" not in parts:
        raise PDDLError("problem has no (:goal ...)", file, tree.line)
    g = parts[":goal"]
    if len(g) != 2:
        raise PDDLError(f"expected one formula in (:goal ...), got {len(g) - 1}", file, g.line)
    goal: Formula = r.formula(g[1], {}, g) if g[1] else TRUE
    metric = _metric(parts.get(":metric"), file)
    return ProblemModel(header[1], domain_name, objects, frozenset(init), goal, file, text, functions, metric)


def _init(r: Reader, part: Node | None) -> tuple[list[Atom], dict[tuple[str, ...], float]]:
    init: list[Atom] = []
    functions: dict[tuple[str, ...], float] = {}
    predicates, objects = r.predicates, r.objects
    for x in part[1:] if part is not None else ():
        if not isinstance(x, Node) or not x:
            raise r.error(f"expected a ground atom in :init, found {x if isinstance(x, str) else '()'}", part)
        head = x[0]
        signature = predicates.get(head)
        if signature is not None and len(x) == len(signature) + 1:  # the common case, checked inline (hot path)
            args = tuple(x[1:])
            for a in args:
                if a not in objects:
                    break
            else:
                init.append(Atom(head, args))
                continue
        if head == "=":
            _function_value(r, x, functions)
        elif head == "not":
            continue  # closed world: a negated initial fact says nothing more
        elif head == "at" and len(x) == 3 and isinstance(x[1], str) and _NUMBER.match(x[1]) and isinstance(x[2], Node):
            raise unsupported("timed initial literals", r.file, x.line)
        else:
            init.append(r.atom(x, {}))  # says what is wrong
    return init, functions


def _function_value(r: Reader, x: Node, into: dict[tuple[str, ...], float]) -> None:
    if len(x) != 3 or not isinstance(x[1], Node) or not x[1] or not isinstance(x[2], str) or not _NUMBER.match(x[2]):
        raise r.error("expected '(= (function object ...) number)' in :init", x)
    f = x[1]
    name = f[0]
    if not isinstance(name, str) or any(isinstance(a, Node) for a in f[1:]):
        raise r.error("expected '(= (function object ...) number)' in :init", x)
    if name not in r.functions:
        raise r.error(f"unknown function '{name}'", x)
    if len(f) - 1 != len(r.functions[name]):
        raise r.error(f"function '{name}' takes {len(r.functions[name])} arguments, got {len(f) - 1}", x)
    for a in f[1:]:
        r.term(a, {}, x)
    value = float(x[2])
    into[(name, *f[1:])] = int(value) if value.is_integer() else value


def _metric(part: Node | None, file: str | None) -> bool:
    if part is None:
        return False
    if list(part[1:]) in (["minimize", ["total-cost"]], ["minimize", ["+", ["total-cost"]]]):
        return True
    raise unsupported("a metric other than '(:metric minimize (total-cost))'", file, part.line)
