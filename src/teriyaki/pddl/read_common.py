"""What the domain and problem readers share: typed lists, goal and precondition formulas, the checks on
names (predicates, objects, variables, types) and the errors, each naming the file and line.

Forgiving where the field's files are loose (any case, `either` in every typed list, `object` declared as a
type, requirements used but not declared: read, with a warning), exact where a mistake would change the
task's meaning (an unknown predicate, object or type, a wrong arity: refused). What teriyaki does not
support (numeric fluents beyond total-cost, durative actions, preferences, ...) is refused with one line
naming the feature.
"""

from __future__ import annotations

from .errors import PDDLError
from .lifted import TRUE, And, Atom, Eq, Formula, Not, Or, Quantified, either
from .sexpr import Node, line_of

# Requirements implied by others (PDDL 3.1; FD reads the same closure).
IMPLIED = {
    "adl": ("strips", "typing", "negative-preconditions", "disjunctive-preconditions", "equality",
            "quantified-preconditions", "conditional-effects"),
    "quantified-preconditions": ("existential-preconditions", "universal-preconditions"),
}
# Requirements (and the features behind them) that teriyaki refuses: one line naming the feature.
UNSUPPORTED = {
    "fluents": "numeric fluents", "numeric-fluents": "numeric fluents", "object-fluents": "object fluents",
    "durative-actions": "durative actions", "duration-inequalities": "durative actions",
    "continuous-effects": "continuous effects", "timed-initial-literals": "timed initial literals",
    "preferences": "preferences", "constraints": "state trajectory constraints",
}
NUMERIC_HEADS = {"<", ">", "<=", ">=", "+", "*", "/", "increase", "decrease", "assign", "scale-up", "scale-down"}


def unsupported(feature: str, file: str | None, line: int | None) -> PDDLError:
    """The one-line refusal of a feature teriyaki does not plan with."""
    return PDDLError(f"unsupported PDDL feature: {feature}", file, line)


class Reader:
    """Reads the parts of a domain or problem tree into the lifted model, checking names as it goes."""

    def __init__(self, file: str | None, types: dict[str, str | None], predicates: dict[str, tuple[str, ...]],
                 objects: dict[str, str]) -> None:
        self.file = file
        self.types, self.predicates, self.objects = types, predicates, objects
        self.used: set[str] = set()  # requirements the text uses (to warn about undeclared ones)
        self.functions: dict[str, tuple[str, ...]] = {}  # numeric functions (a problem's :init gives values)

    def error(self, message: str, node: object = None, line: int | None = None) -> PDDLError:
        return PDDLError(message, self.file, node.line if isinstance(node, Node) else line)

    # ------------------------------------------------------------ typed lists
    def typed_list(self, items: list, where: Node, kind: str = "name") -> list[tuple[str, str]]:
        """`a b - t c - (either u v) d` as [(a, t), (b, t), (c, (either u v)), (d, object)]; types are checked."""
        out: list[tuple[str, str]] = []
        pending: list[str] = []
        items = split_glued_dashes(items)
        i = 0
        while i < len(items):
            x = items[i]
            if isinstance(x, Node):
                raise self.error(f"expected a {kind} or '-' in a typed list, found a '(' list", x)
            if x == "-":
                if i + 1 >= len(items) or not pending:
                    raise self.error(f"'-' without {'a type after it' if pending else 'a ' + kind + ' before it'}",
                                     where)
                t = self.type_name(items[i + 1], where)
                out.extend((name, t) for name in pending)
                pending = []
                i += 2
                continue
            if kind == "variable" and not x.startswith("?"):
                raise self.error(f"expected a variable (?name), found '{x}'", where)
            if kind != "variable" and x.startswith(("?", ":")):
                raise self.error(f"expected a {kind}, found '{x}'", where)
            pending.append(x)
            i += 1
        out.extend((name, "object") for name in pending)
        return out

    def type_name(self, x: object, where: Node) -> str:
        """A declared type or `(either t ...)` (as the union's name)."""
        if isinstance(x, Node):
            if not x or x[0] != "either" or len(x) < 2 or any(isinstance(t, Node) for t in x[1:]):
                raise self.error("expected a type name or '(either type ...)'", x)
            self.used.add("typing")
            union = either([self.type_name(t, x) for t in x[1:]])
            if union.startswith("(either "):
                self.types.setdefault(union, None)  # a union is a type whose objects are its members'
            return union
        if x != "object":
            self.used.add("typing")
            if x not in self.types:
                raise self.error(f"undefined type '{x}'", where)
        return x

    def variables(self, items: object, where: Node) -> tuple[tuple[str, str], ...]:
        """A parameter or quantifier list `(?x ?y - t)`; a name declared twice is an error."""
        if not isinstance(items, Node):
            raise self.error(f"expected a '(' list of variables, found '{items}'", where)
        out = self.typed_list(items, items, "variable")
        names = [v for v, _ in out]
        for v in names:
            if names.count(v) > 1:
                raise self.error(f"variable {v} declared twice", items)
        return tuple(out)

    # ------------------------------------------------------------ formulas
    def term(self, x: object, scope: dict[str, str], where: Node) -> str:
        if isinstance(x, Node):
            raise self.error("unsupported PDDL feature: function terms (object or numeric fluents)", x)
        if x.startswith("?"):
            if x not in scope:
                raise self.error(f"undeclared variable {x}", where)
            return x
        if x not in self.objects:
            raise self.error(f"unknown object or constant '{x}'", where)
        return x

    def atom(self, node: Node, scope: dict[str, str]) -> Atom:
        name = node[0] if node else None
        if not isinstance(name, str):
            raise self.error("expected '(predicate arg ...)'", node)
        signature = self.predicates.get(name)
        if signature is None:
            raise self.error(f"unknown predicate '{name}'", node)
        args = tuple(self.term(x, scope, node) for x in node[1:])
        if len(args) != len(signature):
            raise self.error(f"predicate '{name}' takes {len(signature)} arguments, got {len(args)}", node)
        return Atom(name, args)

    def formula(self, node: object, scope: dict[str, str], where: Node | None = None) -> Formula:
        """A precondition, goal or axiom body: atoms, `=`, and, or, not, imply, forall, exists."""
        if not isinstance(node, Node):
            raise self.error(f"expected a '(' formula, found '{node}'", where)
        if not node:
            return TRUE
        head = node[0]
        if isinstance(head, Node):
            raise self.error("expected a formula, found '((' (a list where a keyword or predicate belongs)", node)
        if head == "and":
            return And(tuple(self.formula(x, scope, node) for x in node[1:]))
        if head == "or":
            self.used.add("disjunctive-preconditions")
            return Or(tuple(self.formula(x, scope, node) for x in node[1:]))
        if head == "not":
            self._arity(node, 1)
            inner = self.formula(node[1], scope, node)
            if isinstance(inner, (Atom, Eq)):
                self.used.add("negative-preconditions")
            else:
                self.used.add("disjunctive-preconditions")
            return Not(inner)
        if head == "imply":
            self._arity(node, 2)
            self.used.add("disjunctive-preconditions")
            return Or((Not(self.formula(node[1], scope, node)), self.formula(node[2], scope, node)))
        if head in ("forall", "exists"):
            self._arity(node, 2)
            self.used.add("universal-preconditions" if head == "forall" else "existential-preconditions")
            vs = self.variables(node[1], node)
            return Quantified(head == "forall", vs, self.formula(node[2], {**scope, **dict(vs)}, node))
        if head == "=":
            self._arity(node, 2)
            if any(isinstance(x, Node) for x in node[1:]):
                raise unsupported("numeric fluents (a comparison of function values)", self.file, node.line)
            self.used.add("equality")
            return Eq(self.term(node[1], scope, node), self.term(node[2], scope, node))
        if head in NUMERIC_HEADS:
            raise unsupported(f"numeric fluents ('{head}' in a condition)", self.file, node.line)
        if head == "preference":
            raise unsupported("preferences", self.file, node.line)
        return self.atom(node, scope)

    def _arity(self, node: Node, n: int) -> None:
        if len(node) != n + 1:
            raise self.error(f"'{node[0]}' takes {n} argument{'s' if n > 1 else ''}, got {len(node) - 1}", node)


def sections(node: Node, start: int, file: str | None) -> list[tuple[str, Node]]:
    """The `(:keyword ...)` parts of a define form from index `start`, as (keyword, part). The shape of each action
    is checked here, in file order, so that the first misplaced parenthesis is the one reported."""
    out = []
    for part in node[start:]:
        if not isinstance(part, Node) or not part or not isinstance(part[0], str) or not part[0].startswith(":"):
            where = line_of(part, node.line)
            hint = " (one ')' too many before it?)" if isinstance(part, str) else ""
            raise PDDLError(f"expected a '(:section ...)', found {_show(part)}{hint}", file, where)
        if part[0] == ":action":
            keyword_values(part, 2, file)
        out.append((part[0], part))
    return out


def keyword_values(node: Node, start: int, file: str | None) -> list[tuple[str, object]]:
    """`:key value :key value ...` from index `start` (an action's body)."""
    out = []
    i = start
    while i < len(node):
        key = node[i]
        if not isinstance(key, str) or not key.startswith(":"):
            hint = " (one ')' too many before it?)" if isinstance(key, Node) else ""
            raise PDDLError(f"expected a ':keyword', found {_show(key)}{hint}", file, line_of(key, node.line))
        if i + 1 >= len(node):
            raise PDDLError(f"'{key}' without a value", file, node.line)
        out.append((key, node[i + 1]))
        i += 2
    return out


def _show(x: object) -> str:
    return "a '(' list" if isinstance(x, Node) else f"'{x}'"


def split_glued_dashes(items: list) -> list:
    """`?j -joint` (the paper's domains write it) as `?j - joint`, as the `pddl` library and VAL read it."""
    if not any(isinstance(x, str) and len(x) > 1 and x[0] == "-" and not x[1].isdigit() for x in items):
        return items
    out: list = []
    for x in items:
        if isinstance(x, str) and len(x) > 1 and x[0] == "-" and not x[1].isdigit():
            out.extend(("-", x[1:]))
        else:
            out.append(x)
    return out
