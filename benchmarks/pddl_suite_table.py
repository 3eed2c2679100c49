"""docs/pddl_suite.md's tables from reports/pddl_suite/{read,plan}.jsonl (see pddl_suite.py): per domain, what our
engine reads and grounds next to Fast Downward's translator, and what lama-first and our `ff` solve, with VAL's
verdicts next to ours. Only the newest row per task and tool counts."""

from __future__ import annotations

import json
import statistics
from pathlib import Path

from ipc2023 import load_results


def _by_domain(rows: list[dict], field: str) -> dict[str, dict[str, dict[str, dict]]]:
    out: dict[str, dict[str, dict[str, dict]]] = {}
    for r in rows:
        domain = r["task"].split("/")[0]
        out.setdefault(domain, {}).setdefault(r["task"], {})[r[field]] = r
    return out


def _median(xs: list[float]) -> str:
    return f"{statistics.median(xs):.2f}" if xs else "—"


def read_table(rows: list[dict]) -> tuple[list[str], dict]:
    lines = ["| domain | tasks | read | grounded ≤ 60 s | FD translated ≤ 60 s | ours ÷ FD, process (median) | "
             "ours ÷ FD, inside (median) | largest: ours s / FD s | errors (ours) |",
             "|---|---|---|---|---|---|---|---|---|"]
    totals = {"tasks": 0, "read": 0, "grounded": 0, "fd": 0, "fd_only": 0, "ours_only": 0, "missing": 0}
    for domain, tasks in sorted(_by_domain(rows, "tool").items()):
        n = read = grounded = fd = 0
        ratios, inside, errors = [], [], []
        largest = (0.0, "")
        for name, t in tasks.items():
            ours, theirs = t.get("teriyaki", {}), t.get("fd", {})
            if "missing" in ours.get("error", ""):
                totals["missing"] += 1
                continue
            n += 1
            # a timeout or the memory limit came while grounding: the files were read (the reader needs < 1 s)
            ok_read = "read_s" in ours or ours.get("error", "").startswith(("timeout", "memory limit"))
            ok_ground = "ground_s" in ours
            ok_fd = "translate_s" in theirs
            read += ok_read or ok_ground
            grounded += ok_ground
            fd += ok_fd
            totals["fd_only"] += ok_fd and not ok_ground
            totals["ours_only"] += ok_ground and not ok_fd
            if not ok_ground and ours.get("error"):
                errors.append(f"{name.split('/')[1]}: {ours['error'][:60]}")
            if ok_ground and ok_fd:
                ratios.append(ours["seconds"] / theirs["seconds"])
                if theirs.get("translate_s"):
                    inside.append((ours["read_s"] + ours["ground_s"]) / max(theirs["translate_s"], 1e-3))
                if theirs["seconds"] > largest[0]:
                    largest = (theirs["seconds"], f"{ours['seconds']:.1f} / {theirs['seconds']:.1f}")
        totals["tasks"] += n
        totals["read"] += read
        totals["grounded"] += grounded
        totals["fd"] += fd
        lines.append(f"| {domain} | {n} | {read} | {grounded} | {fd} | {_median(ratios)} | {_median(inside)} | "
                     f"{largest[1] or '—'} | {'; '.join(errors[:2]) or ''} |")
    return lines, totals


def plan_table(rows: list[dict]) -> tuple[list[str], dict]:
    lines = ["| domain | tasks | lama-first solved | ff solved | both | ff cost ≤ lama's | VAL = ours (plans) | "
             "damaged copies rejected (VAL / ours) |", "|---|---|---|---|---|---|---|---|"]
    totals = {"tasks": 0, "lama": 0, "ff": 0, "both": 0, "cheaper_or_equal": 0, "agree": 0, "plans": 0,
              "damaged": 0, "damaged_val": 0, "damaged_ours": 0, "cost_agree": 0, "domains_ge": 0, "domains": 0,
              "val_unread": 0}
    for domain, tasks in sorted(_by_domain(rows, "planner").items()):
        n = lama = ff = both = le = agree = plans = dmg = dval = dours = 0
        for t in tasks.values():
            a, b = t.get("lama", {}), t.get("ff", {})
            if "missing" in a.get("error", ""):
                continue
            n += 1
            lama += bool(a.get("solved"))
            ff += bool(b.get("solved"))
            if a.get("solved") and b.get("solved"):
                both += 1
                le += b["cost"] is not None and a["cost"] is not None and b["cost"] <= a["cost"]
            for r in (a, b):
                if r.get("solved") and r.get("val") is None:
                    totals["val_unread"] += 1  # VAL could not read the task: no verdict to compare
                elif r.get("solved"):
                    plans += 1
                    agree += r.get("val") == r.get("ours")
                    totals["cost_agree"] += r.get("val_cost") is not None and r.get("val_cost") == r.get("cost")
                    if "damaged_ours" in r:
                        dmg += 1
                        dval += r.get("damaged_val") is False
                        dours += r.get("damaged_ours") is False
        for k, v in (("tasks", n), ("lama", lama), ("ff", ff), ("both", both), ("cheaper_or_equal", le),
                     ("agree", agree), ("plans", plans), ("damaged", dmg), ("damaged_val", dval),
                     ("damaged_ours", dours)):
            totals[k] += v
        totals["domains"] += 1
        totals["domains_ge"] += ff >= lama
        lines.append(f"| {domain} | {n} | {lama} | {ff} | {both} | {le} | {agree} / {plans} | {dval} / {dours} of "
                     f"{dmg} |")
    return lines, totals


def frontend_table(rows: list[dict]) -> list[str]:
    """Per reader: domains read (first task of each), median and slowest parse, what it refused."""
    lines = ["| reader | domains read (first task) | median parse | slowest parse | refused or too slow (60 s) |",
             "|---|---|---|---|---|"]
    by_tool: dict[str, list[dict]] = {}
    for r in rows:
        by_tool.setdefault(r["tool"], []).append(r)
    for tool in ("teriyaki", "fd-parser", "pddl"):
        got = by_tool.get(tool, [])
        ok = [r for r in got if "parse_s" in r]
        bad = sorted(r["task"].split("/")[0] for r in got if "parse_s" not in r)
        times = sorted(r["parse_s"] for r in ok)
        slow = max(ok, key=lambda r: r["parse_s"]) if ok else None
        shown = ", ".join(bad[:12]) + (f" and {len(bad) - 12} more" if len(bad) > 12 else "")
        slowest = f"{slow['parse_s'] * 1000:.0f} ms ({slow['task'].split('/')[0]})" if slow else "—"
        median = f"{statistics.median(times) * 1000:.1f} ms" if times else "—"
        lines.append(f"| {tool} | {len(ok)} of {len(got)} | {median} | {slowest} | {shown} |")
    return lines


def write_table(folder: Path, doc: Path) -> None:
    """Replace the generated part of `doc` (between the markers) with tables from the rows in `folder`."""
    read_rows = load_results(folder / "read.jsonl", key=("task", "tool"), newest=True)
    plan_rows = load_results(folder / "plan.jsonl", key=("task", "planner"), newest=True)
    front_rows = load_results(folder / "frontends.jsonl", key=("task", "tool"), newest=True)
    read_lines, rt = read_table(read_rows)
    plan_lines, pt = plan_table(plan_rows)
    commits = sorted({r.get("commit") or "?" for r in read_rows + plan_rows})
    body = [
        "<!-- generated by benchmarks/pddl_suite.py table: edit the prose around it, not this part -->",
        f"Rows from commits {', '.join(commits)}.",
        "",
        "**Readers** (parse only, each in its own process, the first task of each of the 90 domains):",
        "",
        *frontend_table(front_rows),
        "",
        f"**Read and ground** ({rt['tasks']} tasks measured; {rt['missing']} lack their domain file in the snapshot): "
        f"read {rt['read']}, grounded within 60 s {rt['grounded']}; FD's translator {rt['fd']} within 60 s; "
        f"grounded by FD only: {rt['fd_only']}, by us only: {rt['ours_only']}.",
        "",
        *read_lines,
        "",
        f"**Plans at 60 s** ({pt['tasks']} tasks): lama-first {pt['lama']}, our ff {pt['ff']}; ff ≥ lama-first in "
        f"{pt['domains_ge']} of {pt['domains']} domains; ff's cost ≤ lama-first's on {pt['cheaper_or_equal']} of "
        f"the {pt['both']} both solve. Verdicts: ours = VAL's on {pt['agree']} of {pt['plans']} plans (VAL could not "
        f"read the task of {pt['val_unread']} more), cost = VAL's "
        f"value on {pt['cost_agree']}; damaged copies rejected by VAL {pt['damaged_val']}, by us "
        f"{pt['damaged_ours']}, of {pt['damaged']}.",
        "",
        *plan_lines,
    ]
    replace_generated(doc, "\n".join(body[1:]) + "\n", "benchmarks/pddl_suite.py table")
    print(json.dumps({"read": rt, "plan": pt}))


def replace_generated(doc: Path, body: str, by: str = "a benchmark's table step") -> None:
    """Put `body` between the generated-part markers of `doc` (at its end if it has none), prose kept."""
    end_mark = "<!-- end of generated part -->"
    text = doc.read_text() if doc.exists() else f"# {doc.stem}\n"
    start, end = text.find("<!-- generated"), text.find(end_mark)
    if start < 0:
        text += "\n"
        start = end = len(text)
    tail = text[end + len(end_mark):] if end >= 0 and end >= start else ""
    head = f"<!-- generated by {by}: edit the prose around it, not this part -->\n"
    doc.write_text(text[:start] + head + body + end_mark + tail + ("" if tail.endswith("\n") else "\n"))
