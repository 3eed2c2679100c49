"""`teriyaki pipeline`: bring your own domain, from a domain file and an example task to a trained, evaluated model
folder (generate -> teachers -> validate -> train -> evaluate), with no code."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..byo.pipeline import PipelineConfig
from ..pddl.errors import TeriyakiError
from .options import default_of, given

OPTIONS = ("tasks", "held_out", "seed", "goal_size", "generator_cmd", "time_budget", "teacher_time", "optimal_time",
           "eval_time",
           "epochs", "hidden", "iterations", "workers", "threads")


def add_pipeline(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("pipeline", help="bring your own domain: generate tasks from an example, solve, validate, "
                       "train the relational model and evaluate it, into a model folder (resumable)")
    p.add_argument("domain", help="domain file")
    p.add_argument("examples", nargs="+", metavar="EXAMPLE", help="example task(s): new tasks keep their objects")
    p.add_argument("--out", required=True, help="output folder (the model folder is OUT/model)")
    g = p.add_argument_group("tasks")
    g.add_argument("--tasks", type=int, help="training tasks to generate (default "
                   f"{default_of(PipelineConfig, 'tasks')})")
    g.add_argument("--held-out", type=int, help="generated tasks kept out of training for evaluation (default "
                   f"{default_of(PipelineConfig, 'held_out')})")
    g.add_argument("--seed", type=int, help="default 0")
    g.add_argument("--init-steps", metavar="MIN:MAX", help="walk to a new initial state (default 0:30)")
    g.add_argument("--goal-steps", metavar="MIN:MAX", help="further walk to the goal's state (default 3:40)")
    g.add_argument("--goal-size", type=int, help="goal atoms per task (default: the example's, times the scale)")
    g.add_argument("--scale", metavar="F[,F...]", help="object counts x the example's, each scale its share of the "
                   "tasks (e.g. 1,2,3: models meet larger tasks; default 1, and 1,2 where the example has one "
                   "object of a kind its goal is about)")
    g.add_argument("--objects", action="append", default=[], metavar="TYPE=N", help="N objects of TYPE (repeatable)")
    g.add_argument("--generator-cmd", metavar="'CMD {seed} {size}'", help="instead of walks: a command printing one "
                   "problem")
    g.add_argument("--size", action="append", default=[], help="value(s) for {size}, cycled (repeatable)")
    t = p.add_argument_group("learning")
    t.add_argument("--time-budget", type=float, help="seconds for generation, teachers and training (default "
                   f"{default_of(PipelineConfig, 'time_budget'):g})")
    t.add_argument("--teacher-time", type=float, help="seconds per task and teacher (default "
                   f"{default_of(PipelineConfig, 'teacher_time'):g})")
    t.add_argument("--optimal-time", type=float, help="seconds for an optimal teacher plan (bfs) before ff and "
                   f"lama-first (default {default_of(PipelineConfig, 'optimal_time'):g}; 0: none)")
    for name in ("epochs", "hidden", "iterations"):
        t.add_argument(f"--{name}", type=int, help=f"default {default_of(PipelineConfig, name)}")
    t.add_argument("--workers", type=int, help="teacher processes (default 1)")
    t.add_argument("--threads", type=int, help="torch threads (default 1)")
    p.add_argument("--eval-time", type=float, help="seconds per evaluated task (default "
                   f"{default_of(PipelineConfig, 'eval_time'):g})")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=run_pipeline_command)


def run_pipeline_command(args: argparse.Namespace) -> int:
    from ..byo.pipeline import run_pipeline
    from ..domains.walks import parse_objects, parse_range

    kw = given(args, PipelineConfig, OPTIONS)
    for name in ("init_steps", "goal_steps"):
        if getattr(args, name):
            kw[name] = parse_range(getattr(args, name), "--" + name.replace("_", "-"))
    if args.size:
        kw["sizes"] = args.size
    if args.scale:
        try:
            kw["scales"] = [float(x) for x in args.scale.split(",")]
        except ValueError:
            raise TeriyakiError(f"--scale {args.scale!r}: expected numbers, e.g. 1,2,3") from None
        if any(f <= 0 for f in kw["scales"]):
            raise TeriyakiError(f"--scale {args.scale!r}: scales must be positive")
    if args.objects:
        kw["objects"] = list(parse_objects(args.objects))
    if args.goal_steps:
        kw["calibrate"] = False  # the user's walk lengths, as given
    cfg = PipelineConfig(domain=Path(args.domain), examples=[Path(e) for e in args.examples], out=Path(args.out),
                         **kw)
    summary = run_pipeline(cfg, ["teriyaki", *sys.argv[1:]], progress=not args.quiet)
    print(json.dumps(summary))
    d = summary["distribution"]
    cost, objects = d["train_teacher_cost"] or {}, d["objects"] or {}
    for example, e in d["examples"].items():
        print(f"{example}: teacher cost {e['cost']}, {e['objects']} objects; generated tasks: teacher cost median "
              f"{cost.get('median')} (q1 {cost.get('q1')}, max {cost.get('max')}), objects {objects.get('min')}-"
              f"{objects.get('max')} (median {objects.get('median')})", file=sys.stderr)
    print(f"model folder: {summary['model']}; plan with: {summary['commands']['plan']}", file=sys.stderr)
    return 0


COMMANDS = (add_pipeline,)
