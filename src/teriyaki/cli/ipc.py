"""The IPC learning track's two commands: `learn` (training tasks -> a domain knowledge file) and `plan-task`
(DK + task -> PLAN.1, within the competition's time limit, kept by a watchdog process)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..ipc.config import DEAD_ENDS, FALLBACK_LANDMARKS, IMPROVE_TIME, PREFERRED_K, TIME_LIMIT, VALUE_QUEUE, LearnConfig
from .options import default_of, given, time_left

LEARN_OPTIONS = ("teacher_time", "optimal_time", "time_budget", "epochs", "hidden", "iterations", "workers", "seed",
                 "threads")


def add_learn(sub: argparse._SubParsersAction) -> None:
    lr = sub.add_parser("learn", help="IPC learning track: learn domain knowledge DK from training tasks")
    lr.add_argument("dk", help="domain knowledge file to write (one safetensors file, written atomically)")
    lr.add_argument("domain")
    lr.add_argument("tasks", nargs="+", metavar="TASK")
    lr.add_argument("--teacher-time", type=float, help="seconds per task for each teacher planner (ff, and Fast "
                    f"Downward lama-first when installed; default {default_of(LearnConfig, 'teacher_time')})")
    lr.add_argument("--optimal-time", type=float, help="seconds for an optimal plan by bfs before the teachers "
                    f"(default {default_of(LearnConfig, 'optimal_time'):g}: none)")
    lr.add_argument("--time-budget", type=float, help="seconds for the whole run (default "
                    f"{default_of(LearnConfig, 'time_budget')})")
    for name in ("epochs", "hidden", "iterations"):
        lr.add_argument(f"--{name}", type=int, help=f"default {default_of(LearnConfig, name)}")
    lr.add_argument("--workers", type=int, help="teacher processes (default: all cores)")
    lr.add_argument("--seed", type=int, help=f"default {default_of(LearnConfig, 'seed')}")
    lr.add_argument("--threads", type=int, help="torch threads (default 1)")
    lr.add_argument("--quiet", action="store_true")
    lr.set_defaults(func=run_learn)


def run_learn(args: argparse.Namespace) -> int:
    from ..ipc.learn import learn

    cfg = LearnConfig(dk=Path(args.dk), domain=Path(args.domain), tasks=[Path(t) for t in args.tasks],
                      **given(args, LearnConfig, LEARN_OPTIONS))
    summary = learn(cfg, progress=not args.quiet)
    print(json.dumps(summary))
    print(f"domain knowledge written to {args.dk}{' (stopped by a signal)' if summary['stopped'] else ''}",
          file=sys.stderr)
    return 0


def add_plan_task(sub: argparse._SubParsersAction) -> None:
    pt = sub.add_parser("plan-task", help="IPC learning track: plan TASK with DK, write PLAN.1 if it is valid (then "
                           "PLAN.2, ...: each a cheaper plan)")
    pt.add_argument("dk")
    pt.add_argument("domain")
    pt.add_argument("task")
    pt.add_argument("plan", help="plan file prefix: the plan goes to PLAN.1")
    pt.add_argument("--time-limit", type=float, default=TIME_LIMIT,
                    help=f"seconds (default {TIME_LIMIT:g}, the competition's), process start-up included; a "
                    "watchdog ends the process just before it, with the best valid plan found so far written")
    pt.add_argument("--no-fallback", action="store_true", help="the learned policy and its search only")
    pt.add_argument("--improve-time", type=float, default=IMPROVE_TIME, help="share of the time limit for a "
                    f"second plan by ff from the initial state, written as the next PLAN.N if cheaper (default "
                    f"{IMPROVE_TIME:g}; 0: none)")
    pt.add_argument("--policy-preferred", type=int, default=PREFERRED_K, metavar="K",
                    help="the ff fallback also takes the policy's K best actions per state as preferred operators, "
                    f"in a queue of their own (default {PREFERRED_K}; 0: FF's helpful actions only)")
    pt.add_argument("--dead-ends", action=argparse.BooleanOptionalAction, default=DEAD_ENDS,
                    help="the greedy policy skips successors that the state equation (an LP) proves dead ends, in "
                    f"tasks with resources that run out (default {'on' if DEAD_ENDS else 'off'})")
    pt.add_argument("--value-queue", action=argparse.BooleanOptionalAction, default=VALUE_QUEUE,
                    help="the ff fallback also keeps a queue of successors ordered by the policy's value head "
                    f"(default {'on' if VALUE_QUEUE else 'off'})")
    pt.add_argument("--fallback-landmarks", action=argparse.BooleanOptionalAction, default=FALLBACK_LANDMARKS,
                    help="the ff fallback from the policy's last state keeps lama-first's landmark queues; the restart "
                    f"from the initial state takes the other setting (default {'on' if FALLBACK_LANDMARKS else 'off'})")
    pt.set_defaults(func=run_plan_task, wall_limit=_plan_task_limit, on_limit=_plan_task_on_limit)


def run_plan_task(args: argparse.Namespace) -> int:
    from ..ipc.plan_task import plan_task

    left = time_left(args)
    r = plan_task(args.dk, args.domain, args.task, args.plan,
                  time_limit=args.time_limit if left is None else left,
                  fallback=None if args.no_fallback else "ff", improve_time=args.improve_time,
                  improve_share_of=args.time_limit, preferred_k=args.policy_preferred,
                  value_queue=args.value_queue, dead_ends=args.dead_ends,
                  fallback_landmarks=args.fallback_landmarks)
    print(json.dumps({**r.__dict__, "plan_file": str(r.plan_file) if r.plan_file else None}))
    if not r.solved:
        print(f"teriyaki: no plan written: {r.stop_reason}{': ' + r.error if r.error else ''}", file=sys.stderr)
    return 0 if r.solved else 1


def _plan_files(prefix: str) -> dict[Path, int]:
    """The PLAN.N files beside `prefix`, with their mtime_ns (so that only files this run wrote count)."""
    return {f: f.stat().st_mtime_ns for f in Path(prefix).parent.glob(Path(prefix).name + ".*")
            if f.suffix[1:].isdigit()}


def _plan_task_limit(args: argparse.Namespace) -> float:
    """The limit, noting first which PLAN.N files exist already (the on-limit report ignores them)."""
    args.plans_before = _plan_files(args.plan)
    return args.time_limit


def _plan_task_on_limit(args: argparse.Namespace, seconds: float) -> int:
    """The watchdog stopped plan-task at its limit: report the plans it had written (each one validated and
    written atomically before the kill), exit 0 if there is one."""
    from ..pddl.plan import read_plan

    written = sorted((f for f, mtime in _plan_files(args.plan).items() if args.plans_before.get(f) != mtime),
                     key=lambda f: int(f.suffix[1:]))
    best = written[-1] if written else None
    summary = {"solved": best is not None, "plan_file": str(best) if best else None,
               "steps": len(read_plan(best)) if best else None, "seconds": round(seconds, 3),
               "stop_reason": f"stopped by the watchdog at the {args.time_limit:g} s limit"}
    print(json.dumps(summary))
    if best is None:
        print(f"teriyaki: no plan written: time limit of {args.time_limit:g} s reached", file=sys.stderr)
    return 0 if best is not None else 1


COMMANDS = (add_learn, add_plan_task)
