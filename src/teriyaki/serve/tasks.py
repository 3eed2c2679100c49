"""From request fields to tasks: PDDL texts, lists of facts, and the paper's prompt format.

A robot asks again and again about the same objects in new states, so a request may give `state`
and `goal` as facts instead of a whole problem; the objects and static facts then come from the
request's `problem` or, for a built-in domain, from its standard instance (the paper's 4-link bar).
The paper's prompt (fluent `:init` + `:goal`, no objects, no static facts) is read the same way.
"""

from __future__ import annotations

import re

from ..domains import is_joint_bar
from ..domains.joint_bar import generate_texts
from ..pddl import DomainModel, Task, TeriyakiError, load_problem_text
from ..pddl.grounding import conjuncts
from ..pddl.lazy import LazyTask

_ATOM = re.compile(r"\(\s*([^\s()]+)((?:\s+[^\s()]+)*)\s*\)")
_templates: dict[int, str] = {}


def parse_facts(text: str, where: str) -> list[tuple[str, ...]]:
    """Ground atoms written as `(pred a b)`, in any layout; `and` wrappers and `:init` headers skipped."""
    atoms = [(m.group(1).lower(), *m.group(2).lower().split()) for m in _ATOM.finditer(text)]
    if not atoms and text.strip():
        raise TeriyakiError(f"{where}: no atoms of the form (predicate object ...) found")
    return atoms


def check_facts(task: Task | LazyTask, facts: list[tuple[str, ...]], where: str) -> None:
    """Every fact names a known predicate with its arity and known objects (else one line, the first)."""
    preds = task.domain.predicates
    for f in facts:
        if f[0] not in preds:
            raise TeriyakiError(f"{where}: unknown predicate {f[0]} in ({' '.join(f)})")
        if len(f) - 1 != len(preds[f[0]]):
            raise TeriyakiError(f"{where}: ({' '.join(f)}) has {len(f) - 1} arguments; {f[0]} takes "
                                f"{len(preds[f[0]])}")
        for o in f[1:]:
            if o not in task.objects:
                raise TeriyakiError(f"{where}: unknown object {o} in ({' '.join(f)})")


def template_problem(domain: DomainModel) -> str | None:
    """The standard instance of a built-in family (objects and static facts), if it has one."""
    if not is_joint_bar(domain):
        return None
    if id(domain) not in _templates:
        _templates[id(domain)] = generate_texts(1, 0)[0]
    return _templates[id(domain)]


def build_task(domain: DomainModel, problem: str | None, state: list[str] | str | None = None,
               goal: list[str] | str | None = None, max_objects: int | None = None,
               lazy: bool = False) -> Task | LazyTask:
    """`problem`'s task, with `state` / `goal` (facts) replacing its initial state and goal; with `lazy`, a task
    that instantiates only the actions it is asked about (a plan's check)."""
    if problem is None:
        problem = template_problem(domain)
        if problem is None:
            raise TeriyakiError(f"domain {domain.name}: give a problem (its objects and static facts)")
        if state is None or goal is None:
            raise TeriyakiError("without a problem, give both state and goal")
    model = load_problem_text(problem, domain, "problem")
    if max_objects is not None and len(model.objects) > max_objects:
        raise TeriyakiError(f"problem: {len(model.objects)} objects; this server allows at most {max_objects}")
    task = (LazyTask if lazy else Task)(domain, model)  # a fresh object per request (the grounding is shared)
    if state is not None:
        facts = parse_facts(_joined(state), "state")
        check_facts(task, facts, "state")
        task.init = task.state_from_facts(facts)
    if goal is not None:
        facts = [f for f in parse_facts(_joined(goal), "goal") if f[0] != "and"]
        check_facts(task, facts, "goal")
        task = task.with_goal(facts)
    return task


def paper_prompt_task(domain: DomainModel, prompt: str) -> Task:
    """The task of a prompt in the paper's format: `[--TAG] (:init facts) (:goal (and facts)) ###`."""
    body = prompt.split("###")[0]
    lower = body.lower()
    i, g = lower.find("(:init"), lower.find("(:goal")
    if i < 0 or g < i:
        raise TeriyakiError("prompt: expected the paper's format: (:init ...) then (:goal (and ...)), ending ###")
    init = [f for f in parse_facts(body[i + len("(:init"):g], "prompt :init")]
    goal = [f for f in parse_facts(body[g + len("(:goal"):], "prompt :goal") if f[0] != "and"]
    template = template_problem(domain)
    if template is None:
        template = _problem_from_atoms(domain, init + goal)
    return build_task(domain, template, [_show(f) for f in init], [_show(f) for f in goal])


def goal_facts(task: Task) -> list[str]:
    """The task's goal conditions as PDDL text, one per conjunct."""
    return [str(c) for c in conjuncts(task.problem.goal)]


def _problem_from_atoms(domain: DomainModel, atoms: list[tuple[str, ...]]) -> str:
    """A problem whose objects are those the atoms mention, typed by the predicates' signatures."""
    objects: dict[str, str] = {}
    for a in atoms:
        sig = domain.predicates.get(a[0])
        if sig is None:
            raise TeriyakiError(f"prompt: unknown predicate {a[0]} in ({' '.join(a)})")
        for o, t in zip(a[1:], sig):
            if o not in domain.constants:
                objects.setdefault(o, t)
    objs = " ".join(f"{o} - {t}" if t else o for o, t in objects.items())
    return f"(define (problem prompt) (:domain {domain.name}) (:objects {objs}) (:init) (:goal (and)))"


def _joined(facts: list[str] | str) -> str:
    return facts if isinstance(facts, str) else " ".join(facts)


def _show(f: tuple[str, ...]) -> str:
    return "(" + " ".join(f) + ")"
