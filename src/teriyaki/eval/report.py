"""`teriyaki report`: the paper's Table 2 and Figures 4-6, with every planner we have, in one run.

All planners run on the same test problems (the paper's 1000, `../shared/reference/test/problems`),
one after the other in this process; bfs's plans are the optimum every other row is compared with.
The paper's own rows are quoted from its Table 2 and labelled as quoted. Writes `results.md`,
`results.json` (into `data_out` if set) and three PNGs into the output folder (atomically).
"""

from __future__ import annotations

import csv
import json
import sys
from dataclasses import asdict
from pathlib import Path

from tqdm import tqdm

from ..atomic import atomic_write_json, atomic_write_text
from ..domains import resolve_domain
from ..pddl import Task, TeriyakiError
from ..pddl.syntax import problem_files
from ..plots import box_plot, validity_curves
from .config import CHOICES, ReportConfig
from .evaluate import Outcome, run_one, summarize

# Every row says its setting: which model family, state-fed or open-loop, masked or free, and its fallback;
# the symbolic planners say so (tests/test_report.py checks every label).
LABELS = {"model": "sequence model, state-fed, masked, bfs fallback (default)",
          "model-free": "sequence model, state-fed, free, no fallback (--no-mask --no-fallback)",
          "open-loop": "sequence model, open-loop, masked, bfs fallback",
          "open-loop-free": "sequence model, open-loop, free, no fallback (the paper's setting)",
          "relational": "relational model, state-fed, masked (chooses among applicable actions), value search, "
                        "gbfs fallback",
          "bfs": "bfs (symbolic, optimal)", "gbfs": "gbfs (symbolic, g + 5 h)",
          "ff": "ff (symbolic, lazy greedy with FF and preferred operators)",
          "fd": "Fast Downward lama-first (symbolic)"}
NEURAL = ("model", "model-free", "open-loop", "open-loop-free", "relational")

# The paper's Table 2 on the same 1000 problems (../shared/reference/README.md), quoted, not measured here.
QUOTED = [
    {"solver": "Teriyaki GPT-3 (paper, open-loop, quoted)", "domain": "joint_bar_macro", "valid_pct": 95.5,
     "mean_steps": 10.953, "t_max_s": 54.32, "t_avg_s": 8.99, "t_std_s": 4.77},
    {"solver": "Probe (paper, quoted)", "domain": "joint_bar_macro", "valid_pct": 98.6, "mean_steps": 11.111,
     "t_max_s": 36.71, "t_avg_s": 2.11, "t_std_s": 3.47},
    {"solver": "Teriyaki GPT-3 (paper, open-loop, quoted)", "domain": "joint_bar_no_macro", "valid_pct": 94.0,
     "mean_steps": 19.158, "t_max_s": 54.71, "t_avg_s": 14.61, "t_std_s": 7.16},
    {"solver": "Probe (paper, quoted)", "domain": "joint_bar_no_macro", "valid_pct": 98.6, "mean_steps": 22.137,
     "t_max_s": 43.77, "t_avg_s": 2.79, "t_std_s": 3.30},
]
OPTIMUM = {"joint_bar_macro": 9.153, "joint_bar_no_macro": 14.739}  # exact means, for the quoted rows' gap

COLUMNS = [("solver", "solver"), ("valid %", "valid_pct"), ("goal w/o fallback %", "reached_without_fallback_pct"),
           ("mean steps", "mean_steps"), ("steps / optimal", "optimality_ratio"), ("t_max s", "t_max_s"),
           ("t_avg s", "t_avg_s"), ("t_std s", "t_std_s"), ("first action median s", "first_action_median_s"),
           ("problems", "problems")]



def run_planners(cfg: ReportConfig, progress: bool = True) -> dict[str, dict[str, list[Outcome]]]:
    """domain -> planner -> outcomes, on the first `limit` test problems."""
    files = problem_files(cfg.problems)[:cfg.limit]
    unknown = set(cfg.planners) - set(CHOICES)
    if unknown:
        raise TeriyakiError(f"report: unknown planner(s) {', '.join(sorted(unknown))} (choose from {CHOICES})")
    runs: dict[str, dict[str, list[Outcome]]] = {}
    for name in cfg.domains:
        domain = resolve_domain(name)
        tasks = [Task.from_files(domain, f) for f in files]
        runs[name] = {}
        optimum: dict[str, int] = {}
        for planner in ("bfs", *[p for p in cfg.planners if p != "bfs"]):  # bfs first: the optimum for the rest
            neural, kind, subset, limit = None, planner, tasks, 60.0
            if planner in NEURAL:
                neural = _neural(planner, name, domain, cfg)
                if neural is None:  # no such model for this domain (e.g. no relational NO-MACRO model yet)
                    continue
                kind = "model"
            elif planner == "fd":
                from ..planners.external import fast_downward_driver  # noqa: PLC0415

                if fast_downward_driver() is None:
                    continue
                subset, limit = tasks[:cfg.fd_limit], cfg.fd_timeout
            if neural is not None:  # untimed warm-up: the first forward pass pays PyTorch's one-off set-up
                list(neural.plan(tasks[0]))
            outcomes = []
            for task in tqdm(subset, desc=f"{name} {planner}", disable=not progress, file=sys.stderr):
                o = run_one(task, kind, neural, limit)
                o.optimal = optimum.get(o.problem)
                outcomes.append(o)
            if planner == "bfs":
                optimum = {o.problem: o.steps for o in outcomes if o.valid}
                for o in outcomes:
                    o.optimal = optimum.get(o.problem)
            if planner in cfg.planners:
                runs[name][planner] = outcomes
    return runs


def _neural(planner: str, name: str, domain, cfg: ReportConfig):
    """The loaded model of a neural row, or None if the domain has none of that family."""
    from ..model.families import load_model  # noqa: PLC0415
    from ..model.shipped import load_planner, shipped_relational  # noqa: PLC0415

    if planner == "relational":
        path = shipped_relational(name)
        return None if path is None else load_model(path, domain, "gbfs")
    free, open_loop = planner.endswith("-free"), planner.startswith("open-loop")
    return load_planner(name, domain, None if open_loop else cfg.models.get(name), mask=not free,
                        fallback=None if free else "bfs", open_loop=open_loop)


def write_report(cfg: ReportConfig, runs: dict[str, dict[str, list[Outcome]]], command: str | None = None) -> dict:
    """results.md (with `command`, the command line that made it), results.json and Figures 4-6."""
    out = Path(cfg.out)
    rows = []
    for name, by_planner in runs.items():
        for planner, outcomes in by_planner.items():
            rows.append({**summarize(outcomes, LABELS[planner], name), "planner": planner})
    quoted = [{**q, "optimality_ratio": round(q["mean_steps"] / OPTIMUM[q["domain"]], 4)} for q in QUOTED
              if q["domain"] in runs]
    figures = {"fig4": "fig4_validity_vs_training_size.png", "fig5": "fig5_plan_time.png",
               "fig6": "fig6_first_action_vs_full_plan.png"}
    box_plot(out / figures["fig5"], {f"{_short(name)}\n{p}": [o.seconds for o in oc if o.valid]
                                     for name, bp in runs.items() for p, oc in bp.items()},
             "full-plan time per problem (s)")
    waits = {}
    for name, bp in runs.items():
        for p, oc in bp.items():
            if p in NEURAL:
                waits[f"{_short(name)} {p}\nfirst action"] = [o.first_action_s for o in oc if o.first_action_s]
            waits[f"{_short(name)} {p}\nfull plan"] = [o.seconds for o in oc if o.valid]
    box_plot(out / figures["fig6"], waits, "waiting time before execution can start (s)")
    curves = {label: _read_csv(path) for label, path in cfg.curves.items()}
    if curves:
        validity_curves(out / figures["fig4"], curves)
    else:
        figures.pop("fig4")
    atomic_write_json(Path(cfg.data_out or out) / "results.json", {"rows": rows, "quoted": quoted, "figures": figures,
                                             "outcomes": {n: {p: [asdict(o) for o in oc] for p, oc in bp.items()}
                                                          for n, bp in runs.items()}})
    atomic_write_text(out / "results.md", _markdown(cfg, rows, quoted, figures, curves, command))
    return {"rows": rows, "quoted": quoted, "figures": figures}


def _short(domain: str) -> str:
    return domain.replace("joint_bar_", "").upper().replace("_", "-")


def _read_csv(path: Path) -> list[dict]:
    if not Path(path).exists():
        raise TeriyakiError(f"{path}: no such metrics file (a model folder's metrics.csv)")
    with open(path) as f:
        return list(csv.DictReader(f))


def _fmt(v) -> str:
    return "" if v is None else str(v)


def _markdown(cfg: ReportConfig, rows: list[dict], quoted: list[dict], figures: dict, curves: dict,
              command: str | None) -> str:
    n = max((r["problems"] for r in rows if r["planner"] != "fd"), default=0)
    lines = ["# Results: the paper's Table 2 and Figures 4-6, reproduced", "",
             f"Generated by `teriyaki report` on {n} problems of `{cfg.problems}` (the paper's test set). Every "
             "row marked *quoted* is copied from the paper's Table 2; every other row was measured in this run, one "
             "planner after another on the same machine. `steps / optimal` is total steps over the total of bfs's "
             "optimal plans on the problems that planner solved (quoted rows: their mean steps over the exact "
             "optimum mean of all 1000 problems, 9.153 MACRO / 14.739 NO-MACRO). Times are per problem, wall clock, "
             "one process; a symbolic planner's first action comes with its whole plan.", "",
             *([f"Command: `{command}`", ""] if command else []),
             "Settings, named in every row: **state-fed** (the engine gives the model the current state before "
             "each action, `:goal ... :state ... :plan`) or **open-loop** (the paper's: the model reads the problem "
             "once, fluent `:init` + `:goal`, and writes the whole plan; the paper's GPT-3 row); **masked** (the "
             "decoder may only write actions the engine says are applicable) or **free**; and the fallback that "
             "completes a plan the model leaves short of the goal (`goal w/o fallback %` says how often it was "
             "not needed). The relational model reads the state as a graph and scores the applicable actions, so "
             "it is state-fed and masked by construction. All on this machine's CPU, no GPU.", ""]
    for name in dict.fromkeys(r["domain"] for r in rows):
        lines += [f"## {_short(name)}", "", "| " + " | ".join(c for c, _ in COLUMNS) + " |",
                  "|" + "---|" * len(COLUMNS)]
        for r in [r for r in rows if r["domain"] == name] + [q for q in quoted if q["domain"] == name]:
            lines.append("| " + " | ".join(_fmt(r.get(k)) for _, k in COLUMNS) + " |")
        missing = [p for p in cfg.planners if p in NEURAL and not any(r["domain"] == name and r["planner"] == p
                                                                      for r in rows)]
        if missing:
            lines += ["", f"No {', '.join(missing)} row: no such model for this domain."]
        fd = next((r for r in rows if r["domain"] == name and r["planner"] == "fd"), None)
        if fd is not None:
            lines += ["", f"Fast Downward ran on the first {fd['problems']} problems only (timeout "
                          f"{cfg.fd_timeout:g} s each)."]
        lines.append("")
    lines += ["## Figures", ""]
    if "fig4" in figures:
        lines += [f"![validity vs training-set size]({figures['fig4']})", "",
                  "Figure 4: valid plans on the validation split after each training-set size (solid: free "
                  "generation; dashed: masked decoding without fallback; dotted: a relational model's greedy policy "
                  "alone, no search, no fallback). Curves: "
                  + "; ".join(f"{k} ({len(v)} sizes)" for k, v in curves.items()) + ".", ""]
    lines += [f"![full-plan time]({figures['fig5']})", "", "Figure 5: time to a complete plan, per planner and "
              "domain (log scale).", "", f"![first action vs full plan]({figures['fig6']})", "",
              "Figure 6: how long a robot waits before it can start acting: the streamed model's first action "
              "against complete plans (log scale).", ""]
    return "\n".join(lines)


def print_rows(result: dict) -> None:
    for r in result["rows"]:
        print(json.dumps({k: r[k] for k in ("domain", "solver", "valid_pct", "mean_steps", "optimality_ratio",
                                             "t_avg_s", "first_action_median_s", "problems")}))
