#!/usr/bin/env python3
"""Training curve of a run folder (from train.py): episode return of the training episodes
(rolling mean over 100 episodes) and the deterministic evaluations on held-out seeds, against
environment steps. Optionally a horizontal reference (e.g. the LQR's mean return).

    python agents/plot_training.py agents/policies/ppo-drop-residual --out docs/results/training-curve.png
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", type=Path, help="run folder with monitor.csv and eval_curve.csv")
    ap.add_argument("--out", type=Path, required=True, help="PNG file to write")
    ap.add_argument("--reference", type=float, default=None, help="horizontal reference return (e.g. LQR)")
    ap.add_argument("--reference-label", default="LQR (zero residual)")
    args = ap.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(csv.reader((args.run / "monitor.csv").open()))[2:]
    returns = np.array([float(r[0]) for r in rows])
    lengths = np.array([float(r[1]) for r in rows])
    steps = np.cumsum(lengths)
    window = min(100, max(1, len(returns)))
    rolling = np.convolve(returns, np.ones(window) / window, mode="valid")
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(steps[window - 1:], rolling, label=f"training episodes (rolling mean of {window})")
    curve = args.run / "eval_curve.csv"
    if curve.exists():
        data = np.loadtxt(curve, delimiter=",", skiprows=1, ndmin=2)
        ax.errorbar(data[:, 0], data[:, 1], yerr=data[:, 2], fmt="o-", capsize=3, label="evaluation (deterministic, held-out seeds)")
    if args.reference is not None:
        ax.axhline(args.reference, color="k", ls="--", lw=1, label=args.reference_label)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
