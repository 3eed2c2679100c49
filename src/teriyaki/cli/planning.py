"""Commands that plan with a model: `plan` (streaming, three backends), `evaluate`, `simulate` and `report`.
Every one of them takes the same model options (`options.add_model_options`)."""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
from pathlib import Path

from ..eval.config import CHOICES as REPORT_ROWS
from ..eval.config import DOMAINS as REPORT_DOMAINS
from ..eval.config import PLANNERS as REPORT_DEFAULT_ROWS
from ..eval.config import ReportConfig
from ..names import SPEM_MODES, SYMBOLIC_PLANNERS
from ..pddl.errors import TeriyakiError
from .options import (
    DOMAIN_HELP,
    FAMILY_HELP,
    add_model_options,
    add_source_options,
    default_of,
    generator_params,
    given,
    label_pairs,
    model_planner,
    time_left,
)


def add_plan(sub: argparse._SubParsersAction) -> None:
    pl = sub.add_parser("plan", help="plan with a neural planner, streaming each action as it is decoded")
    pl.add_argument("domain", help=DOMAIN_HELP + "; built-ins have a shipped model")
    pl.add_argument("problem")
    pl.add_argument("--json", action="store_true", help="a summary object after the plan")
    add_model_options(pl)
    pl.add_argument("--backend", choices=["local", "openai", "hf"], default="local",
                    help="local: a teriyaki model; openai: an OpenAI-compatible completions server; hf: a local "
                    "Hugging Face model")
    o = pl.add_argument_group("--backend openai", "stream from an OpenAI-compatible completions server (ours, vLLM, "
                              "a hosted model) in the paper's prompt format; each action is checked as it arrives; "
                              "--model is the server's model name")
    o.add_argument("--base-url", help="e.g. http://127.0.0.1:8000/v1")
    o.add_argument("--api-key", help="default: OPENAI_API_KEY")
    h = pl.add_argument_group("--backend hf", "a local Hugging Face model (--model DIR), open-loop, masked unless "
                              "--no-mask")
    h.add_argument("--temperature", type=float, help="default 0, as the paper")
    h.add_argument("--max-tokens", type=int, help="default 1024")
    h.add_argument("--presence-penalty", type=float, help="default 0, as the paper")
    h.add_argument("--frequency-penalty", type=float, help="default 0, as the paper")
    h.add_argument("--stop", help="stop sequence (default END, as the paper)")
    pl.add_argument("--time-limit", type=float, metavar="S",
                    help="seconds for the whole command, start-up included, kept by a watchdog as plan-task keeps "
                    "it (exit 1 with what was printed where no plan reached the goal). With a relational model (a "
                    "pipeline's or learn's): plan-task's planner -- the policy, its search and the ff fallback, ff "
                    "also raced from the initial state on the other core, so never later than ff alone -- and the "
                    "plan is printed once it is found and validated, not streamed. Other models stream within it")
    pl.set_defaults(func=run_plan, wall_limit=lambda a: a.time_limit, on_limit=_plan_on_limit)


def _plan_on_limit(args: argparse.Namespace, seconds: float) -> int:
    print(f"teriyaki: plan does not reach the goal (time limit of {args.time_limit:g} s reached at {seconds:.2f} s)",
          file=sys.stderr)
    return 1


def _plan_raced(args: argparse.Namespace, domain, left: float) -> int:
    """`plan --model RELATIONAL --time-limit S`: plan-task's planner (policy, search, fallback, ff raced beside
    them) into a temporary folder, then the first valid plan printed (the improvement phase is plan-task's own)."""
    import tempfile

    from ..ipc.plan_task import plan_task

    with tempfile.TemporaryDirectory(prefix="teriyaki-plan-") as tmp:
        r = plan_task(args.model, domain, args.problem, Path(tmp) / "plan", time_limit=left, improve_time=0,
                      fallback=None if args.no_fallback else "ff")
        if r.solved:
            sys.stdout.write((Path(tmp) / "plan.1").read_text())
    if args.json:
        print(json.dumps({"reached_goal": r.solved, "valid": r.solved, "steps": r.first_steps,
                          "first_plan_s": r.first_plan_s, "seconds": round(r.seconds, 3), "winner": r.winner,
                          "greedy": r.greedy, "stop_reason": r.stop_reason, "error": r.error}))
    if not r.solved:
        print(f"teriyaki: plan does not reach the goal ({r.stop_reason}{': ' + r.error if r.error else ''})",
              file=sys.stderr)
    return 0 if r.solved else 1


def run_plan(args: argparse.Namespace) -> int:
    from ..domains import resolve_domain
    from ..model.arch import checkpoint_arch
    from ..pddl import Task
    from ..pddl.lazy import LazyTask
    from ..pddl.plan import ipc_line

    domain = resolve_domain(args.domain)
    # A remote model's actions are checked as they arrive, each instantiated when named: the first is checked
    # without waiting for the whole task's grounding (only a fallback grounds it).
    left = time_left(args)
    if left is not None and args.backend == "local" and args.model and checkpoint_arch(args.model) == "relational":
        return _plan_raced(args, domain, left)  # loads the model and grounds the task itself, once
    task = (LazyTask if args.backend == "openai" else Task).from_files(domain, args.problem)
    backends = {"openai": _openai_planner, "hf": _hf_planner, "local": model_planner}
    stream = backends[args.backend](args, domain).plan(task)
    for i, action in enumerate(stream):
        print(ipc_line(i, action), flush=True)
    s = stream.summary
    if args.json:
        print(json.dumps(s.to_dict()))
    if not s.reached_goal:
        print(f"teriyaki: plan does not reach the goal ({s.stop_reason}{': ' + s.error if s.error else ''})",
              file=sys.stderr)
    return 0 if s.reached_goal else 1


def _symbolic_fallback(args: argparse.Namespace, domain) -> str | None:
    """The fallback of a backend without a family of its own: optimal where it is cheap (the paper's domains),
    fast elsewhere."""
    from ..domains import is_joint_bar

    if args.no_fallback:
        return None
    return ("bfs" if is_joint_bar(domain) else "ff") if args.fallback == "auto" else args.fallback


def _hf_planner(args: argparse.Namespace, domain):
    try:
        from ..model.hf.planner import HFPlanner
    except ImportError as e:
        raise TeriyakiError(f"--backend hf needs the hf extra: pip install -e '.[hf]' ({e.name} missing)") from None
    if not args.model:
        raise TeriyakiError("--backend hf needs --model DIR (a model folder made by `train --backend hf`)")
    decoding = {k: getattr(args, k) for k in ("max_tokens", "temperature", "presence_penalty", "frequency_penalty",
                                             "stop") if getattr(args, k) is not None}  # else HFPlanner's defaults
    return HFPlanner.load(args.model, mask=not args.no_mask, fallback=_symbolic_fallback(args, domain), **decoding)


def _openai_planner(args: argparse.Namespace, domain):
    from ..remote.openai_planner import OpenAIPlanner

    if not args.base_url or not args.model:
        raise TeriyakiError("--backend openai needs --base-url URL and --model NAME")
    return OpenAIPlanner(args.base_url, args.model, args.api_key or os.environ.get("OPENAI_API_KEY"),
                         _symbolic_fallback(args, domain))


def add_evaluate(sub: argparse._SubParsersAction) -> None:
    e = sub.add_parser("evaluate", help="validity, steps, optimality gap and timings on a folder of problems")
    e.add_argument("--domain", required=True, help=DOMAIN_HELP)
    e.add_argument("--problems", help="a folder of problem files")
    e.add_argument("--data", help="a data set folder: evaluate one split, teacher plans as the reference")
    e.add_argument("--split", default="test", help="with --data (default: test)")
    e.add_argument("--planner", choices=["model", *SYMBOLIC_PLANNERS], default="model")
    e.add_argument("--timeout", type=float, help="seconds per problem for symbolic planners (default 60)")
    e.add_argument("--out", help="write summary.json, outcomes.jsonl and table.md here")
    e.add_argument("--limit", type=int, help="only the first N problems")
    e.add_argument("--no-optimal", action="store_true", help="skip the optimal (bfs) reference lengths")
    e.add_argument("--quiet", action="store_true")
    add_model_options(e)
    e.set_defaults(func=run_evaluate)


def run_evaluate(args: argparse.Namespace) -> int:
    from ..eval.evaluate import evaluate, markdown_table

    if (args.problems is None) == (args.data is None):
        raise TeriyakiError("evaluate: give either --problems DIR or --data DIR [--split test]")
    more = {"time_limit": args.timeout} if args.timeout is not None else {}
    model_options = {"max_steps": args.max_steps, **({"search": False} if args.no_search else {})}
    summary = evaluate(args.domain, args.problems, args.planner, args.model, args.out, args.limit,
                       mask=not args.no_mask, fallback=not args.no_fallback, optimal=not args.no_optimal,
                       progress=not args.quiet, data=args.data, split=args.split, fallback_planner=args.fallback,
                       open_loop=args.open_loop, model_options=model_options, **more)
    print(json.dumps(summary))
    print(markdown_table([summary]), file=sys.stderr)
    return 0


def add_simulate(sub: argparse._SubParsersAction) -> None:
    sm = sub.add_parser("simulate", help="SPEM vs sense-plan-act on a simulated, disturbed world (articulated "
                        "object for joint_bar)")
    sm.add_argument("--domain", required=True, help=FAMILY_HELP + " with --generator or --problems")
    sm.add_argument("--problems", metavar="DIR", help="episodes from this folder's problems, taken in turn (any "
                    "domain: e.g. a pipeline's OUT/tasks/test) instead of a generator")
    sm.add_argument("--episodes", type=int, default=100)
    sm.add_argument("--planner", nargs="+", choices=["model", *SYMBOLIC_PLANNERS], default=["model"],
                    help="one or more planners, each run on the same episodes")
    sm.add_argument("--mode", choices=SPEM_MODES, help="default: spem for the model, sense-plan-act for "
                    "symbolic planners")
    sm.add_argument("--disturbance-rate", type=float, default=0.0, help="human disturbances per second")
    sm.add_argument("--goal-change-rate", type=float, default=0.0, help="goal changes per second")
    sm.add_argument("--action-seconds", type=float, default=2.0, help="simulated duration of each action")
    sm.add_argument("--seed", type=int, default=0)
    sm.add_argument("--cold-cache", action="store_true", help="symbolic planners start every (re)plan from scratch "
                    "(no successor cache shared across plans and episodes), like an external planner process")
    sm.add_argument("--json", help="write summaries + episodes here, and the box plot beside it (.png)")
    sm.add_argument("--plot", help="with --json: the box plot here instead (e.g. docs/NAME.png)")
    sm.add_argument("--quiet", action="store_true")
    add_source_options(sm)
    add_model_options(sm)
    sm.set_defaults(func=run_simulate)


def run_simulate(args: argparse.Namespace) -> int:
    from ..domains import resolve_domain
    from ..execution.experiment import simulate, summarize, write_report
    from ..execution.simulated import Durations

    runs, summaries = {}, []
    for planner_name in args.planner:
        mode = args.mode or ("spem" if planner_name == "model" else "sense-plan-act")
        planner = model_planner(args, resolve_domain(args.domain)) if planner_name == "model" else planner_name
        label = f"{planner_name} ({mode}{', cold' if args.cold_cache and planner_name != 'model' else ''})"
        episodes = simulate(args.domain, args.episodes, planner, mode, args.disturbance_rate, args.goal_change_rate,
                            args.seed, Durations(default=args.action_seconds), progress=not args.quiet,
                            cold=args.cold_cache, generator=args.generator, params=generator_params(args),
                            problem_texts=_problem_texts(args.problems))
        runs[label] = episodes
        summaries.append(summarize(episodes, label))
    for s in summaries:
        print(json.dumps(s))
    if args.json:
        plot = args.plot or Path(args.json).with_suffix(".png")
        write_report(args.json, summaries, runs, plot)
        print(f"wrote {args.json} and {plot}", file=sys.stderr)
    return 0 if all(s["inapplicable_dispatched"] == 0 for s in summaries) else 1


def _problem_texts(folder: str | None) -> list[str] | None:
    from ..pddl.syntax import problem_files, read_text

    return None if folder is None else [read_text(f) for f in problem_files(folder)]


def add_report(sub: argparse._SubParsersAction) -> None:
    r = sub.add_parser("report", help="the paper's Table 2 and Figures 4-6 for every planner, in one run")
    r.add_argument("--problems", default="../shared/reference/test/problems", help="test problems (default: the "
                   "paper's 1000 in ../shared/reference/test/problems)")
    r.add_argument("--out", help="folder for results.md and the figures (default: docs), and results.json unless "
                   "--data-out")
    r.add_argument("--data-out", help="folder for results.json (default: reports with the default --out, else --out)")
    r.add_argument("--domain", nargs="+", help=f"default: {' '.join(REPORT_DOMAINS)}")
    r.add_argument("--planner", nargs="+", choices=REPORT_ROWS, help=f"rows (default: {' '.join(REPORT_DEFAULT_ROWS)}"
                   "); open-loop, open-loop-free: the shipped open-loop models (the paper's setting); relational: "
                   "the shipped relational model, where the domain has one")
    r.add_argument("--model", action="append", default=[], metavar="DOMAIN=DIR",
                   help="model for a domain (default: the shipped one)")
    r.add_argument("--curve", action="append", default=[], metavar="LABEL=METRICS.CSV",
                   help="a training run's metrics.csv for Figure 4 (repeatable)")
    r.add_argument("--limit", type=int, help="only the first N problems")
    r.add_argument("--fd-limit", type=int, help=f"Fast Downward on the first N problems only (default "
                   f"{default_of(ReportConfig, 'fd_limit')})")
    r.add_argument("--fd-timeout", type=float, help=f"default {default_of(ReportConfig, 'fd_timeout')}")
    r.add_argument("--quiet", action="store_true")
    r.set_defaults(func=run_report)


def run_report(args: argparse.Namespace) -> int:
    from ..eval.report import print_rows, run_planners, write_report

    # the repository's layout by default (prose and figures in docs/, data in reports/); a folder of one's own
    # gets all of it
    out, data_out = Path(args.out or "docs"), Path(args.data_out or ("reports" if args.out is None else args.out))
    cfg = ReportConfig(problems=Path(args.problems), out=out, data_out=data_out,
                       models=label_pairs(args.model, "--model"), curves=label_pairs(args.curve, "--curve"),
                       **given(args, ReportConfig, ("planner", "domain", "limit", "fd_limit", "fd_timeout"),
                               {"planner": "planners", "domain": "domains"}))
    cfg.planners, cfg.domains = tuple(cfg.planners), tuple(cfg.domains)
    command = "teriyaki " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[1:2] == ["report"] else None
    result = write_report(cfg, run_planners(cfg, progress=not args.quiet), command)
    print_rows(result)
    print(f"wrote {cfg.out / 'results.md'}, {data_out / 'results.json'} and {len(result['figures'])} figures",
          file=sys.stderr)
    return 0


COMMANDS = (add_plan, add_evaluate, add_simulate, add_report)
