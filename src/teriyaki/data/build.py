"""`teriyaki dataset build`: generate -> solve (in parallel) -> validate -> split -> JSONL + manifest.

Resumable and safe. Every file is written atomically. Each solved problem's plan is written before
its record is appended (and fsynced) to `results.jsonl`, the journal; a rerun reads the journal and
only solves what is missing, so a build killed at any moment loses nothing and duplicates nothing.
Problem generation is deterministic for a seed, and the candidate list for a larger count extends
the one for a smaller count, so a rerun regenerates exactly the same problems.
"""

from __future__ import annotations

import hashlib
import json
import os
import statistics
import sys
import time
from pathlib import Path

from tqdm import tqdm

from ..atomic import atomic_write_json, atomic_write_text
from ..domains.family import problem_source
from ..pddl import PDDLError, Task, TeriyakiError, load_domain_text, load_problem
from ..pddl.plan import read_plan
from ..pddl.syntax import problem_files, read_text
from .config import BuildConfig
from .worker import formats, init_worker, problem_key, solve_one

SPLITS = ("train", "validation", "test")



def _journal(path: Path) -> dict[str, dict]:
    done: dict[str, dict] = {}
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut by a kill: that problem is simply solved again
            done[rec["id"]] = rec
    return done


def _folder_source(folder: Path):
    """A folder of problem files as a generator: the first `n` files in name order (`seed` is unused)."""
    files = problem_files(folder)

    def generate(n: int, seed: int) -> list[str]:
        return [f.read_text() for f in files[:n]]

    return generate


def _excluded_keys(dirs: list[Path], domain) -> set[str]:
    keys = set()
    for d in dirs:
        files = sorted(Path(d).glob("*.pddl")) if Path(d).is_dir() else [Path(d)]
        if not files:
            raise TeriyakiError(f"{d}: no .pddl problems to exclude")
        for f in files:
            try:
                keys.add(problem_key(Task(domain, load_problem(f, domain))))
            except PDDLError:
                if f.name.startswith("domain"):
                    continue
                raise
    return keys


def _local_pool(workers: int, initargs: tuple):
    import multiprocessing as mp  # noqa: PLC0415

    return mp.get_context("fork" if sys.platform == "linux" else "spawn").Pool(workers, init_worker, initargs)


def build_dataset(cfg: BuildConfig, progress: bool = True) -> dict:
    t_start = time.perf_counter()
    out = Path(cfg.out)
    if cfg.n <= cfg.n_validation + cfg.n_test:
        raise TeriyakiError(f"--n {cfg.n} leaves no training pairs after {cfg.n_validation} validation and "
                            f"{cfg.n_test} test pairs")
    if cfg.problems is not None:
        text, generate = read_text(cfg.domain), _folder_source(Path(cfg.problems))
    else:
        text, generate = problem_source(cfg.domain, cfg.generator, cfg.params)
    domain = load_domain_text(text, str(cfg.domain))
    settings = out / "build.json"
    if settings.exists():
        previous = json.loads(settings.read_text())
        if previous != cfg.identity():
            raise TeriyakiError(f"{settings}: this folder holds a build with other settings ({previous}); "
                                "use a new --out")
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(settings, cfg.identity())
    atomic_write_text(out / "domain.pddl", text)
    excluded = _excluded_keys(cfg.exclude, domain)
    journal_path = out / "results.jsonl"
    done = _journal(journal_path)

    n_candidates = cfg.n + max(10, cfg.n // 200)  # a small margin for excluded / unsolved candidates
    while True:
        candidates = generate(n_candidates, cfg.seed)
        ids = [f"problem_{i:06d}" for i in range(1, len(candidates) + 1)]
        for pid, problem in zip(ids, candidates):
            f = out / "problems" / f"{pid}.pddl"
            if not f.exists():
                atomic_write_text(f, problem)
        pending = [pid for pid in ids if pid not in done]
        if pending:
            _solve_all(cfg, out, pending, excluded, done, journal_path, progress)
        solved = [pid for pid in ids if done[pid]["status"] == "solved"]
        if len(solved) >= cfg.n:
            break
        if cfg.problems is not None and len(candidates) < n_candidates:
            raise TeriyakiError(f"{cfg.problems}: {len(solved)} of {len(candidates)} problems solved, fewer than "
                                f"--n {cfg.n} (the journal keeps them: rerun with a smaller --n)")
        n_candidates += (cfg.n - len(solved)) * 2 + 20

    splits = _write_splits(cfg, out, domain, solved, done)
    manifest = _manifest(cfg, text, ids, done, splits, len(excluded), time.perf_counter() - t_start)
    atomic_write_json(out / "manifest.json", manifest)
    return manifest


def _write_splits(cfg: BuildConfig, out: Path, domain, solved: list[str], done: dict[str, dict]) -> dict:
    """The first `cfg.n` solved problems split into train / validation / test, written as the paper's JSONL,
    the chat JSONL and splits.json."""
    chosen = solved[: cfg.n]
    n_train = cfg.n - cfg.n_validation - cfg.n_test
    splits = {"train": chosen[:n_train], "validation": chosen[n_train:n_train + cfg.n_validation],
              "test": chosen[n_train + cfg.n_validation:]}
    for name, split_ids in splits.items():
        paper, chat = [], []
        for pid in split_ids:
            rec = done[pid]
            if "paper" not in rec:  # a journal from an older build: render now
                task = Task.from_files(domain, out / "problems" / f"{pid}.pddl")
                rec.update(formats(task, read_plan(out / "plans" / f"{pid}.plan"), cfg.domain))
            paper.append(json.dumps(rec["paper"]))
            chat.append(json.dumps(rec["chat"]))
        atomic_write_text(out / f"{name}.jsonl", "".join(line + "\n" for line in paper))
        atomic_write_text(out / f"{name}_chat.jsonl", "".join(line + "\n" for line in chat))
    atomic_write_json(out / "splits.json", splits)
    return splits


def _manifest(cfg: BuildConfig, text: str, ids: list[str], done: dict[str, dict], splits: dict,
              n_excluded: int, seconds: float) -> dict:
    """What manifest.json says of a build: its settings, the candidates' outcomes, counts, lengths and times."""
    records = [done[pid] for pid in ids]
    status = {s: sum(r["status"] == s for r in records) for s in ("solved", "unsolved", "timeout", "excluded",
                                                                    "invalid")}
    times = [r["seconds"] for r in records if "seconds" in r]
    return {
        "domain": str(cfg.domain), "domain_sha256": hashlib.sha256(text.encode()).hexdigest(),
        "generator": cfg.generator or (None if cfg.problems else str(cfg.domain)), "params": cfg.params,
        "problems": str(cfg.problems) if cfg.problems else None, "seed": cfg.seed, "planner": cfg.planner,
        "timeout_s": cfg.timeout,
        "excluded_dirs": [str(p) for p in cfg.exclude], "excluded_problems_known": n_excluded,
        "candidates": len(ids), "status": status,
        "counts": {k: len(v) for k, v in splits.items()},
        "mean_plan_length": {k: (statistics.mean(done[p]["length"] for p in v) if v else None)
                             for k, v in splits.items()},
        "timings": {"build_s_this_run": round(seconds, 2),
                    "solve_s_total": round(sum(times), 2),
                    "solve_s_median": round(statistics.median(times), 4) if times else None,
                    "solve_s_max": round(max(times), 4) if times else None,
                    "workers": cfg.workers, "executor": cfg.executor},
        "files": {"paper_jsonl": [f"{s}.jsonl" for s in SPLITS], "chat_jsonl": [f"{s}_chat.jsonl" for s in SPLITS],
                  "splits": "splits.json", "journal": "results.jsonl"},
    }


def _solve_all(cfg: BuildConfig, out: Path, pending: list[str], excluded: set[str], done: dict[str, dict],
               journal_path: Path, progress: bool) -> None:
    initargs = (str(cfg.domain), (out / "domain.pddl").read_text(), cfg.planner, cfg.timeout, excluded)
    items = [(pid, (out / "problems" / f"{pid}.pddl").read_text()) for pid in pending]
    bar = tqdm(total=len(pending), desc=f"solving ({cfg.planner})", unit="problem", disable=not progress,
               file=sys.stderr, smoothing=0.05)
    failed = 0
    with open(journal_path, "a") as journal:
        def record(rec: dict) -> None:
            """The one writer: the plan file first, then the journal line (fsynced); each id once."""
            nonlocal failed
            if rec["id"] in done:  # a retried task's repeat: already recorded
                return
            plan = rec.pop("plan", None)
            if plan is not None:
                atomic_write_text(out / "plans" / f"{rec['id']}.plan", plan)
            journal.write(json.dumps(rec) + "\n")
            journal.flush()
            os.fsync(journal.fileno())
            done[rec["id"]] = rec
            failed += rec["status"] not in ("solved", "excluded")
            bar.update(1)
            bar.set_postfix(unsolved=failed, refresh=False)

        if cfg.executor == "ray":
            from .ray_executor import solve_on_ray  # noqa: PLC0415 (Ray is optional)

            solve_on_ray(items, initargs, record, cfg.workers, cfg.ray_address)
        elif cfg.workers <= 1:
            init_worker(*initargs)
            for item in items:
                record(solve_one(item))
        else:
            with _local_pool(cfg.workers, initargs) as pool:
                for rec in pool.imap_unordered(solve_one, items, chunksize=8):
                    record(rec)
    bar.close()
