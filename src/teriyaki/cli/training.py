"""Commands that make data and models: `dataset build` and `train` (sequence, relational, Hugging Face).
Defaults live in the config dataclasses (data/config.py, model/*/config.py); help texts read them from there."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..data.config import BuildConfig
from ..model.hf.config import HFTrainConfig
from ..model.relational.config import RelationalTrainConfig
from ..model.sequence.config import TrainConfig
from ..names import SYMBOLIC_PLANNERS, TRAINED_ARCHS
from ..pddl.errors import TeriyakiError
from .options import FAMILY_HELP, add_source_options, default_of, generator_params, given

BUILD_OPTIONS = ("seed", "planner", "workers", "executor", "ray_address", "timeout", "validation", "test",
                 "generator")
BUILD_RENAME = {"validation": "n_validation", "test": "n_test"}


def add_dataset(sub: argparse._SubParsersAction) -> None:
    ds = sub.add_parser("dataset", help="build training data sets").add_subparsers(dest="dataset_cmd", required=True)
    b = ds.add_parser("build", help="generate, solve, validate and split problem->plan pairs (resumable)")
    b.add_argument("--domain", required=True, help=FAMILY_HELP + " with --generator or --problems")
    b.add_argument("--n", type=int, required=True, help="pairs in total (train + validation + test)")
    b.add_argument("--out", required=True)
    b.add_argument("--seed", type=int, help=f"default {default_of(BuildConfig, 'seed')}")
    b.add_argument("--planner", choices=SYMBOLIC_PLANNERS, help="teacher (bfs, fd-opt: optimal; default "
                   f"{default_of(BuildConfig, 'planner')})")
    b.add_argument("--exclude", action="append", default=[], metavar="DIR",
                   help="never include a problem equal to one in DIR (e.g. ../shared/reference/test/problems)")
    b.add_argument("--workers", type=int, help="solver processes (default: all cores)")
    b.add_argument("--executor", choices=["local", "ray"], help="local (default): a process pool; ray: Ray tasks "
                   "(pip install -e '.[ray]')")
    b.add_argument("--ray-address", metavar="HOST:PORT", help="an existing Ray cluster (`ray start --head`); "
                   "default: RAY_ADDRESS, else a private local instance with --workers CPUs")
    b.add_argument("--timeout", type=float, help=f"seconds per problem (default {default_of(BuildConfig, 'timeout')})")
    b.add_argument("--validation", type=int,
                   help=f"validation pairs (default {default_of(BuildConfig, 'n_validation')})")
    b.add_argument("--test", type=int, help=f"test pairs (default {default_of(BuildConfig, 'n_test')})")
    add_source_options(b)
    b.add_argument("--problems", metavar="DIR", help="use these problem files (name order) instead of a generator")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    b.set_defaults(func=run_dataset_build)


def run_dataset_build(args: argparse.Namespace) -> int:
    from ..data.build import build_dataset

    cfg = BuildConfig(domain=args.domain, n=args.n, out=Path(args.out), exclude=[Path(p) for p in args.exclude],
                      params=generator_params(args), problems=Path(args.problems) if args.problems else None,
                      **given(args, BuildConfig, BUILD_OPTIONS, BUILD_RENAME))
    m = build_dataset(cfg, progress=not args.quiet)
    print(f"{args.out}: {m['counts']} pairs; {m['status']}; mean plan length {m['mean_plan_length']['train']:.3f}; "
          f"{m['timings']['build_s_this_run']} s", file=sys.stderr)
    return 0


# Every training option, and the config field it sets where the names differ; `given` refuses one that the
# chosen family's config lacks.
TRAIN_OPTIONS = ("schedule", "init", "epochs", "seed", "batch_size", "lr", "layers", "embd", "heads", "hidden",
                 "iterations", "value_weight", "optimal_labels", "label_time_limit", "eval_n", "mix", "mix_n",
                 "threads", "n", "lora")
TRAIN_RENAME = {"layers": "n_layer", "embd": "n_embd", "heads": "n_head"}


def _both(field: str) -> str:
    return f"default {default_of(TrainConfig, field)} sequence, {default_of(RelationalTrainConfig, field)} relational"


def add_train(sub: argparse._SubParsersAction) -> None:
    t = sub.add_parser("train", help="train a neural planner on growing subsets (snapshots, CSV, plot)")
    t.add_argument("--data", required=True, action="append", help="a folder made by `teriyaki dataset build` "
                   "(repeatable for --arch relational: e.g. 4- and 5-link data sets of one domain)")
    t.add_argument("--out", required=True, help="model folder")
    t.add_argument("--arch", choices=TRAINED_ARCHS, default="sequence",
                   help="sequence: the GPT over PDDL tokens (knows its training objects); relational: message "
                   "passing over atoms, scores applicable actions (any objects, any number)")
    t.add_argument("--open-loop", action="store_true", help="sequence: the paper's setting, one sample per plan "
                   "(the problem -> the whole plan); default: state-fed, one sample per step")
    t.add_argument("--notes", action="store_true", help="with --open-loop: the model also writes the state it "
                   "expects after each action (its own notes, never the engine's)")
    t.add_argument("--quiet", action="store_true")
    g = t.add_argument_group("schedule and optimiser")
    g.add_argument("--schedule", type=_schedule, help="training-set sizes in pairs, comma-separated (" +
                   _both("schedule").replace(", ", ",").replace("[", "").replace("]", "") + ")")
    g.add_argument("--init", type=Path, help="start from this model (transfer, e.g. MACRO -> NO-MACRO)")
    g.add_argument("--epochs", type=float, help="epochs per schedule stage (" + _both("epochs") + ")")
    g.add_argument("--seed", type=int, help=_both("seed"))
    g.add_argument("--batch-size", type=int, help=_both("batch_size"))
    g.add_argument("--lr", type=float, help=_both("lr"))
    g.add_argument("--eval-n", type=int, help="validation problems planned after each stage (" + _both("eval_n") + ")")
    g.add_argument("--threads", type=int, help="torch CPU threads (default: all cores)")
    s = t.add_argument_group("sequence model")
    s.add_argument("--layers", type=int, help=f"transformer layers (default {default_of(TrainConfig, 'n_layer')})")
    s.add_argument("--embd", type=int, help=f"embedding width (default {default_of(TrainConfig, 'n_embd')})")
    s.add_argument("--heads", type=int, help=f"attention heads (default {default_of(TrainConfig, 'n_head')})")
    s.add_argument("--mix", type=Path, metavar="DATA", help="also train on this data set's training pairs (one "
                   "model, both domains)")
    s.add_argument("--mix-n", type=int, help=f"how many --mix pairs (default {default_of(TrainConfig, 'mix_n')})")
    r = t.add_argument_group("relational model")
    r.add_argument("--hidden", type=int, help=f"object embedding width (default "
                   f"{default_of(RelationalTrainConfig, 'hidden')})")
    r.add_argument("--iterations", type=int, help=f"message-passing iterations (default "
                   f"{default_of(RelationalTrainConfig, 'iterations')})")
    r.add_argument("--value-weight", type=float, help=f"weight of the value-head loss (default "
                   f"{default_of(RelationalTrainConfig, 'value_weight')})")
    r.add_argument("--optimal-labels", action="store_true", help="teach every optimal action of a state, from a "
                   "breadth-first search per pair (small state spaces; a pair whose search runs out of time keeps "
                   "its teacher's labels)")
    r.add_argument("--label-time-limit", type=float, metavar="S", help=f"seconds of that search per pair (default "
                   f"{default_of(RelationalTrainConfig, 'label_time_limit')})")
    h = t.add_argument_group("Hugging Face backend")
    h.add_argument("--backend", choices=["native", "hf"], default="native",
                   help="hf: fine-tune a local Hugging Face causal LM (--base-model) on the paper's JSONL")
    h.add_argument("--base-model", metavar="DIR", help="the model folder to fine-tune")
    h.add_argument("--lora", action="store_true", help="LoRA adapters (peft), merged at the end")
    h.add_argument("--n", type=int, help="training pairs (default: all)")
    t.set_defaults(func=run_train)


def _schedule(text: str) -> list[int]:
    try:
        return [int(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected comma-separated pair counts") from None


def run_train(args: argparse.Namespace) -> int:
    if args.backend == "hf":
        return _train_hf(args)
    if args.arch == "relational":
        from ..model.relational.train import train_relational

        cfg = RelationalTrainConfig(data=[Path(d) for d in args.data], out=Path(args.out),
                                    **given(args, RelationalTrainConfig, TRAIN_OPTIONS, TRAIN_RENAME))
        train_relational(cfg, progress=not args.quiet)
        print(f"relational model written to {args.out} (metrics.csv, snapshots/)", file=sys.stderr)
        return 0
    from ..model.sequence.train import train

    if len(args.data) > 1:
        raise TeriyakiError("--data: the sequence model trains on one data set (use --mix for a second)")
    if args.notes and not args.open_loop:
        raise TeriyakiError("--notes is for --open-loop models")
    setting = ("open-loop-notes" if args.notes else "open-loop") if args.open_loop else "state-fed"
    cfg = TrainConfig(data=Path(args.data[0]), out=Path(args.out), setting=setting,
                      **given(args, TrainConfig, TRAIN_OPTIONS, TRAIN_RENAME))
    train(cfg, progress=not args.quiet)
    print(f"model written to {args.out} (metrics.csv, validity.png, snapshots/)", file=sys.stderr)
    return 0


def _train_hf(args: argparse.Namespace) -> int:
    try:
        from ..model.hf.train import fine_tune
    except ImportError as e:
        raise TeriyakiError(f"--backend hf needs the hf extra: pip install -e '.[hf]' ({e.name} missing)") from None
    if not args.base_model:
        raise TeriyakiError("--backend hf needs --base-model DIR (a local causal language model folder)")
    cfg = HFTrainConfig(base_model=Path(args.base_model), data=[Path(d) for d in args.data], out=Path(args.out),
                        **given(args, HFTrainConfig, TRAIN_OPTIONS, TRAIN_RENAME))
    metrics = fine_tune(cfg, progress=not args.quiet)
    print(json.dumps({k: metrics[k] for k in ("pairs", "steps", "epoch_loss", "validation_loss_before",
                                                "validation_loss_after", "seconds")}))
    print(f"model written to {args.out}", file=sys.stderr)
    return 0


COMMANDS = (add_dataset, add_train)
