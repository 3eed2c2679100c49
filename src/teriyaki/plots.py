"""Figures shared by training, simulation and reports (matplotlib, headless, written atomically)."""

from __future__ import annotations

import os
from pathlib import Path


def _pyplot():
    import matplotlib  # noqa: PLC0415 (plots are optional: matplotlib is imported only to draw)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    return plt


def save(fig, path: str | Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name("." + path.name + ".tmp.png")
    fig.savefig(tmp, dpi=120)
    _pyplot().close(fig)
    os.replace(tmp, path)


def box_plot(path: str | Path, groups: dict[str, list[float]], ylabel: str, log: bool = True) -> None:
    """One box per group (e.g. the paper's Figures 5 and 6: times per planner)."""
    plt = _pyplot()
    labels = list(groups)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.9 * len(labels) + 2), 4.5))
    ax.boxplot([groups[k] or [float("nan")] for k in labels], showfliers=True)
    ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=7 if len(labels) > 6 else 9)
    if log:
        ax.set_yscale("log")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    save(fig, path)


def validity_curves(path: str | Path, curves: dict[str, list[dict]]) -> None:
    """The paper's Figure 4: valid plans against training-set size, one line pair per training run
    (rows of a training metrics.csv): free generation solid, masked without fallback dashed; a relational
    run (its CSV has `greedy_valid_pct`) one dotted line, its greedy policy alone (masked by construction)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ticks: set[int] = set()
    for i, (label, rows) in enumerate(curves.items()):
        xs = [int(r["train_pairs"]) for r in rows]
        ticks |= set(xs)
        color = f"C{i}"
        kinds = ([("greedy_valid_pct", "^:", "greedy, no fallback")] if rows and "greedy_valid_pct" in rows[0]
                 else [("free_valid_pct", "o-", "free"), ("masked_no_fallback_valid_pct", "s--", "masked")])
        for key, style, what in kinds:
            ys = [float(r[key]) if r.get(key) not in (None, "") else float("nan") for r in rows]
            ax.plot(xs, ys, style, color=color, label=f"{label}, {what}", alpha=0.6 if what == "masked" else 1.0)
    ax.set_xscale("log", base=2)
    ax.set_xticks(sorted(ticks), [str(x) for x in sorted(ticks)])
    ax.set_xlabel("training pairs")
    ax.set_ylabel("valid plans on the validation split (%)")
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save(fig, path)


def line_plot(path: str | Path, xs: list, series: dict[str, list[float | None]], xlabel: str, ylabel: str,
              log: bool = False) -> None:
    """One line per series over shared x values (None: no point, e.g. a planner that timed out)."""
    xy_plot(path, {label: (xs, ys) for label, ys in series.items()}, xlabel, ylabel, logy=log)


def xy_plot(path: str | Path, curves: dict[str, tuple[list, list[float | None]]], xlabel: str, ylabel: str,
            logx: bool = False, logy: bool = False, ylim: tuple[float, float] | None = None,
            dashed: tuple[str, ...] = ()) -> None:
    """One line per curve, each with its own x values; curves whose label contains a `dashed` word are dashed."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label, (xs, ys) in curves.items():
        style = "s--" if any(w in label for w in dashed) else "o-"
        ax.plot(xs, [float("nan") if y is None else y for y in ys], style, label=label)
    if logx:
        ax.set_xscale("log", base=2)
    if logy:
        ax.set_yscale("log")
    if ylim:
        ax.set_ylim(*ylim)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save(fig, path)
