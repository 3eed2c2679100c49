"""Figure 4 for the open-loop models next to the state-fed ones, from the training runs' metrics.csv
(reports/train_*_metrics.csv): valid plans on the validation split against training pairs.

    python benchmarks/open_loop_figure.py [--out docs/open_loop_fig4.png]
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from teriyaki.plots import validity_curves

REPORTS = Path(__file__).resolve().parents[1] / "reports"
CURVES = {
    "state-fed MACRO": "train_macro_metrics.csv",
    "open-loop MACRO, 10 epochs/size": "train_open_loop_macro_metrics.csv",
    "open-loop MACRO, +30 epochs at 8000": "train_open_loop_macro_long_metrics.csv",
    "state-fed NO-MACRO, transfer": "train_no_macro_transfer_metrics.csv",
    "open-loop NO-MACRO, transfer": "train_open_loop_no_macro_transfer_metrics.csv",
}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="docs/open_loop_fig4.png")
    args = ap.parse_args()
    curves = {label: list(csv.DictReader((REPORTS / name).open())) for label, name in CURVES.items()}
    validity_curves(args.out, curves)
    for label, rows in curves.items():
        print(label, [(r["train_pairs"], r["free_valid_pct"], r["masked_no_fallback_valid_pct"]) for r in rows])


if __name__ == "__main__":
    main()
