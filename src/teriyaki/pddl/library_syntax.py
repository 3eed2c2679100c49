"""Parsing with the `pddl` library (lark): every construct the project supports, and every syntax error
with its file and line. `syntax.py` comes here only for what the disk cache (domains) and `quick_problem`
(the common problem shape) cannot read, so a cold process that needs neither never imports lark.
"""

from __future__ import annotations

import re
import threading

from lark import UnexpectedInput
from lark.exceptions import LarkError
from pddl.core import Domain as _LibDomain
from pddl.core import Problem as _LibProblem
from pddl.exceptions import PDDLError as _LibPDDLError
from pddl.logic import base as _lb
from pddl.logic import effects as _le
from pddl.logic import predicates as _lp
from pddl.logic.terms import Variable as _LibVariable
from pddl.parser.domain import DomainParser
from pddl.parser.problem import ProblemParser

from .errors import PDDLError, line_of
from .lifted import (
    SUPPORTED_REQUIREMENTS,
    TRUE,
    ActionSchema,
    And,
    Atom,
    DomainModel,
    Effect,
    Eq,
    Formula,
    Not,
    Or,
    ProblemModel,
    Quantified,
)
from .parsers import new_parser


def parse_domain(text: str, file: str | None) -> DomainModel:
    """The domain of `text`, parsed by the library and converted (errors: PDDLError with file and line)."""
    return _convert_domain(_parse(DomainParser, _root_type_untyped(text), file), text, file)


def parse_problem(text: str, domain: DomainModel, file: str | None) -> ProblemModel:
    """The problem of `text` against `domain`, parsed by the library and converted."""
    return _convert_problem(_parse(ProblemParser, text, file), domain, text, file)


def _syntax_error(e: Exception, text: str, file: str | None) -> PDDLError:
    if isinstance(e, UnexpectedInput):
        line = getattr(e, "line", None)
        if line is None or line < 0:  # lark reports end of input as -1
            line = text.count("\n") + 1
        if "$END" in str(e) or "Unexpected end" in str(e) or text.count("(") > text.count(")"):
            return PDDLError("syntax error: unexpected end of file (unbalanced parentheses?)", file, line)
        col = getattr(e, "column", None)
        lines = text.splitlines()
        if isinstance(col, int) and col > 0 and 0 < line <= len(lines):
            m = re.match(r"[^\s()]+|[()]", lines[line - 1][col - 1:])
            if m:
                clean = _strip_comments(text)
                hint = ("; one ')' too many just before it?" if clean.count(")") > clean.count("(")
                        else ": unexpected, unsupported or misspelled token")
                return PDDLError(f"syntax error at '{m.group(0)}' (column {col}){hint}", file, line)
        return PDDLError(f"syntax error: {str(e).splitlines()[0]}", file, line)
    msg = str(e)
    clean = _strip_comments(text)
    if clean.count("(") != clean.count(")"):
        return PDDLError(f"unbalanced parentheses ({clean.count('(')} '(' vs {clean.count(')')} ')'): the "
                         "outermost '(define ...' closes early here", file, _early_close_line(clean))
    typo = _undefined_type(clean)
    if typo is not None:
        return PDDLError(f"undefined type '{typo[0]}'", file, typo[1])
    undefined = re.search(r"types \['([\w\-]+)'", msg)
    if undefined:
        name = undefined.group(1)
        return PDDLError(f"undefined type '{name}'", file, line_of(_strip_comments(text), name))
    m = re.search(r"'([\w\-]+)'", msg)
    line = line_of(_strip_comments(text), m.group(1)) if m else None
    return PDDLError(msg, file, line)


def _early_close_line(text: str) -> int | None:
    """Line where the top-level expression closes while text still follows (an extra ')')."""
    depth, line = 0, 1
    for i, ch in enumerate(text):
        if ch == "\n":
            line += 1
        elif ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
            if depth <= 0 and text[i + 1:].strip():
                return line
    return None


def _undefined_type(text: str) -> tuple[str, int] | None:
    """First `- type` annotation naming a type that `(:types ...)` does not declare."""
    m = re.search(r"\(:types([^()]*)\)", text, flags=re.IGNORECASE)
    declared = {"object", "either"} | (set(re.findall(r"[\w\-]+", m.group(1).lower())) if m else set())
    start = m.end() if m else 0
    for t in re.finditer(r"\s-\s+([A-Za-z][\w\-]*)", text[start:]):
        if t.group(1).lower() not in declared:
            return t.group(1), text.count("\n", 0, start + t.start(1)) + 1
    return None


def _strip_comments(text: str) -> str:
    return re.sub(r";[^\n]*", "", text)


# Building a lark parser costs ~0.1 s (~0.01 s from the disk cache): keep one per kind, per thread, because
# the library's transformer keeps the parse's names on itself (two threads on one parser mix their problems).
_local = threading.local()


def _parse(kind: type, text: str, file: str | None):
    parsers = _local.__dict__.setdefault("parsers", {})
    parser = parsers.get(kind) or parsers.setdefault(kind, new_parser(kind))
    try:
        return parser(text)
    except (LarkError, _LibPDDLError, ValueError, KeyError, IndexError, TypeError, AssertionError) as e:
        del parsers[kind]  # the library's parser object is unusable after an error
        raise _syntax_error(e, text, file) from None


def _root_type_untyped(text: str) -> str:
    """`?x - object` in a domain without `(:types ...)` (unified-planning's PDDLWriter writes it) means
    untyped; the `pddl` library rejects it, so drop the annotation (same line numbers)."""
    if re.search(r"\(:types\b", text, flags=re.IGNORECASE):
        return text
    return re.sub(r"\s-\s+object(?=[\s()])", " ", text, flags=re.IGNORECASE)


# ---------------------------------------------------------------- conversion


class _Converter:
    """Turns `pddl` library objects into our model, checking names against the declarations."""

    def __init__(self, text: str, file: str | None, predicates: dict[str, tuple[str, ...]],
                 types: dict[str, str | None], objects: dict[str, str]) -> None:
        self.text, self.file = _strip_comments(text), file
        self.predicates, self.types, self.objects = predicates, types, objects

    def error(self, message: str, token: str | None = None) -> PDDLError:
        line = line_of(self.text, token) if token else None
        return PDDLError(message, self.file, line)

    def term(self, t, scope: dict[str, str]) -> str:
        if isinstance(t, _LibVariable):
            name = "?" + str(t.name)
            if name not in scope:
                raise self.error(f"undeclared variable {name}", name)
            return name
        name = str(t.name)
        if name not in self.objects:
            raise self.error(f"unknown object or constant '{name}'", name)
        return name

    def typed(self, variables, scope: dict[str, str]) -> tuple[tuple[str, str], ...]:
        out = []
        for v in sorted(variables, key=lambda v: str(v.name)) if isinstance(variables, (set, frozenset)) \
                else variables:
            tags = sorted(v.type_tags) or ["object"]
            if len(tags) > 1:
                raise self.error(f"'either' types are not supported (?{v.name})", f"?{v.name}")
            if tags[0] != "object" and tags[0] not in self.types:
                raise self.error(f"undefined type '{tags[0]}'", tags[0])
            out.append(("?" + str(v.name), tags[0]))
        return tuple(out)

    def atom(self, p, scope: dict[str, str]) -> Atom:
        name = str(p.name)
        if name not in self.predicates:
            raise self.error(f"unknown predicate '{name}'", name)
        args = tuple(self.term(t, scope) for t in p.terms)
        if len(args) != len(self.predicates[name]):
            raise self.error(
                f"predicate '{name}' takes {len(self.predicates[name])} arguments, got {len(args)}", name)
        return Atom(name, args)

    def formula(self, f, scope: dict[str, str]) -> Formula:
        if f is None:
            return TRUE
        if isinstance(f, _lp.Predicate):
            return self.atom(f, scope)
        if isinstance(f, _lp.EqualTo):
            return Eq(self.term(f.left, scope), self.term(f.right, scope))
        if isinstance(f, _lb.Not):
            return Not(self.formula(f.argument, scope))
        if isinstance(f, _lb.And):
            return And(tuple(self.formula(x, scope) for x in f.operands))
        if isinstance(f, _lb.Or):
            return Or(tuple(self.formula(x, scope) for x in f.operands))
        if isinstance(f, _lb.Imply):
            *premises, conclusion = f.operands
            return Or((*(Not(self.formula(p, scope)) for p in premises), self.formula(conclusion, scope)))
        if isinstance(f, _lb.QuantifiedCondition):
            vs = self.typed(f.variables, scope)
            inner = {**scope, **dict(vs)}
            return Quantified(isinstance(f, _lb.ForallCondition), vs, self.formula(f.condition, inner))
        raise self.error(f"unsupported construct in formula: {type(f).__name__} ({f})")

    def effects(self, e, scope, variables=(), condition: Formula = TRUE) -> list[Effect]:
        if e is None:
            return []
        if isinstance(e, _lb.And):
            return [x for op in e.operands for x in self.effects(op, scope, variables, condition)]
        if isinstance(e, _lp.Predicate):
            return [Effect(variables, condition, self.atom(e, scope), True)]
        if isinstance(e, _lb.Not) and isinstance(e.argument, _lp.Predicate):
            return [Effect(variables, condition, self.atom(e.argument, scope), False)]
        if isinstance(e, _le.Forall):
            vs = self.typed(e.variables, scope)
            return self.effects(e.effect, {**scope, **dict(vs)}, variables + vs, condition)
        if isinstance(e, _le.When):
            cond = self.formula(e.condition, scope)
            joined = cond if condition == TRUE else And((condition, cond))
            return self.effects(e.effect, scope, variables, joined)
        raise self.error(f"unsupported construct in effect: {type(e).__name__} ({e})")


def _requirement_names(reqs) -> frozenset[str]:
    return frozenset(str(getattr(r, "value", r)).lstrip(":").strip() for r in reqs)


def _convert_domain(lib: _LibDomain, text: str, file: str | None) -> DomainModel:
    requirements = _requirement_names(lib.requirements)
    conv = _Converter(text, file, {}, {}, {})
    for r in sorted(requirements - SUPPORTED_REQUIREMENTS):
        raise conv.error(f"unsupported requirement :{r}", ":" + r)
    if getattr(lib, "derived_predicates", None):
        raise conv.error("unsupported construct: derived predicates (:derived)", ":derived")
    if getattr(lib, "functions", None):
        raise conv.error("unsupported construct: numeric functions (:functions)", ":functions")
    types = {str(k): (str(v) if v is not None else None) for k, v in lib.types.items()}
    conv.types = types
    for parent in types.values():
        if parent is not None and parent != "object" and parent not in types:
            raise conv.error(f"undefined type '{parent}'", parent)
    predicates: dict[str, tuple[str, ...]] = {}
    for p in sorted(lib.predicates, key=lambda p: str(p.name)):
        predicates[str(p.name)] = tuple(t for _, t in conv.typed(p.terms, {}))
    conv.predicates = predicates
    constants = {str(c.name): (sorted(c.type_tags) or ["object"])[0] for c in lib.constants}
    conv.objects = constants
    actions: dict[str, ActionSchema] = {}
    lowered = _strip_comments(text).lower()

    def source_position(a) -> tuple[int, str]:  # the library keeps actions in a set: restore file order
        m = re.search(r"\(:action\s+" + re.escape(str(a.name).lower()) + r"(?![\w\-])", lowered)
        return (m.start() if m else len(lowered), str(a.name))

    for a in sorted(lib.actions, key=source_position):
        params = conv.typed(a.parameters, {})
        scope = dict(params)
        actions[str(a.name)] = ActionSchema(
            str(a.name), params, conv.formula(a.precondition, scope), tuple(conv.effects(a.effect, scope)))
    return DomainModel(str(lib.name), requirements, types, predicates, constants, actions, file, text)


def _source_order(names: list[str], text: str) -> list[str]:
    """The `pddl` library keeps objects in a set; recover the order in which the file lists them."""
    lowered = _strip_comments(text).lower()
    start = lowered.find(":objects")

    def pos(n: str) -> int:
        m = re.search(r"(?<![\w\-])" + re.escape(n.lower()) + r"(?![\w\-])", lowered[max(start, 0):])
        return m.start() if m else len(lowered)

    return sorted(names, key=lambda n: (pos(n), n))


def _convert_problem(lib: _LibProblem, domain: DomainModel, text: str, file: str | None) -> ProblemModel:
    objs = {str(o.name): (sorted(o.type_tags) or ["object"])[0] for o in lib.objects}
    conv = _Converter(text, file, domain.predicates, domain.types, {**domain.constants, **objs})
    if lib.domain_name is not None and str(lib.domain_name) != domain.name:
        raise conv.error(f"problem is for domain '{lib.domain_name}', not '{domain.name}'", ":domain")
    for o, t in objs.items():
        if t != "object" and t not in domain.types:
            raise conv.error(f"undefined type '{t}' of object '{o}'", t)
    init = []
    for f in lib.init:
        if not isinstance(f, _lp.Predicate):
            raise conv.error(f"unsupported construct in :init: {f}")
        init.append(conv.atom(f, {}))
    goal = conv.formula(lib.goal, {})
    ordered = {o: objs[o] for o in _source_order(list(objs), text)}
    return ProblemModel(str(lib.name), str(lib.domain_name), ordered, frozenset(init), goal, file, text)
