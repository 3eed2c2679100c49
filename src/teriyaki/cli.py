"""The `teriyaki` command line. Bad input: one line `teriyaki: error: FILE:LINE: what`, exit code 2."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from .pddl.errors import TeriyakiError

EXIT_BAD_INPUT = 2
INFERENCE_COMMANDS = ("plan", "evaluate", "simulate", "report", "plan-task", "serve")


def _inference_threads() -> None:
    """Decoding a 0.35M-parameter model is fastest on one thread, and several processes each using every
    core slow one another ~50x (measured on 2 cores). Set before torch is imported; a user's
    OMP_NUM_THREADS wins."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def _cmd_validate(args: argparse.Namespace) -> int:
    from .domains import resolve_domain
    from .pddl import Task
    from .pddl.plan import read_plan
    from .pddl.validate import validate

    task = Task.from_files(resolve_domain(args.domain), args.problem)
    result = validate(task, read_plan(args.plan))
    if args.json:
        print(json.dumps({"plan": str(args.plan), **result.to_dict()}))
    elif result.valid:
        print(f"Plan valid ({result.steps} steps)")
    else:
        print(f"Plan invalid: {result.failure}")
    return 0 if result.valid else 1


def _generator_params(args: argparse.Namespace) -> dict:
    from .domains.family import parse_params

    params = parse_params(args.param)
    for name in ("links", "step"):  # shorthands for the joint_bar family's parameters
        if getattr(args, name, None) is not None:
            params[name] = getattr(args, name)
    return params


def _train_hf(args: argparse.Namespace) -> int:
    try:
        from .model.hf.train import HFTrainConfig, fine_tune
    except ImportError as e:
        raise TeriyakiError(f"--backend hf needs the hf extra: pip install -e '.[hf]' ({e.name} missing)") from None
    if not args.base_model:
        raise TeriyakiError("--backend hf needs --base-model DIR (a local causal language model folder)")
    cfg = HFTrainConfig(base_model=Path(args.base_model), data=[Path(d) for d in args.data], out=Path(args.out),
                        n=args.n, epochs=3.0 if args.epochs is None else args.epochs, lr=args.lr or 5e-5,
                        batch_size=args.batch_size or 8, lora=args.lora, seed=args.seed, threads=args.threads)
    metrics = fine_tune(cfg, progress=not args.quiet)
    print(json.dumps({k: metrics[k] for k in ("pairs", "steps", "epoch_loss", "validation_loss_before",
                                                "validation_loss_after", "seconds")}))
    print(f"model written to {args.out}", file=sys.stderr)
    return 0


def _cmd_generate(args: argparse.Namespace) -> int:
    from .atomic import atomic_write_text
    from .domains.family import problem_source

    text, generate = problem_source(args.domain, args.generator, _generator_params(args))
    problems = generate(args.n, args.seed)
    out = Path(args.out)
    atomic_write_text(out / "domain.pddl", text)
    width = max(5, len(str(args.n)))
    for i, p in enumerate(problems, start=1):
        atomic_write_text(out / "problems" / f"problem_{i:0{width}d}.pddl", p)
    print(f"wrote {out / 'domain.pddl'} and {len(problems)} problems in {out / 'problems'}", file=sys.stderr)
    return 0


def _cmd_solve(args: argparse.Namespace) -> int:
    from .domains import resolve_domain
    from .pddl import Task
    from .pddl.plan import format_plan, write_plan
    from .planners import PLANNERS, NoPlan, PlannerTimeout

    task = Task.from_files(resolve_domain(args.domain), args.problem)
    time_left = _time_left(args)  # --timeout covers the whole command: parsing and grounding included
    try:
        if args.planner == "external":
            from .planners.external import run_command

            if not args.planner_cmd:
                raise TeriyakiError("--planner external needs --planner-cmd 'TEMPLATE with {domain} {problem} "
                                    "[{plan}]'")
            result = run_command(task, args.planner_cmd, time_left)
        else:
            result = PLANNERS[args.planner](task, time_limit=time_left)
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
    print(f"{args.planner}: {len(result.plan)} steps, {result.seconds:.3f} s, {result.expanded} expanded{kernel}",
          file=sys.stderr)
    return 0


def _time_left(args: argparse.Namespace) -> float | None:
    """Seconds until the watchdog's deadline, less a reserve for writing the result; None without a limit."""
    import time

    if args.deadline == float("inf"):
        return None
    left = args.deadline - time.monotonic()
    return max(0.05, left - min(1.0, 0.02 * left))


def _solve_on_limit(args: argparse.Namespace, seconds: float) -> int:
    print(f"teriyaki: no plan: time limit of {args.timeout:g} s reached (stopped at {seconds:.2f} s)",
          file=sys.stderr)
    return 1


def _cmd_dataset_build(args: argparse.Namespace) -> int:
    from .data.build import BuildConfig, build_dataset

    cfg = BuildConfig(domain=args.domain, n=args.n, out=Path(args.out), seed=args.seed, planner=args.planner,
                      exclude=[Path(p) for p in args.exclude], workers=args.workers, executor=args.executor,
                      ray_address=args.ray_address, timeout=args.timeout, n_validation=args.validation,
                      n_test=args.test, generator=args.generator, params=_generator_params(args),
                      problems=Path(args.problems) if args.problems else None)
    m = build_dataset(cfg, progress=not args.quiet)
    print(f"{args.out}: {m['counts']} pairs; {m['status']}; mean plan length {m['mean_plan_length']['train']:.3f}; "
          f"{m['timings']['build_s_this_run']} s", file=sys.stderr)
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    if args.backend == "hf":
        return _train_hf(args)
    try:
        schedule = [int(x) for x in args.schedule.split(",")]
    except ValueError:
        raise TeriyakiError(f"--schedule {args.schedule!r}: expected comma-separated pair counts") from None
    if args.arch == "relational":
        from .model.relational.train import RelationalTrainConfig, train_relational

        rcfg = RelationalTrainConfig(data=[Path(d) for d in args.data], out=Path(args.out), schedule=schedule,
                                     init=Path(args.init) if args.init else None,
                                     epochs=10.0 if args.epochs is None else args.epochs, seed=args.seed,
                                     batch_size=args.batch_size or 32, lr=args.lr or 1e-3, hidden=args.hidden,
                                     iterations=args.iterations, value_weight=args.value_weight,
                                     eval_n=args.eval_n, threads=args.threads)
        train_relational(rcfg, progress=not args.quiet)
        print(f"relational model written to {args.out} (metrics.csv, snapshots/)", file=sys.stderr)
        return 0
    from .model.sequence.train import TrainConfig, train

    if len(args.data) > 1:
        raise TeriyakiError("--data: the sequence model trains on one data set (use --mix for a second)")
    cfg = TrainConfig(data=Path(args.data[0]), out=Path(args.out), schedule=schedule,
                      init=Path(args.init) if args.init else None, epochs=5.0 if args.epochs is None else args.epochs,
                      seed=args.seed, batch_size=args.batch_size or 128, lr=args.lr or 3e-3, n_layer=args.layers,
                      n_embd=args.embd, n_head=args.heads, eval_n=args.eval_n, mix=Path(args.mix) if args.mix else None,
                      mix_n=args.mix_n, threads=args.threads, setting="open-loop" if args.open_loop else "state-fed")
    train(cfg, progress=not args.quiet)
    print(f"model written to {args.out} (metrics.csv, validity.png, snapshots/)", file=sys.stderr)
    return 0


def _cmd_plan(args: argparse.Namespace) -> int:
    from .domains import resolve_domain
    from .model.shipped import load_planner
    from .pddl import Task
    from .pddl.plan import ipc_line

    domain = resolve_domain(args.domain)
    task = Task.from_files(domain, args.problem)
    if args.backend == "openai":
        planner = _openai_planner(args, domain)
    elif args.backend == "hf":
        planner = _hf_planner(args, domain)
    else:
        kw = {"search": False} if args.no_search else {}
        planner = load_planner(args.domain, domain, args.model, mask=not args.no_mask,
                               fallback=None if args.no_fallback else args.fallback, max_steps=args.max_steps,
                               open_loop=args.open_loop, **kw)
    stream = planner.plan(task)
    for i, action in enumerate(stream):
        print(ipc_line(i, action), flush=True)
    s = stream.summary
    if args.json:
        print(json.dumps(s.to_dict()))
    if not s.reached_goal:
        print(f"teriyaki: plan does not reach the goal ({s.stop_reason}{': ' + s.error if s.error else ''})",
              file=sys.stderr)
    return 0 if s.reached_goal else 1


def _cmd_serve(args: argparse.Namespace) -> int:
    try:
        import uvicorn  # noqa: PLC0415 (optional: the serve extra)

        from .serve.app import create_app  # noqa: PLC0415
        from .serve.registry import Limits, Registry  # noqa: PLC0415
    except ImportError as e:
        raise TeriyakiError(f"serve needs the serve extra: pip install -e '.[serve]' ({e.name} missing)") from None
    models = {}
    for item in args.model:
        name, sep, path = item.partition("=")
        if not sep or not Path(path, "model.safetensors").exists():
            raise TeriyakiError(f"--model {item}: expected NAME=DIR with DIR/model.safetensors")
        models[name] = Path(path)
    registry = Registry(models=models, limits=Limits(request_bytes=args.max_request_bytes, objects=args.max_objects,
                                                     plan_steps=args.max_steps, seconds=args.time_limit))
    if not args.no_preload:
        registry.preload()
    key = args.api_key or os.environ.get("TERIYAKI_API_KEY") or None
    if args.host not in ("127.0.0.1", "localhost", "::1") and key is None:
        print(f"teriyaki serve: warning: listening on {args.host} without an API key", file=sys.stderr)
    print(f"teriyaki serve: http://{args.host}:{args.port} ({len(registry.listed())} models"
          f"{', API key required' if key else ''})", file=sys.stderr, flush=True)
    uvicorn.run(create_app(registry, key), host=args.host, port=args.port, log_level=args.log_level,
                timeout_graceful_shutdown=5)
    return 0


def _hf_planner(args: argparse.Namespace, domain):
    from .domains import is_joint_bar

    try:
        from .model.hf.planner import HFPlanner
    except ImportError as e:
        raise TeriyakiError(f"--backend hf needs the hf extra: pip install -e '.[hf]' ({e.name} missing)") from None
    if not args.model:
        raise TeriyakiError("--backend hf needs --model DIR (a model folder made by `train --backend hf`)")
    fallback = None if args.no_fallback else args.fallback
    if fallback == "auto":
        fallback = "bfs" if is_joint_bar(domain) else "ff"
    return HFPlanner.load(args.model, mask=not args.no_mask, fallback=fallback, max_tokens=args.max_tokens,
                          temperature=args.temperature, presence_penalty=args.presence_penalty,
                          frequency_penalty=args.frequency_penalty, stop=args.stop)


def _openai_planner(args: argparse.Namespace, domain):
    from .domains import is_joint_bar
    from .remote.openai_planner import OpenAIPlanner

    if not args.base_url or not args.model:
        raise TeriyakiError("--backend openai needs --base-url URL and --model NAME")
    fallback = None if args.no_fallback else args.fallback
    if fallback == "auto":  # optimal where it is cheap (the paper's domains), fast elsewhere
        fallback = "bfs" if is_joint_bar(domain) else "ff"
    return OpenAIPlanner(args.base_url, args.model, args.api_key or os.environ.get("OPENAI_API_KEY"), fallback)


def _cmd_learn(args: argparse.Namespace) -> int:
    from .ipc.learn import LearnConfig, learn

    cfg = LearnConfig(dk=Path(args.dk), domain=Path(args.domain), tasks=[Path(t) for t in args.tasks],
                      teacher_time=args.teacher_time, time_budget=args.time_budget, epochs=args.epochs,
                      hidden=args.hidden, iterations=args.iterations, workers=args.workers, seed=args.seed,
                      threads=args.threads)
    summary = learn(cfg, progress=not args.quiet)
    print(json.dumps(summary))
    print(f"domain knowledge written to {args.dk}{' (stopped by a signal)' if summary['stopped'] else ''}",
          file=sys.stderr)
    return 0


def _cmd_plan_task(args: argparse.Namespace) -> int:
    from .ipc.plan_task import plan_task

    time_left = _time_left(args)
    r = plan_task(args.dk, args.domain, args.task, args.plan,
                  time_limit=args.time_limit if time_left is None else time_left,
                  fallback=None if args.no_fallback else "ff", improve_time=args.improve_time,
                  improve_share_of=args.time_limit)
    print(json.dumps({**r.__dict__, "plan_file": str(r.plan_file) if r.plan_file else None}))
    if not r.solved:
        print(f"teriyaki: no plan written: {r.stop_reason}{': ' + r.error if r.error else ''}", file=sys.stderr)
    return 0 if r.solved else 1


def _plan_files(prefix: str) -> dict[Path, int]:
    """The PLAN.N files beside `prefix`, with their mtime_ns (so that only files this run wrote count)."""
    return {f: f.stat().st_mtime_ns for f in Path(prefix).parent.glob(Path(prefix).name + ".*")
            if f.suffix[1:].isdigit()}


def _plan_task_on_limit(args: argparse.Namespace, seconds: float) -> int:
    """The watchdog stopped plan-task at its limit: report the plans it had written (each one validated and
    written atomically before the kill), exit 0 if there is one."""
    from .pddl.plan import read_plan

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


def _plan_task_limit(args: argparse.Namespace) -> float:
    """The limit, noting first which PLAN.N files exist already (the on-limit report ignores them)."""
    args.plans_before = _plan_files(args.plan)
    return args.time_limit


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from .eval.evaluate import evaluate, markdown_table

    if (args.problems is None) == (args.data is None):
        raise TeriyakiError("evaluate: give either --problems DIR or --data DIR [--split test]")
    summary = evaluate(args.domain, args.problems, args.planner, args.model, args.out, args.limit,
                       mask=not args.no_mask, fallback=not args.no_fallback, optimal=not args.no_optimal,
                       progress=not args.quiet, data=args.data, split=args.split, fallback_planner=args.fallback,
                       time_limit=args.timeout, open_loop=args.open_loop)
    print(json.dumps(summary))
    print(markdown_table([summary]), file=sys.stderr)
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .domains import resolve_domain
    from .execution.experiment import simulate, summarize, write_report
    from .execution.simulated import Durations

    runs, summaries = {}, []
    for planner_name in args.planner:
        mode = args.mode or ("spem" if planner_name == "model" else "sense-plan-act")
        planner = planner_name
        if planner_name == "model":
            from .model.shipped import load_planner

            planner = load_planner(args.domain, resolve_domain(args.domain), args.model, fallback=args.fallback,
                                   open_loop=args.open_loop)
        label = f"{planner_name} ({mode}{', cold' if args.cold_cache and planner_name != 'model' else ''})"
        episodes = simulate(args.domain, args.episodes, planner, mode, args.disturbance_rate, args.goal_change_rate,
                            args.seed, Durations(default=args.action_seconds), progress=not args.quiet,
                            cold=args.cold_cache, generator=args.generator, params=_generator_params(args))
        runs[label] = episodes
        summaries.append(summarize(episodes, label))
    for s in summaries:
        print(json.dumps(s))
    if args.json:
        write_report(args.json, summaries, runs)
        print(f"wrote {args.json} and {Path(args.json).with_suffix('.png')}", file=sys.stderr)
    return 0 if all(s["inapplicable_dispatched"] == 0 for s in summaries) else 1


def _cmd_report(args: argparse.Namespace) -> int:
    from .eval.report import ReportConfig, print_rows, run_planners, write_report

    def pairs(items: list[str], what: str) -> dict[str, Path]:
        out = {}
        for item in items:
            key, sep, value = item.partition("=")
            if not sep or not key or not value:
                raise TeriyakiError(f"{what} {item!r}: expected LABEL=PATH")
            out[key] = Path(value)
        return out

    cfg = ReportConfig(problems=Path(args.problems), out=Path(args.out), planners=tuple(args.planner),
                       domains=tuple(args.domain), limit=args.limit, fd_limit=args.fd_limit,
                       fd_timeout=args.fd_timeout, models=pairs(args.model, "--model"),
                       curves=pairs(args.curve, "--curve"))
    result = write_report(cfg, run_planners(cfg, progress=not args.quiet))
    print_rows(result)
    print(f"wrote {cfg.out / 'results.md'}, results.json and {len(result['figures'])} figures", file=sys.stderr)
    return 0


def _add_source_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--generator", metavar="FILE.py:FUNCTION", help="problem generator plug-in, "
                        "generate(n, seed, **params) -> list of PDDL texts (default: the built-in family's)")
    parser.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                        help="generator parameter, e.g. links=6 or max_blocks=8 (repeatable)")
    parser.add_argument("--links", type=int, help="joint_bar: links in the chain (default 4)")
    parser.add_argument("--step", type=int, help="joint_bar: angle step in degrees (default 15)")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="teriyaki", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)

    v = sub.add_parser("validate", help="validate a plan; exit 0 valid, 1 invalid, 2 bad input")
    v.add_argument("domain", help="domain file or built-in name (joint_bar_macro, joint_bar_no_macro)")
    v.add_argument("problem")
    v.add_argument("plan")
    v.add_argument("--json", action="store_true", help="print the verdict as one JSON object")
    v.set_defaults(func=_cmd_validate)

    s = sub.add_parser("solve", help="solve a problem with a symbolic planner; the IPC plan goes to stdout")
    s.add_argument("domain", help="domain file or built-in name")
    s.add_argument("problem")
    s.add_argument("--planner", choices=["bfs", "gbfs", "ff", "fd", "fd-opt", "external"], default="bfs",
                   help="bfs: optimal; gbfs: fast satisficing (goal count); ff: lazy greedy search with the FF "
                   "heuristic and preferred operators; fd: Fast Downward; external: --planner-cmd")
    s.add_argument("--planner-cmd", help="external planner command template, e.g. 'probe -d {domain} -i {problem} "
                   "-o {plan}' (without {plan} the plan is read from its stdout)")
    s.add_argument("--timeout", type=float, default=None, help="seconds for the whole command (parsing and "
                   "grounding included), kept by a watchdog process")
    s.add_argument("-o", "--output", help="also write the plan to this file")
    s.set_defaults(func=_cmd_solve, wall_limit=lambda a: a.timeout, on_limit=_solve_on_limit)

    ds = sub.add_parser("dataset", help="build training data sets").add_subparsers(dest="dataset_cmd", required=True)
    b = ds.add_parser("build", help="generate, solve, validate and split problem->plan pairs (resumable)")
    b.add_argument("--domain", required=True, help="built-in family (joint_bar_macro, joint_bar_no_macro, "
                   "blocksworld) or a domain file with --generator or --problems")
    b.add_argument("--n", type=int, required=True, help="pairs in total (train + validation + test)")
    b.add_argument("--seed", type=int, default=1)
    b.add_argument("--planner", choices=["bfs", "gbfs", "ff", "fd", "fd-opt"], default="bfs",
                   help="teacher (bfs, fd-opt: optimal)")
    b.add_argument("--out", required=True)
    b.add_argument("--exclude", action="append", default=[], metavar="DIR",
                   help="never include a problem equal to one in DIR (e.g. ../shared/reference/test/problems)")
    b.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    b.add_argument("--executor", choices=["local", "ray"], default="local",
                   help="local: a process pool; ray: Ray tasks (pip install -e '.[ray]')")
    b.add_argument("--ray-address", metavar="HOST:PORT", help="an existing Ray cluster (`ray start --head`); "
                   "default: RAY_ADDRESS, else a private local instance with --workers CPUs")
    b.add_argument("--timeout", type=float, default=60.0, help="seconds per problem")
    b.add_argument("--validation", type=int, default=500, help="validation pairs (default 500)")
    b.add_argument("--test", type=int, default=500, help="test pairs (default 500)")
    _add_source_arguments(b)
    b.add_argument("--problems", metavar="DIR", help="use these problem files (name order) instead of a generator")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    b.set_defaults(func=_cmd_dataset_build)

    t = sub.add_parser("train", help="train a neural planner on growing subsets (snapshots, CSV, plot)")
    t.add_argument("--data", required=True, action="append", help="a folder made by `teriyaki dataset build` "
                   "(repeatable for --arch relational: e.g. 4- and 5-link data sets of one domain)")
    t.add_argument("--out", required=True, help="model folder")
    t.add_argument("--arch", choices=["sequence", "relational"], default="sequence",
                   help="sequence: the GPT over PDDL tokens (knows its training objects); relational: message "
                   "passing over atoms, scores applicable actions (any objects, any number)")
    t.add_argument("--schedule", default="500,1000,2000,4000,8000", help="training-set sizes, in pairs")
    t.add_argument("--init", help="start from this model (transfer, e.g. MACRO -> NO-MACRO)")
    t.add_argument("--epochs", type=float, help="epochs per schedule stage (default 5 sequence, 10 relational)")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--batch-size", type=int, help="default 128 sequence, 32 relational")
    t.add_argument("--lr", type=float, help="default 3e-3 sequence, 1e-3 relational")
    t.add_argument("--layers", type=int, default=3, help="sequence: transformer layers")
    t.add_argument("--embd", type=int, default=96, help="sequence: embedding width")
    t.add_argument("--heads", type=int, default=4, help="sequence: attention heads")
    t.add_argument("--hidden", type=int, default=64, help="relational: object embedding width")
    t.add_argument("--iterations", type=int, default=6, help="relational: message-passing iterations")
    t.add_argument("--value-weight", type=float, default=0.1, help="relational: weight of the value-head loss")
    t.add_argument("--eval-n", type=int, default=200, help="validation problems planned after each stage")
    t.add_argument("--mix", metavar="DATA", help="sequence: also train on this data set's training pairs (one model, "
                   "both domains)")
    t.add_argument("--mix-n", type=int, default=2000, help="how many --mix pairs (default 2000)")
    t.add_argument("--threads", type=int, help="torch CPU threads (default: all cores)")
    t.add_argument("--open-loop", action="store_true", help="sequence: the paper's setting, one sample per plan "
                   "(the problem -> the whole plan); default: state-fed, one sample per step")
    t.add_argument("--backend", choices=["native", "hf"], default="native",
                   help="hf: fine-tune a local Hugging Face causal LM (--base-model) on the paper's JSONL")
    t.add_argument("--base-model", metavar="DIR", help="with --backend hf: the model folder to fine-tune")
    t.add_argument("--lora", action="store_true", help="with --backend hf: LoRA adapters (peft), merged at the end")
    t.add_argument("--n", type=int, help="with --backend hf: training pairs (default: all)")
    t.add_argument("--quiet", action="store_true")
    t.set_defaults(func=_cmd_train)

    pl = sub.add_parser("plan", help="plan with the neural planner, streaming each action as it is decoded")
    pl.add_argument("domain", help="domain file or built-in name (built-ins have a shipped model)")
    pl.add_argument("problem")
    pl.add_argument("--model", help="model folder (default: the shipped model of a built-in domain); with "
                    "--backend openai the server's model name")
    pl.add_argument("--open-loop", action="store_true", help="the shipped open-loop model: the paper's setting "
                    "(reads the problem once, writes the whole plan; default: the state-fed model)")
    pl.add_argument("--backend", choices=["local", "openai", "hf"], default="local",
                    help="openai: stream from an OpenAI-compatible completions server (ours, vLLM, a hosted model) "
                    "in the paper's prompt format; each action is checked as it arrives; hf: a local Hugging Face "
                    "model (--model DIR), open-loop, masked unless --no-mask")
    pl.add_argument("--temperature", type=float, default=0.0, help="with --backend hf (the paper: 0)")
    pl.add_argument("--max-tokens", type=int, default=1024, help="with --backend hf")
    pl.add_argument("--presence-penalty", type=float, default=0.0, help="with --backend hf (the paper: 0)")
    pl.add_argument("--frequency-penalty", type=float, default=0.0, help="with --backend hf (the paper: 0)")
    pl.add_argument("--stop", default="END", help="with --backend hf: stop sequence (the paper: END)")
    pl.add_argument("--base-url", help="with --backend openai: e.g. http://127.0.0.1:8000/v1")
    pl.add_argument("--api-key", help="with --backend openai (default: OPENAI_API_KEY)")
    pl.add_argument("--no-mask", action="store_true",
                    help="free generation: no action mask (still state-fed, not the paper's open-loop setting)")
    pl.add_argument("--no-fallback", action="store_true", help="no symbolic completion if the model fails")
    pl.add_argument("--fallback", choices=["auto", "bfs", "gbfs", "ff"], default="auto",
                    help="symbolic completion planner (auto: bfs for sequence models, gbfs for relational ones)")
    pl.add_argument("--max-steps", type=int, help="model steps before giving up (default 64 for sequence models, "
                    "5 x objects + 20 for relational ones)")
    pl.add_argument("--no-search", action="store_true", help="relational: no value-guided search when the greedy "
                    "policy stalls (straight to the fallback)")
    pl.add_argument("--json", action="store_true", help="a summary object after the plan")
    pl.set_defaults(func=_cmd_plan)

    e = sub.add_parser("evaluate", help="validity, steps, optimality gap and timings on a folder of problems")
    e.add_argument("--domain", required=True)
    e.add_argument("--open-loop", action="store_true", help="the shipped open-loop model (the paper's setting)")
    e.add_argument("--problems", help="a folder of problem files")
    e.add_argument("--data", help="a data set folder: evaluate one split, teacher plans as the reference")
    e.add_argument("--split", default="test", help="with --data (default: test)")
    e.add_argument("--fallback", choices=["auto", "bfs", "gbfs", "ff"], default="auto",
                   help="the model's symbolic fallback (auto: bfs for sequence models, gbfs for relational ones)")
    e.add_argument("--timeout", type=float, default=60.0, help="seconds per problem for symbolic planners")
    e.add_argument("--planner", choices=["model", "bfs", "gbfs", "ff", "fd", "fd-opt"], default="model")
    e.add_argument("--model")
    e.add_argument("--out", help="write summary.json, outcomes.jsonl and table.md here")
    e.add_argument("--limit", type=int)
    e.add_argument("--no-mask", action="store_true")
    e.add_argument("--no-fallback", action="store_true")
    e.add_argument("--no-optimal", action="store_true", help="skip the optimal (bfs) reference lengths")
    e.add_argument("--quiet", action="store_true")
    e.set_defaults(func=_cmd_evaluate)

    sm = sub.add_parser("simulate", help="SPEM vs sense-plan-act on a simulated, disturbed world (articulated "
                        "object for joint_bar)")
    sm.add_argument("--domain", required=True, help="built-in family or a domain file with --generator")
    sm.add_argument("--open-loop", action="store_true", help="the shipped open-loop model (the paper's setting)")
    _add_source_arguments(sm)
    sm.add_argument("--episodes", type=int, default=100)
    sm.add_argument("--planner", nargs="+", choices=["model", "bfs", "gbfs", "ff", "fd", "fd-opt"], default=["model"],
                    help="one or more planners, each run on the same episodes")
    sm.add_argument("--mode", choices=["spem", "sense-plan-act", "naive"],
                    help="default: spem for the model, sense-plan-act for symbolic planners")
    sm.add_argument("--model", help="model folder (default: the shipped model)")
    sm.add_argument("--fallback", choices=["auto", "bfs", "gbfs", "ff"], default="auto",
                    help="the model's symbolic fallback (auto: bfs for sequence models, gbfs for relational ones)")
    sm.add_argument("--disturbance-rate", type=float, default=0.0, help="human disturbances per second")
    sm.add_argument("--goal-change-rate", type=float, default=0.0, help="goal changes per second")
    sm.add_argument("--action-seconds", type=float, default=2.0, help="simulated duration of each action")
    sm.add_argument("--seed", type=int, default=0)
    sm.add_argument("--cold-cache", action="store_true", help="symbolic planners start every (re)plan from scratch "
                    "(no successor cache shared across plans and episodes), like an external planner process")
    sm.add_argument("--json", help="write summaries + episodes here, and the box plot beside it (.png)")
    sm.add_argument("--quiet", action="store_true")
    sm.set_defaults(func=_cmd_simulate)

    r = sub.add_parser("report", help="the paper's Table 2 and Figures 4-6 for every planner, in one run")
    r.add_argument("--problems", default="../shared/reference/test/problems", help="test problems (default: the "
                   "paper's 1000 in ../shared/reference/test/problems)")
    r.add_argument("--out", default="docs", help="folder for results.md, results.json and the figures")
    r.add_argument("--domain", nargs="+", default=["joint_bar_macro", "joint_bar_no_macro"])
    r.add_argument("--planner", nargs="+", default=["model", "model-free", "bfs", "gbfs", "fd"],
                   choices=["model", "model-free", "open-loop", "open-loop-free", "bfs", "gbfs", "fd"],
                   help="open-loop, open-loop-free: the shipped open-loop models (the paper's setting)")
    r.add_argument("--model", action="append", default=[], metavar="DOMAIN=DIR",
                   help="model for a domain (default: the shipped one)")
    r.add_argument("--curve", action="append", default=[], metavar="LABEL=METRICS.CSV",
                   help="a training run's metrics.csv for Figure 4 (repeatable)")
    r.add_argument("--limit", type=int, help="only the first N problems")
    r.add_argument("--fd-limit", type=int, default=5, help="Fast Downward on the first N problems only (default 5)")
    r.add_argument("--fd-timeout", type=float, default=30.0)
    r.add_argument("--quiet", action="store_true")
    r.set_defaults(func=_cmd_report)

    lr = sub.add_parser("learn", help="IPC learning track: learn domain knowledge DK from training tasks")
    lr.add_argument("dk", help="domain knowledge file to write (one safetensors file, written atomically)")
    lr.add_argument("domain")
    lr.add_argument("tasks", nargs="+", metavar="TASK")
    lr.add_argument("--teacher-time", type=float, default=20.0, help="seconds per task for each teacher planner "
                    "(ff, and Fast Downward lama-first when installed)")
    lr.add_argument("--time-budget", type=float, default=3600.0, help="seconds for the whole run")
    lr.add_argument("--epochs", type=int, default=40)
    lr.add_argument("--hidden", type=int, default=64)
    lr.add_argument("--iterations", type=int, default=6)
    lr.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="teacher processes")
    lr.add_argument("--seed", type=int, default=0)
    lr.add_argument("--threads", type=int, help="torch threads (default 1)")
    lr.add_argument("--quiet", action="store_true")
    lr.set_defaults(func=_cmd_learn)

    pt = sub.add_parser("plan-task", help="IPC learning track: plan TASK with DK, write PLAN.1 if it is valid")
    pt.add_argument("dk")
    pt.add_argument("domain")
    pt.add_argument("task")
    pt.add_argument("plan", help="plan file prefix: the plan goes to PLAN.1")
    pt.add_argument("--time-limit", type=float, default=1800.0,
                    help="seconds (default 1800, the competition's), process start-up included; a watchdog "
                    "ends the process just before it, with the best valid plan found so far written")
    pt.add_argument("--no-fallback", action="store_true", help="the learned policy and its search only")
    pt.add_argument("--improve-time", type=float, default=0.1, help="share of the time limit for a second plan "
                    "by ff from the initial state, written to PLAN.2 if shorter (default 0.1; 0: none)")
    pt.set_defaults(func=_cmd_plan_task, wall_limit=_plan_task_limit, on_limit=_plan_task_on_limit)

    sv = sub.add_parser("serve", help="an HTTP planning server: streaming /v1/plan, OpenAI-style /v1/completions")
    sv.add_argument("--host", default="127.0.0.1", help="interface (default 127.0.0.1: this machine only)")
    sv.add_argument("--port", type=int, default=8000)
    sv.add_argument("--api-key", help="require this key (Authorization: Bearer KEY or X-API-Key); "
                    "default: TERIYAKI_API_KEY, else none")
    sv.add_argument("--model", action="append", default=[], metavar="NAME=DIR",
                    help="serve a trained model under NAME (repeatable); the shipped models are always served")
    sv.add_argument("--max-request-bytes", type=int, default=2_000_000)
    sv.add_argument("--max-objects", type=int, default=2_000, help="objects per problem")
    sv.add_argument("--max-steps", type=int, default=1_000, help="the largest max_steps a request may ask for")
    sv.add_argument("--time-limit", type=float, default=60.0, help="seconds per request")
    sv.add_argument("--no-preload", action="store_true", help="load models at their first request")
    sv.add_argument("--log-level", default="warning", choices=["critical", "error", "warning", "info", "debug"])
    sv.set_defaults(func=_cmd_serve)

    g = sub.add_parser("generate", help="write random problems of a domain family (built-in or a plug-in)")
    g.add_argument("--domain", required=True, help="built-in family (joint_bar_macro, joint_bar_no_macro, "
                   "blocksworld) or a domain file with --generator")
    g.add_argument("--n", type=int, required=True, help="number of distinct problems")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--out", required=True, help="output folder (gets domain.pddl and problems/)")
    _add_source_arguments(g)
    g.set_defaults(func=_cmd_generate)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command in INFERENCE_COMMANDS:
        _inference_threads()
    limit = getattr(args, "wall_limit", lambda a: None)(args)
    if limit is None:
        return _dispatch(args, float("inf"))
    # A limit is kept by a watchdog process, whatever phase the work is in (parse, ground, search, ...).
    from .watchdog import run_within

    outcome = run_within(limit, lambda deadline: _dispatch(args, deadline))
    return outcome.code if outcome.code is not None else args.on_limit(args, outcome.seconds)


def _dispatch(args: argparse.Namespace, deadline: float) -> int:
    """Runs the command; `deadline` (time.monotonic) is when the watchdog kills it, inf without a limit."""
    args.deadline = deadline
    try:
        return args.func(args)
    except TeriyakiError as e:
        print(f"teriyaki: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MemoryError:
        print("teriyaki: error: out of memory (the task is too large for the memory limit)", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RuntimeError as e:  # torch reports a failed CPU allocation as a RuntimeError
        if "alloc" not in str(e):
            raise
        print("teriyaki: error: out of memory (the task is too large for the memory limit)", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("teriyaki: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
