"""Training-pair formats: the paper's prompt/completion JSONL and the chat-messages JSONL.

Paper format (Teriyaki): prompt = the fluent part of `:init` plus `:goal` (static facts dropped),
ending in `\\n\\n###\\n\\n`; completion = a space, the IPC plan, and `\\n END`. NO-MACRO prompts start
with the tag `\\n--NO-MACRO`.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..domains import is_joint_bar, is_macro
from ..pddl import Task
from ..pddl.grounding import conjuncts
from ..pddl.plan import format_plan

PROMPT_END = "\n\n###\n\n"
COMPLETION_END = "\n END"


def fluent_init(task: Task) -> list[str]:
    """The initial facts that some action can change, in the order the problem file lists them."""
    text = task.problem.text.lower()
    facts = [a for a in task.problem.init if a.pred not in task.static_predicates]
    return [str(a) for a in sorted(facts, key=lambda a: (text.find(str(a).lower()), str(a)))]


def goal_literals(task: Task) -> list[str]:
    return [str(c) for c in conjuncts(task.problem.goal)]


def problem_text(task: Task) -> str:
    init = "\n".join("    " + f for f in fluent_init(task))
    goal = "\n".join("    " + g for g in goal_literals(task))
    return f"(:init\n{init})\n(:goal\n(and\n{goal}\n    )\n)"


def paper_tag(task: Task) -> str | None:
    """The tag the paper's prompts start with: `NO-MACRO` for the joint_bar NO-MACRO domain, else none."""
    return "NO-MACRO" if is_joint_bar(task.domain) and not is_macro(task.domain) else None


def paper_prompt(task: Task, tag: str | None = None) -> str:
    return (f"\n--{tag}\n" if tag else "") + problem_text(task) + PROMPT_END


def paper_completion(plan: Sequence[object]) -> str:
    return " " + format_plan(plan).rstrip("\n") + COMPLETION_END


def chat_record(task: Task, plan: Sequence[object], domain_name: str) -> dict:
    return {"messages": [
        {"role": "system", "content": f"You are a PDDL planner for the domain '{domain_name}'. Answer with the "
                                      "plan in IPC format, one action per line, and nothing else."},
        {"role": "user", "content": problem_text(task)},
        {"role": "assistant", "content": format_plan(plan).rstrip("\n")},
    ]}
