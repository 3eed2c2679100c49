"""Reading a PDDL domain (PDDL 2.2 level 1 with action costs, as Fast Downward reads it, and more forgiving):
types (`either`, `object` re-declared, parents never declared on their own), constants, predicates,
`total-cost` and static numeric functions, actions with ADL preconditions, conditional and universal
effects and `(increase (total-cost) ...)`, and derived predicates. Sections may come in any order.
"""

from __future__ import annotations

import re

from .errors import PDDLError
from .lifted import TRUE, ActionSchema, And, Axiom, CostTerm, DomainModel, Effect, Formula, either, type_members
from .read_common import IMPLIED, UNSUPPORTED, Reader, keyword_values, sections, split_glued_dashes, unsupported
from .sexpr import Node, check_trailing, parse_tree

_KNOWN = {"strips", "typing", "equality", "negative-preconditions", "disjunctive-preconditions",
          "existential-preconditions", "universal-preconditions", "quantified-preconditions",
          "conditional-effects", "adl", "derived-predicates", "action-costs"}
_DECLARATIONS = (":requirements", ":types", ":constants", ":predicates", ":functions")
_NUMBER = re.compile(r"^[+-]?(\d+(\.\d*)?|\.\d+)$")


def read_domain(text: str, file: str | None) -> DomainModel:
    """The domain of `text` (any case); bad input is a one-line PDDLError naming `file` and the line."""
    tree = parse_tree(text, file)
    header = tree[1] if len(tree) > 1 else None
    if tree[:1] != ["define"] or not (isinstance(header, Node) and len(header) == 2 and header[0] == "domain"
                                      and isinstance(header[1], str)):
        raise PDDLError("expected '(define (domain NAME) ...)'", file, tree.line)
    parts = sections(tree, 2, file)
    check_trailing(tree)
    r = Reader(file, {}, {}, {})
    d = _Declarations(r)
    for key in _DECLARATIONS:  # declarations first, whatever their order in the file
        for k, part in parts:
            if k == key:
                d.read(key, part)
    actions: dict[str, ActionSchema] = {}
    axioms: list[Axiom] = []
    for key, part in parts:
        if key == ":action":
            schema = _action(r, d.functions, part)
            if schema.name in actions:
                raise r.error(f"action '{schema.name}' defined twice", part)
            actions[schema.name] = schema
        elif key == ":derived":
            r.used.add("derived-predicates")
            axioms.append(_axiom(r, part))
        elif key in (":durative-action", ":process", ":event"):
            raise unsupported("durative actions" if key == ":durative-action" else "processes and events",
                              file, part.line)
        elif key == ":constraints":
            raise unsupported("state trajectory constraints", file, part.line)
        elif key not in _DECLARATIONS:
            raise r.error(f"unknown domain section '{key}'", part)
    return DomainModel(header[1], frozenset(d.requirements), r.types, r.predicates, r.objects, actions, file, text,
                       tuple(axioms), d.functions, tuple(d.warnings(r.used)))


class _Declarations:
    """Requirements, types, constants, predicates and functions, read into the shared Reader."""

    def __init__(self, r: Reader) -> None:
        self.r = r
        self.requirements: set[str] = set()
        self.unknown: list[str] = []
        self.functions: dict[str, tuple[str, ...]] = {}

    def read(self, key: str, part: Node) -> None:
        """Read one declaration section (`key` one of _DECLARATIONS)."""
        getattr(self, "read_" + key[1:])(part)

    def read_requirements(self, part: Node) -> None:
        for x in part[1:]:
            if not isinstance(x, str) or not x.startswith(":"):
                raise self.r.error(f"expected a requirement (:name), found {x if isinstance(x, str) else 'a list'}",
                                   part)
            name = x[1:]
            if name in UNSUPPORTED:
                raise unsupported(f"{UNSUPPORTED[name]} (:{name})", self.r.file, part.line)
            if name not in _KNOWN:
                self.unknown.append(name)
            self._add(name)

    def _add(self, name: str) -> None:
        if name not in self.requirements:
            self.requirements.add(name)
            for implied in IMPLIED.get(name, ()):
                self._add(implied)

    def read_types(self, part: Node) -> None:
        r = self.r
        r.used.add("typing")
        for name, parent in _type_list(r, part):
            if name == "object":
                continue  # `object` re-declared (assembly, storage, tidybot): it is the root already
            old = r.types.get(name)
            if old is not None and parent != "object" and old != parent:
                raise r.error(f"type '{name}' declared with two parents ('{old}' and '{parent}')", part)
            r.types[name] = None if parent == "object" else parent
            if parent.startswith("(either "):
                r.types.setdefault(parent, None)
            for p in type_members(parent):
                if p != "object":
                    r.types.setdefault(p, None)  # a parent never declared on its own is a root type
        for t in r.types:
            seen, u = set(), t
            while u is not None:
                if u in seen:
                    raise r.error(f"type '{t}' is its own ancestor", part)
                seen.add(u)
                u = r.types.get(u) if not u.startswith("(") else None

    def read_constants(self, part: Node) -> None:
        _add_objects(self.r, self.r.typed_list(part[1:], part, "constant"), part, self.r.objects)

    def read_predicates(self, part: Node) -> None:
        r = self.r
        for p in part[1:]:
            if not isinstance(p, Node) or not p or not isinstance(p[0], str):
                raise r.error("expected '(predicate ?x - type ...)' in :predicates", part)
            signature = tuple(t for _, t in r.typed_list(p[1:], p, "variable"))
            if r.predicates.get(p[0], signature) != signature:
                raise r.error(f"predicate '{p[0]}' declared twice with different arguments", p)
            r.predicates[p[0]] = signature

    def read_functions(self, part: Node) -> None:
        items = part[1:]
        i = 0
        while i < len(items):
            x = items[i]
            if x == "-":
                kind = items[i + 1] if i + 1 < len(items) else None
                if kind not in ("number", "int", "float"):
                    raise unsupported("object fluents (a function of type other than number)", self.r.file,
                                      part.line)
                i += 2
                continue
            if not isinstance(x, Node) or not x or not isinstance(x[0], str):
                raise self.r.error("expected '(function ?x - type ...)' in :functions", part)
            self.functions[x[0]] = tuple(t for _, t in self.r.typed_list(x[1:], x, "variable"))
            i += 1

    def warnings(self, used: set[str]) -> list[str]:
        out = [f"unknown requirement :{n} (ignored)" for n in self.unknown]
        missing = sorted(used - self.requirements - {"strips"})
        if missing:
            out.append("requirements used but not declared: " + " ".join(":" + m for m in missing) +
                       " (read anyway, as Fast Downward and VAL do)")
        return out


def _type_list(r: Reader, part: Node) -> list[tuple[str, str]]:
    """`(:types a b - t c - (either u v))` as (name, parent) pairs; parents need not be declared."""
    out: list[tuple[str, str]] = []
    pending: list[str] = []
    items = split_glued_dashes(part[1:])
    i = 0
    while i < len(items):
        x = items[i]
        if x == "-" and pending and i + 1 < len(items):
            parent = items[i + 1]
            if isinstance(parent, Node):
                if len(parent) < 2 or parent[0] != "either" or any(isinstance(t, Node) for t in parent[1:]):
                    raise r.error("expected a type name or '(either type ...)'", parent)
                parent = either(list(parent[1:]))
            out.extend((n, parent) for n in pending)
            pending = []
            i += 2
            continue
        if not isinstance(x, str) or x == "-" or x.startswith(("?", ":")):
            raise r.error(f"expected a type name in :types, found {x if isinstance(x, str) else 'a list'}", part)
        pending.append(x)
        i += 1
    return out + [(n, "object") for n in pending]


def _add_objects(r: Reader, items: list[tuple[str, str]], part: Node, into: dict[str, str]) -> None:
    for name, t in items:
        old = into.get(name)
        if old is not None and old != t:
            raise r.error(f"'{name}' declared twice, as '{old}' and as '{t}'", part)
        into[name] = t


def _action(r: Reader, functions: dict[str, tuple[str, ...]], part: Node) -> ActionSchema:
    if len(part) < 2 or not isinstance(part[1], str):
        raise r.error("expected '(:action NAME :parameters (...) ...)'", part)
    name, params = part[1], ()
    precondition: Formula = TRUE
    effects: list[Effect] = []
    cost: list[CostTerm] = []
    values = keyword_values(part, 2, r.file)
    for key, value in values:
        if key == ":parameters":
            params = r.variables(value, part)
    scope = dict(params)
    for key, value in values:
        if key == ":precondition":
            precondition = r.formula(value, scope, part)
        elif key == ":effect":
            effects = _Effects(r, functions, cost).read(value, scope, part)
        elif key != ":parameters":
            raise r.error(f"unknown action section '{key}' in action '{name}'", part)
    return ActionSchema(name, params, precondition, tuple(effects), tuple(cost))


class _Effects:
    """An action's effect as flat literal effects (forall and when unfolded) and its total-cost terms."""

    def __init__(self, r: Reader, functions: dict[str, tuple[str, ...]], cost: list[CostTerm]) -> None:
        self.r, self.functions, self.cost = r, functions, cost

    def read(self, node: object, scope: dict[str, str], where: Node, variables: tuple = (),
             condition: Formula = TRUE) -> list[Effect]:
        r = self.r
        if not isinstance(node, Node):
            raise r.error(f"expected a '(' effect, found '{node}'", where)
        if not node:
            return []
        head = node[0]
        if head == "and":
            return [e for x in node[1:] for e in self.read(x, scope, node, variables, condition)]
        if head == "not":
            if len(node) != 2 or not isinstance(node[1], Node):
                raise r.error("expected '(not (predicate ...))' in an effect", node)
            return [Effect(variables, condition, r.atom(node[1], scope), False)]
        if head == "forall":
            r.used.add("conditional-effects")
            if len(node) != 3:
                raise r.error("expected '(forall (?x - type ...) effect)'", node)
            vs = r.variables(node[1], node)
            return self.read(node[2], {**scope, **dict(vs)}, node, variables + vs, condition)
        if head == "when":
            r.used.add("conditional-effects")
            if len(node) != 3:
                raise r.error("expected '(when condition effect)'", node)
            cond = r.formula(node[1], scope, node)
            joined = cond if condition == TRUE else And((condition, cond))
            return self.read(node[2], scope, node, variables, joined)
        if head in ("increase", "decrease", "assign", "scale-up", "scale-down"):
            self._cost(node, scope, nested=bool(variables) or condition != TRUE)
            return []
        return [Effect(variables, condition, r.atom(node, scope), True)]

    def _cost(self, node: Node, scope: dict[str, str], nested: bool) -> None:
        r = self.r
        if node[0] != "increase" or len(node) != 3 or node[1] != ["total-cost"]:
            raise unsupported(f"numeric fluents ('{node[0]}' of a function other than total-cost)", r.file, node.line)
        if nested:
            raise unsupported("action costs inside 'forall' or 'when'", r.file, node.line)
        r.used.add("action-costs")
        value = node[2]
        if isinstance(value, str):
            if not _NUMBER.match(value):
                raise r.error(f"expected a number or '(function ...)' as a cost, found '{value}'", node)
            number = float(value)
            if number < 0:
                raise r.error(f"negative action cost {value}", node)
            self.cost.append(int(number) if number.is_integer() else number)
            return
        if not value or not isinstance(value[0], str) or value[0] not in self.functions or value[0] == "total-cost":
            raise unsupported("numeric fluents (a cost that is not a number or a static function)", r.file,
                              node.line)
        args = tuple(r.term(x, scope, node) for x in value[1:])
        if len(args) != len(self.functions[value[0]]):
            raise r.error(f"function '{value[0]}' takes {len(self.functions[value[0]])} arguments, got {len(args)}",
                          node)
        self.cost.append((value[0], args))


def _axiom(r: Reader, part: Node) -> Axiom:
    if len(part) != 3 or not isinstance(part[1], Node) or not part[1] or not isinstance(part[1][0], str):
        raise r.error("expected '(:derived (predicate ?x ...) condition)'", part)
    pred = part[1][0]
    signature = r.predicates.get(pred)
    if signature is None:
        raise r.error(f"derived predicate '{pred}' is not declared in :predicates", part)
    params = r.typed_list(part[1][1:], part, "variable")
    if len(params) != len(signature):
        raise r.error(f"predicate '{pred}' takes {len(signature)} arguments, got {len(params)}", part)
    params = [(v, s if t == "object" else t) for (v, t), s in zip(params, signature)]  # untyped: as declared
    body = r.formula(part[2], dict(params), part)
    return Axiom(pred, tuple(params), body)

