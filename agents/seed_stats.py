#!/usr/bin/env python3
"""Across-seed statistics of a compare.py report (issue 15, item 4): policies named
``<prefix>-s<seed>`` are the seeds of one training setup.

    python -m agents.seed_stats docs/results/hard-tier-ppo-v1-seeds.json --prefix ppo-v1-force3 [--json out.json]

Per seed: the suite mean with its 95 % bootstrap CI over episodes and the paired difference to
the LQR on identical scenarios (from the report). Across seeds: the mean of the per-seed means
with a 95 % bootstrap CI over seeds (agents/stats.py ``mean_ci``; with 5 seeds a percentile
bootstrap is coarse, it understates the width), and the seed-averaged policy paired with the LQR
per scenario (CI over the scenarios; probability of improvement as in agents/stats.py ``paired``).
No simulation: only the report's per-episode results are read.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from agents.stats import HIGHER_IS_BETTER, mean_ci, paired

METRICS = {"success_rate": "success", "peak_force_after_power_n": "peak_force_after_power_n",
           "impacts_after_power": "impacts_after_power", "time_to_relevitate_s": "time_to_relevitate_s"}


def per_episode(report: dict, name: str, key: str) -> list:
    eps = sorted(report["episodes"][name], key=lambda e: e["scenario"])
    return [None if e[key] is None else float(e[key]) for e in eps]


def summarise(report: dict, prefix: str, baseline: str = "lqr") -> dict:
    names = sorted((n for n in report["policies"] if re.fullmatch(re.escape(prefix) + r"-s\d+", n)),
                   key=lambda n: int(n.rsplit("-s", 1)[1]))
    if not names:
        raise SystemExit(f"no policies named {prefix}-s<seed> in the report (found {sorted(report['policies'])})")
    out: dict = {"prefix": prefix, "baseline": baseline, "seeds": names, "per_seed": {}, "across_seeds": {},
                 "seed_averaged_paired_with_baseline": {}, "baseline_metrics": {}}
    for m in METRICS:
        out["baseline_metrics"][m] = {"mean": report["policies"][baseline][m], "ci95": report["policies"][baseline]["ci95"][m]}
    for n in names:
        p = report["policies"][n]
        out["per_seed"][n] = {m: {"mean": p[m], "ci95": p["ci95"][m], "paired": report["paired_with_lqr"][n][m]}
                              for m in METRICS}
    for m, key in METRICS.items():
        means = [report["policies"][n][m] for n in names]
        out["across_seeds"][m] = {"mean": float(np.mean([x for x in means if x is not None])), "ci95_over_seeds": mean_ci(means),
                                  "seed_means": means}
        # Seed-averaged policy per scenario (None where no seed has a value, e.g. time when none re-levitates).
        rows = np.array([[np.nan if v is None else v for v in per_episode(report, n, key)] for n in names], dtype=float)
        with np.errstate(all="ignore"):
            avg = [None if np.all(np.isnan(c)) else float(np.nanmean(c)) for c in rows.T]
        base = per_episode(report, baseline, key)
        out["seed_averaged_paired_with_baseline"][m] = paired(avg, base, HIGHER_IS_BETTER[m])
        diffs = [report["paired_with_lqr"][n][m]["mean_difference"] for n in names]
        out["across_seeds"][m]["paired_difference_seed_means"] = diffs
        out["across_seeds"][m]["paired_difference_ci95_over_seeds"] = mean_ci([d for d in diffs if d is not None])
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("report", type=Path)
    ap.add_argument("--prefix", required=True)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    s = summarise(json.loads(args.report.read_text()), args.prefix)
    f = lambda v, k=1.0, d=2: "–" if v is None else f"{v * k:.{d}f}"
    ci = lambda c, k=1.0, d=2: "–" if c is None else f"[{c[0] * k:.{d}f}, {c[1] * k:.{d}f}]"
    print("| policy | success rate [CI] | paired Δ success vs LQR [CI], P | peak force kN [CI] | paired Δ force kN [CI], P |")
    print("|---|---|---|---|---|")
    b = s["baseline_metrics"]
    print(f"| lqr | {f(b['success_rate']['mean'])} {ci(b['success_rate']['ci95'])} | – | "
          f"{f(b['peak_force_after_power_n']['mean'], 1e-3, 1)} {ci(b['peak_force_after_power_n']['ci95'], 1e-3, 1)} | – |")
    for n, r in s["per_seed"].items():
        ps, pf = r["success_rate"]["paired"], r["peak_force_after_power_n"]["paired"]
        print(f"| {n} | {f(r['success_rate']['mean'])} {ci(r['success_rate']['ci95'])} | "
              f"{f(ps['mean_difference'], 1, 3)} {ci(ps['ci95'], 1, 3)}, {f(ps['probability_of_improvement'])} | "
              f"{f(r['peak_force_after_power_n']['mean'], 1e-3, 1)} {ci(r['peak_force_after_power_n']['ci95'], 1e-3, 1)} | "
              f"{f(pf['mean_difference'], 1e-3, 2)} {ci(pf['ci95'], 1e-3, 2)}, {f(pf['probability_of_improvement'])} |")
    a, sp = s["across_seeds"], s["seed_averaged_paired_with_baseline"]
    print(f"| mean of {len(s['seeds'])} seeds [CI over seeds] | {f(a['success_rate']['mean'])} {ci(a['success_rate']['ci95_over_seeds'])} | "
          f"{f(np.mean(a['success_rate']['paired_difference_seed_means']), 1, 3)} {ci(a['success_rate']['paired_difference_ci95_over_seeds'], 1, 3)} | "
          f"{f(a['peak_force_after_power_n']['mean'], 1e-3, 1)} {ci(a['peak_force_after_power_n']['ci95_over_seeds'], 1e-3, 1)} | "
          f"{f(np.mean(a['peak_force_after_power_n']['paired_difference_seed_means']), 1e-3, 2)} "
          f"{ci(a['peak_force_after_power_n']['paired_difference_ci95_over_seeds'], 1e-3, 2)} |")
    print(f"| seed-averaged, paired per scenario [CI over scenarios], P | | "
          f"{f(sp['success_rate']['mean_difference'], 1, 3)} {ci(sp['success_rate']['ci95'], 1, 3)}, {f(sp['success_rate']['probability_of_improvement'])} | | "
          f"{f(sp['peak_force_after_power_n']['mean_difference'], 1e-3, 2)} {ci(sp['peak_force_after_power_n']['ci95'], 1e-3, 2)}, "
          f"{f(sp['peak_force_after_power_n']['probability_of_improvement'])} |")
    if args.json is not None:
        args.json.write_text(json.dumps(s, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
