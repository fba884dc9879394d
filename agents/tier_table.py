#!/usr/bin/env python3
"""The headline table of a tier (issue 15, item 6): one markdown row per controller of a
compare.py report — mean and 95 % bootstrap CI over episodes of success, peak TDB force after
power return, impacts above 10 kN and time to re-levitate, and the paired success difference to
the LQR with its CI and probability of improvement P — plus one row per training setup
(policies named ``<prefix>-s<seed>``): the mean over its seeds with the CI over seeds and the
seed-averaged policy paired with the LQR (agents/seed_stats.py).

    python -m agents.tier_table docs/results/hard-tier-mismatch.json [MORE.json …] [--seeds ppo-hard,sac-hard] [--policies lqr,...]

Several reports of the same suite (identical ``suite`` lists, e.g. runs made one after another)
are merged first; a controller in more than one must have identical episodes in each. No
simulation: only the reports are read.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from agents.seed_stats import summarise

HEADER = ("| controller | success rate [CI] | paired Δ success vs lqr [CI], P | peak force after power (kN) [CI] "
          "| impacts > 10 kN [CI] | time to re-levitate (ms) [CI] |\n|---|---|---|---|---|---|")


def _ci(mean: float | None, ci: list[float] | None, scale: float = 1.0, digits: int = 2) -> str:
    if mean is None:
        return "–"
    text = f"{mean * scale:.{digits}f}"
    if ci is not None:
        text += f" [{ci[0] * scale:.{digits}f}, {ci[1] * scale:.{digits}f}]"
    return text


def _paired(p: dict[str, Any] | None) -> str:
    if not p:
        return "–"
    lo, hi = p["ci95"]
    return f"{p['mean_difference']:+.3f} [{lo:+.3f}, {hi:+.3f}], {p['probability_of_improvement']:.2f}"


def policy_row(report: dict[str, Any], name: str) -> str:
    p, ci = report["policies"][name], report["policies"][name]["ci95"]
    paired = report.get("paired_with_lqr", {}).get(name, {}).get("success_rate")
    return (f"| {name} | {_ci(p['success_rate'], ci['success_rate'])} | {_paired(paired)} "
            f"| {_ci(p['peak_force_after_power_n'], ci['peak_force_after_power_n'], 1e-3, 1)} "
            f"| {_ci(p['impacts_after_power'], ci['impacts_after_power'], 1.0, 1)} "
            f"| {_ci(p['time_to_relevitate_s'], ci['time_to_relevitate_s'], 1e3, 0)} |")


def seeds_row(report: dict[str, Any], prefix: str) -> str:
    s = summarise(report, prefix)
    a, paired = s["across_seeds"], s["seed_averaged_paired_with_baseline"]["success_rate"]
    cell = lambda m, scale, digits: _ci(a[m]["mean"], a[m]["ci95_over_seeds"], scale, digits)  # noqa: E731
    return (f"| **{prefix}, mean of {len(s['seeds'])} seeds** [CI over seeds] | {cell('success_rate', 1.0, 2)} "
            f"| {_paired(paired)} (seed-averaged) | {cell('peak_force_after_power_n', 1e-3, 1)} "
            f"| {cell('impacts_after_power', 1.0, 1)} | {cell('time_to_relevitate_s', 1e3, 0)} |")


def merge_reports(reports: list[dict[str, Any]]) -> dict[str, Any]:
    """One report from several runs of the same suite (see the module docs)."""
    out = {"suite": reports[0]["suite"], "policies": {}, "episodes": {}, "paired_with_lqr": {}}
    for i, r in enumerate(reports):
        if r["suite"] != out["suite"]:
            raise ValueError(f"report {i}: another suite (scenario values or seeds differ); merge only runs of one suite")
        for name in r["policies"]:
            if name in out["episodes"] and out["episodes"][name] != r["episodes"][name]:
                raise ValueError(f"report {i}: {name!r} has other episodes than in an earlier report")
            out["policies"][name] = r["policies"][name]
            out["episodes"][name] = r["episodes"][name]
        out["paired_with_lqr"].update(r.get("paired_with_lqr", {}))
    return out


def tier_table(report: dict[str, Any], policies: list[str] | None = None, seeds: list[str] = ()) -> str:
    names = policies if policies is not None else [n for n in report["policies"]
                                                   if not any(n.startswith(p + "-s") for p in seeds)]
    rows = [policy_row(report, n) for n in names] + [seeds_row(report, p) for p in seeds]
    return "\n".join([HEADER, *rows])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("report", type=Path, nargs="+")
    ap.add_argument("--policies", default=None, help="comma-separated policy rows (default: every policy not in a seed group)")
    ap.add_argument("--seeds", default="", help="comma-separated prefixes of seed groups (<prefix>-s<seed>)")
    args = ap.parse_args(argv)
    report = merge_reports([json.loads(p.read_text()) for p in args.report])
    policies = args.policies.split(",") if args.policies else None
    print(tier_table(report, policies, [p for p in args.seeds.split(",") if p]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
