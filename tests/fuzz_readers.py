"""Fuzzing the readers: mutated domain, problem and plan texts must either load or raise TeriyakiError
with a one-line message; never another exception, a hang or a memory blow-up.

    python tests/fuzz_readers.py N [SEED]     # prints one JSON summary line

Run as its own process (the test does) under a memory limit and with a time cap per input, so that a
blow-up or a hang shows as a failure instead of taking the test runner down. Used by test_fuzz.py with a
CI budget; a longer run is `python tests/fuzz_readers.py 100000`.
"""

from __future__ import annotations

import json
import os
import random
import re
import resource
import signal
import sys
import traceback
from pathlib import Path

sys.setrecursionlimit(10_000)  # a deep nest must fail by rule, not by the interpreter's small default
HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "src"))
os.environ["TERIYAKI_CACHE_DIR"] = "off"  # thousands of mutated domains: none of them worth caching

from teriyaki.domains import resolve_domain  # noqa: E402
from teriyaki.pddl import Task, TeriyakiError  # noqa: E402
from teriyaki.pddl.plan import format_plan, parse_plan  # noqa: E402
from teriyaki.pddl.syntax import load_domain_text, load_problem_text  # noqa: E402
from teriyaki.pddl.validate import validate  # noqa: E402
from teriyaki.planners.lazy import lazy_ff  # noqa: E402

IPC = Path(os.environ.get("TERIYAKI_IPC2023", HERE.parents[1] / "shared" / "ipc2023-learning"))
REFERENCE = Path(os.environ.get("TERIYAKI_REFERENCE", HERE.parents[1] / "shared" / "reference"))
MEMORY = 1 << 30  # bytes
SECONDS_PER_INPUT = 10


class Hang(Exception):
    pass


def seeds() -> list[tuple[str, str, str, str]]:
    """(name, domain text, problem text, plan text) for joint_bar and the IPC domains found."""
    out = []
    problems = sorted((REFERENCE / "test" / "problems").glob("*.pddl"))
    cases = [("joint_bar_no_macro", resolve_domain("joint_bar_no_macro").text, problems[0])] if problems else []
    for d in sorted(IPC.glob("*/domain.pddl")):
        cases.append((d.parent.name, d.read_text(), d.parent / "training" / "easy" / "p01.pddl"))
    for name, dom, prob in cases:
        task = Task.from_files(load_domain_text(dom), prob)
        plan = lazy_ff(task, time_limit=30).plan or []
        out.append((name, dom, prob.read_text(), format_plan(plan)))
    return out


TOKEN = re.compile(r"\(|\)|[^\s()]+")


def mutate(text: str, rng: random.Random) -> str:
    tokens = TOKEN.findall(text)
    kind = rng.randrange(11)
    i = rng.randrange(len(tokens)) if tokens else 0
    if kind == 0:  # drop a parenthesis
        parens = [k for k, t in enumerate(tokens) if t in "()"]
        if parens:
            del tokens[rng.choice(parens)]
    elif kind == 1:  # duplicate a parenthesis
        parens = [k for k, t in enumerate(tokens) if t in "()"]
        if parens:
            k = rng.choice(parens)
            tokens.insert(k, tokens[k])
    elif kind == 2 and tokens:  # drop a token
        del tokens[i]
    elif kind == 3 and tokens:  # duplicate a token
        tokens.insert(i, tokens[i])
    elif kind == 4 and len(tokens) > 1:  # swap two tokens
        j = rng.randrange(len(tokens))
        tokens[i], tokens[j] = tokens[j], tokens[i]
    elif kind == 5 and tokens:  # an unknown name
        tokens[i] = rng.choice(["zzz-unknown", "?undeclared", "-", ":nosuchkey", "1e309", "\u00e9t\u00e9"])
    elif kind == 6:  # binary bytes
        junk = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 40))).decode("latin-1")
        return text[: len(text) * i // max(1, len(tokens))] + junk + text[len(text) * i // max(1, len(tokens)):]
    elif kind == 7:  # deep nesting
        depth = rng.choice([50, 500, 5000, 50_000])
        return text.replace("(and", "(and " + "(and " * depth + ")" * depth, 1) if rng.random() < 0.5 else \
            "(" * depth + text + ")" * depth
    elif kind == 8:  # huge input
        return text * rng.choice([10, 100, 1000])
    elif kind == 9:  # truncated
        return text[: rng.randrange(len(text) + 1)]
    else:  # wrong arity: drop one argument of an atom
        for _ in range(20):
            k = rng.randrange(len(tokens)) if tokens else 0
            if k + 2 < len(tokens) and tokens[k] == "(" and tokens[k + 2] not in "()":
                del tokens[k + 2]
                break
    return " ".join(tokens)


_tasks: dict[str, Task] = {}


def check(kind: str, seed: tuple[str, str, str, str], text: str) -> str | None:
    """None if the reader behaved; otherwise what went wrong."""
    name, dom, prob, plan = seed
    if name not in _tasks:  # the unmutated task, parsed and grounded once
        domain = load_domain_text(dom)
        _tasks[name] = Task(domain, load_problem_text(prob, domain))
    task = _tasks[name]
    try:
        if kind == "domain":
            load_domain_text(text, f"{name}/domain.pddl")
        elif kind == "problem":
            load_problem_text(text, task.domain, f"{name}/problem.pddl")
        else:
            validate(task, parse_plan(text, f"{name}/plan"))
    except TeriyakiError as e:
        message = str(e)
        if "\n" in message or not message.strip():
            return f"not a one-line message: {message[:200]!r}"
    except Hang:
        return "hang"
    except MemoryError:
        return "memory"
    except BaseException as e:  # noqa: BLE001 -- the point: anything else is a bug
        return f"{type(e).__name__}: {str(e)[:200]} @ {traceback.extract_tb(e.__traceback__)[-1].filename}"
    return None


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
    rng = random.Random(int(sys.argv[2]) if len(sys.argv) > 2 else 0)
    base = seeds()
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))

    def alarm(signum: int, frame: object) -> None:
        raise Hang

    signal.signal(signal.SIGALRM, alarm)
    failures, counts = [], {"domain": 0, "problem": 0, "plan": 0}
    for k in range(n):
        seed = rng.choice(base)
        kind = rng.choice(list(counts))
        original = {"domain": seed[1], "problem": seed[2], "plan": seed[3]}[kind]
        text = mutate(original, rng)
        signal.alarm(SECONDS_PER_INPUT)
        problem = check(kind, seed, text)
        signal.alarm(0)
        counts[kind] += 1
        if problem is not None:
            failures.append({"input": k, "domain": seed[0], "kind": kind, "problem": problem, "text": text[:300]})
    print(json.dumps({"inputs": n, "counts": counts, "failures": failures[:20], "n_failures": len(failures)}))


if __name__ == "__main__":
    main()
