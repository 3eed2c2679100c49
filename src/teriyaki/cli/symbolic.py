"""Commands on PDDL alone: validate a plan, solve with a symbolic planner, generate problems."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..names import SYMBOLIC_PLANNERS
from ..pddl.errors import TeriyakiError
from .options import DOMAIN_HELP, FAMILY_HELP, add_source_options, generator_params, time_left


def add_validate(sub: argparse._SubParsersAction) -> None:
    v = sub.add_parser("validate", help="validate a plan; exit 0 valid, 1 invalid, 2 bad input")
    v.add_argument("domain", help=DOMAIN_HELP)
    v.add_argument("problem")
    v.add_argument("plan")
    v.add_argument("--json", action="store_true", help="print the verdict as one JSON object")
    v.set_defaults(func=run_validate)


def run_validate(args: argparse.Namespace) -> int:
    from ..domains import resolve_domain
    from ..pddl.lazy import LazyTask
    from ..pddl.plan import read_plan
    from ..pddl.validate import validate

    # Only the actions the plan names are instantiated (as VAL does), not the whole task.
    task = LazyTask.from_files(resolve_domain(args.domain), args.problem)
    result = validate(task, read_plan(args.plan))
    if args.json:
        print(json.dumps({"plan": str(args.plan), **result.to_dict()}))
    elif result.valid:
        print(f"Plan valid ({result.steps} steps, cost {result.cost:g})" if task.metric else
              f"Plan valid ({result.steps} steps)")
    else:
        print(f"Plan invalid: {result.failure}")
    return 0 if result.valid else 1


def add_solve(sub: argparse._SubParsersAction) -> None:
    s = sub.add_parser("solve", help="solve a problem with a symbolic planner; the IPC plan goes to stdout")
    s.add_argument("domain", help=DOMAIN_HELP)
    s.add_argument("problem")
    s.add_argument("--planner", choices=[*SYMBOLIC_PLANNERS, "external"], default="bfs",
                   help="bfs: optimal; gbfs: fast satisficing (goal count); ff: lazy greedy search with the FF "
                   "heuristic and preferred operators; fd, fd-opt: Fast Downward; external: --planner-cmd")
    s.add_argument("--planner-cmd", help="external planner command template, e.g. 'probe -d {domain} -i {problem} "
                   "-o {plan}' (without {plan} the plan is read from its stdout)")
    s.add_argument("--timeout", type=float, default=None, help="seconds for the whole command (parsing and "
                   "grounding included), kept by a watchdog process")
    s.add_argument("-o", "--output", help="also write the plan to this file")
    s.set_defaults(func=run_solve, wall_limit=lambda a: a.timeout, on_limit=_solve_on_limit)


def run_solve(args: argparse.Namespace) -> int:
    from ..domains import resolve_domain
    from ..pddl import Task
    from ..pddl.plan import format_plan, write_plan
    from ..planners import PLANNERS, NoPlan, PlannerTimeout

    task = Task.from_files(resolve_domain(args.domain), args.problem)
    limit = time_left(args)  # --timeout covers the whole command: parsing and grounding included
    try:
        if args.planner == "external":
            from ..planners.external import run_command

            if not args.planner_cmd:
                raise TeriyakiError("--planner external needs --planner-cmd 'TEMPLATE with {domain} {problem} "
                                    "[{plan}]'")
            result = run_command(task, args.planner_cmd, limit)
        else:
            result = PLANNERS[args.planner](task, time_limit=limit)
    except (PlannerTimeout, NoPlan) as e:
        print(f"teriyaki: no plan: {e}", file=sys.stderr)
        return 1
    if result.plan is None:
        print("teriyaki: no plan: the problem is unsolvable (search space exhausted)", file=sys.stderr)
        return 1
    sys.stdout.write(format_plan(result.plan))
    if args.output:
        write_plan(args.output, result.plan)
    kernel = f", {result.stats['kernel']} FF kernel" if "kernel" in result.stats else ""
    cost = f", cost {result.cost:g}" if task.metric else ""
    print(f"{args.planner}: {len(result.plan)} steps{cost}, {result.seconds:.3f} s, {result.expanded} expanded{kernel}",
          file=sys.stderr)
    return 0


def _solve_on_limit(args: argparse.Namespace, seconds: float) -> int:
    print(f"teriyaki: no plan: time limit of {args.timeout:g} s reached (stopped at {seconds:.2f} s)",
          file=sys.stderr)
    return 1


def add_generate(sub: argparse._SubParsersAction) -> None:
    g = sub.add_parser("generate", help="write random problems of a domain: a family (built-in or a plug-in), "
                       "random walks from an example task, or a generator command")
    g.add_argument("--domain", "--domain-file", dest="domain", required=True,
                   help=FAMILY_HELP + " with --generator, --example or --generator-cmd")
    g.add_argument("--n", type=int, required=True, help="number of distinct problems")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--out", required=True, help="output folder (gets domain.pddl and problems/)")
    add_source_options(g)
    w = g.add_argument_group("any domain", "no generator code: tasks by random walks from an example task's initial "
                             "state (solvable by construction), or the problems a command prints")
    w.add_argument("--example", metavar="TASK", help="example task: new tasks keep its objects, static facts and "
                   "costs; initial states and goals come from random walks")
    w.add_argument("--init-steps", default="0:30", metavar="MIN:MAX", help="walk from the example's initial state "
                   "to a new one (default 0:30)")
    w.add_argument("--goal-steps", default="3:40", metavar="MIN:MAX", help="further walk to the state the goal is "
                   "drawn from (default 3:40)")
    w.add_argument("--goal-size", type=int, help="goal atoms per task (default: as many as the example's goal, "
                   "times --scale)")
    w.add_argument("--scale", type=float, default=1.0, help="objects of every type, times the example's (clones "
                   "of its objects; default 1)")
    w.add_argument("--objects", action="append", default=[], metavar="TYPE=N", help="N objects of TYPE (repeatable)")
    w.add_argument("--generator-cmd", metavar="'CMD {seed} {size}'", help="a shell command that prints one "
                   "problem (the field's generators): {seed} and {size} are filled in per problem")
    w.add_argument("--size", action="append", default=[], help="value(s) for {size}, cycled (repeatable)")
    g.set_defaults(func=run_generate)


def run_generate(args: argparse.Namespace) -> int:
    from ..atomic import atomic_write_text
    from ..domains.family import problem_source

    if args.example and args.generator_cmd:
        raise TeriyakiError("generate: give --example or --generator-cmd, not both")
    if args.example or args.generator_cmd:
        text, generate = any_domain_source(args)
    else:
        text, generate = problem_source(args.domain, args.generator, generator_params(args))
    problems = generate(args.n, args.seed)
    out = Path(args.out)
    atomic_write_text(out / "domain.pddl", text)
    width = max(5, len(str(args.n)))
    for i, p in enumerate(problems, start=1):
        atomic_write_text(out / "problems" / f"problem_{i:0{width}d}.pddl", p)
    print(f"wrote {out / 'domain.pddl'} and {len(problems)} problems in {out / 'problems'}", file=sys.stderr)
    return 0


def any_domain_source(args: argparse.Namespace) -> tuple[str, object]:
    """The domain text and `(n, seed) -> texts` of --example (random walks) or --generator-cmd."""
    from ..domains.command import CommandGenerator
    from ..domains.walks import WalkGenerator, WalkSettings, parse_objects, parse_range
    from ..pddl.syntax import read_text

    text = read_text(args.domain)
    if args.example:
        settings = WalkSettings(parse_range(args.init_steps, "--init-steps"),
                                parse_range(args.goal_steps, "--goal-steps"), args.goal_size, args.scale,
                                parse_objects(args.objects))
        return text, WalkGenerator(args.domain, args.example, settings).generate
    return text, CommandGenerator(args.domain, args.generator_cmd, args.size or ["1"]).generate


COMMANDS = (add_validate, add_solve, add_generate)
