#!/usr/bin/env python3
"""Trade-off figures of agents/compare.py reports (``--json`` files), read from the JSON alone (no
simulation): a Pareto plot of success rate against peak TDB force per controller, and failure
maps (each controller's scenarios on the speed x unbalance plane, success or failure, coloured by
peak force).

    python agents/plot_compare.py --json docs/results/hard-tier.json docs/results/hard-tier-scheduled.json \\
        docs/results/hard-tier-unbalance-rejection.json --out docs/results/ --tag hard
    python -m agents.plot_compare --json docs/results/results.json --out docs/results/ --tag standard --figures pareto

Several files are combined only if they are runs of the same scenarios (their ``suite`` lists,
seeds included, are identical; otherwise the command refuses and names the first difference). A
controller found in several files is taken from the first file that has it (said on stdout and in
the figure). Writes ``pareto-TAG.png`` and ``failure-maps-TAG.png``.

Pareto plot: x = mean peak TDB force after power return (kN), y = success rate, each with its 95 %
bootstrap CI (``policies.NAME.ci95``) as error bars when the report has them (older reports do
not: then no bars, and the title says so); marker area proportional to the mean time to
re-levitate (successful episodes), ``SIZE_PT2_PER_MS`` pt² per ms, a cross for a controller that
never re-levitated. The dashed line joins the non-dominated controllers (no other one has at least
the success rate and at most the force, one of them strictly).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

#: Keys a report needs (agents/compare.py writes them).
REPORT_KEYS = ("suite", "policies", "episodes")
POLICY_KEYS = ("success_rate", "peak_force_after_power_n", "time_to_relevitate_s")
EPISODE_KEYS = ("scenario", "success", "peak_force_after_power_n")
SCENARIO_KEYS = ("index", "speed_hz", "unbalance_gmm")
#: Marker area of the Pareto plot: pt² per ms of mean time to re-levitate.
SIZE_PT2_PER_MS = 4.0
FIGURES = ("pareto", "failure-maps")


@dataclass
class Controller:
    """One controller's summary and episodes, and the file they come from."""

    name: str
    summary: dict[str, Any]
    episodes: list[dict[str, Any]]
    source: Path


@dataclass
class Combined:
    suite: list[dict[str, Any]]
    controllers: dict[str, Controller]
    notes: list[str]


@dataclass
class ParetoPoint:
    name: str
    force_kn: float
    force_ci_kn: tuple[float, float] | None
    success: float
    success_ci: tuple[float, float] | None
    relevitate_ms: float | None
    source: Path


def _need(obj: Any, key: str, where: str) -> Any:
    if not isinstance(obj, dict):
        raise ValueError(f"{where}: expected a JSON object, got {type(obj).__name__}")
    if key not in obj:
        raise ValueError(f"{where}: missing key {key!r}")
    return obj[key]


def load_report(path: Path) -> dict[str, Any]:
    """A compare.py ``--json`` report, checked for what the figures need; errors name the file and key."""
    path = Path(path)
    try:
        report = json.loads(path.read_text())
    except OSError as e:
        raise ValueError(f"{path}: cannot read it ({e.strerror})") from None
    except (ValueError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not valid JSON ({e})") from None
    for key in REPORT_KEYS:
        _need(report, key, str(path))
    suite, policies, episodes = report["suite"], report["policies"], report["episodes"]
    if not isinstance(suite, list) or not suite:
        raise ValueError(f"{path}: 'suite': expected a non-empty list of scenarios")
    for i, s in enumerate(suite):
        for key in SCENARIO_KEYS:
            _need(s, key, f"{path}: suite[{i}]")
    indices = {s["index"] for s in suite}
    if not isinstance(policies, dict) or not policies:
        raise ValueError(f"{path}: 'policies': expected a non-empty object of controllers")
    for name, summary in policies.items():
        for key in POLICY_KEYS:
            _need(summary, key, f"{path}: policies.{name}")
        rows = _need(episodes, name, f"{path}: episodes")
        if not isinstance(rows, list) or len(rows) != len(suite):
            raise ValueError(f"{path}: episodes.{name}: expected {len(suite)} rows (one per scenario of 'suite'), "
                             f"got {len(rows) if isinstance(rows, list) else type(rows).__name__}")
        for j, row in enumerate(rows):
            for key in EPISODE_KEYS:
                _need(row, key, f"{path}: episodes.{name}[{j}]")
            if row["scenario"] not in indices:
                raise ValueError(f"{path}: episodes.{name}[{j}]: scenario {row['scenario']!r} is not in 'suite'")
    return report


def combine(paths: list[Path]) -> Combined:
    """The controllers of several reports of the same scenarios. Refuses (ValueError) files whose
    suites differ; a controller in several files is taken from the first."""
    if not paths:
        raise ValueError("--json: expected at least one report")
    first_path = Path(paths[0])
    first = load_report(first_path)
    controllers: dict[str, Controller] = {}
    notes: list[str] = []
    for path in map(Path, paths):
        report = first if path == first_path else load_report(path)
        if report["suite"] != first["suite"]:
            a, b = first["suite"], report["suite"]
            if len(a) != len(b):
                detail = f"{len(a)} vs {len(b)} scenarios"
            else:
                i = next(k for k, (x, y) in enumerate(zip(a, b)) if x != y)
                keys = sorted(k for k in set(a[i]) | set(b[i]) if a[i].get(k) != b[i].get(k))
                detail = f"scenario {i} differs in {', '.join(keys)}: {[a[i].get(k) for k in keys]} vs {[b[i].get(k) for k in keys]}"
            raise ValueError(f"{path}: not the same scenarios as {first_path} ({detail}); refusing to combine them")
        for name, summary in report["policies"].items():
            if name in controllers:
                kept = controllers[name]
                same = kept.episodes == report["episodes"][name]
                notes.append(f"{name}: in {kept.source} and {path}; taken from {kept.source} "
                             f"({'identical episodes' if same else 'the episodes differ'})")
                continue
            controllers[name] = Controller(name, summary, report["episodes"][name], path)
    return Combined(first["suite"], controllers, notes)


def _ci(summary: dict[str, Any], metric: str, scale: float = 1.0) -> tuple[float, float] | None:
    ci = (summary.get("ci95") or {}).get(metric)
    return None if ci is None else (scale * float(ci[0]), scale * float(ci[1]))


def pareto_points(combined: Combined) -> list[ParetoPoint]:
    out = []
    for c in combined.controllers.values():
        t = c.summary["time_to_relevitate_s"]
        out.append(ParetoPoint(c.name, float(c.summary["peak_force_after_power_n"]) / 1e3,
                               _ci(c.summary, "peak_force_after_power_n", 1e-3), float(c.summary["success_rate"]),
                               _ci(c.summary, "success_rate"), None if t is None else 1e3 * float(t), c.source))
    return out


def non_dominated(points: list[ParetoPoint]) -> list[ParetoPoint]:
    """Points no other point beats: at least the success rate and at most the force, one strictly.
    Sorted by force."""
    def beats(q: ParetoPoint, p: ParetoPoint) -> bool:
        return q.success >= p.success and q.force_kn <= p.force_kn and (q.success > p.success or q.force_kn < p.force_kn)

    return sorted((p for p in points if not any(beats(q, p) for q in points)), key=lambda p: p.force_kn)


def failure_map(combined: Combined, name: str) -> dict[str, np.ndarray]:
    """Per scenario of ``name``: speed (Hz), unbalance (g mm), success, peak force after power (kN)."""
    by_index = {s["index"]: s for s in combined.suite}
    rows = combined.controllers[name].episodes
    return {"speed_hz": np.array([by_index[r["scenario"]]["speed_hz"] for r in rows], float),
            "unbalance_gmm": np.array([by_index[r["scenario"]]["unbalance_gmm"] for r in rows], float),
            "success": np.array([bool(r["success"]) for r in rows]),
            "peak_force_kn": np.array([r["peak_force_after_power_n"] / 1e3 for r in rows], float)}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _footnote(fig, notes: list[str]) -> None:
    if notes:
        fig.text(0.01, 0.005, "\n".join(notes), fontsize=7, color="dimgrey", va="bottom", ha="left")


def plot_pareto(points: list[ParetoPoint], path: Path, title: str, notes: list[str] = ()):
    """Write the Pareto plot; returns the figure (closed)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8.5, 5.5))
    with_ci = all(p.force_ci_kn is not None and p.success_ci is not None for p in points)
    for k, p in enumerate(points):
        color = f"C{k}"
        if p.force_ci_kn is not None:
            ax.plot(p.force_ci_kn, [p.success, p.success], color=color, lw=1.2, alpha=0.7, gid=f"force-ci:{p.name}")
        if p.success_ci is not None:
            ax.plot([p.force_kn, p.force_kn], p.success_ci, color=color, lw=1.2, alpha=0.7, gid=f"success-ci:{p.name}")
        if p.relevitate_ms is None:
            ax.scatter([p.force_kn], [p.success], s=80, marker="x", color=color, gid=f"point:{p.name}")
        else:
            ax.scatter([p.force_kn], [p.success], s=SIZE_PT2_PER_MS * p.relevitate_ms, color=color, alpha=0.75,
                       edgecolors="black", linewidths=0.6, gid=f"point:{p.name}")
        t = "no re-levitation" if p.relevitate_ms is None else f"{p.relevitate_ms:.0f} ms"
        radius = 0.5 * np.sqrt(80 if p.relevitate_ms is None else SIZE_PT2_PER_MS * p.relevitate_ms)
        ax.annotate(f"{p.name}\n({t})", (p.force_kn, p.success), xytext=(radius + 3, 0), textcoords="offset points",
                    fontsize=8, va="center")
    front = non_dominated(points)
    if len(front) > 1:
        ax.plot([p.force_kn for p in front], [p.success for p in front], ls="--", color="grey", lw=1,
                label="non-dominated", gid="front")
    for ms in (50, 100, 150):
        ax.scatter([], [], s=SIZE_PT2_PER_MS * ms, color="lightgrey", edgecolors="black", linewidths=0.6,
                   label=f"{ms} ms to re-levitate")
    ax.legend(fontsize=8, loc="best", labelspacing=1.6, borderpad=1.0,
              title=f"marker area = {SIZE_PT2_PER_MS:g} pt² per ms", title_fontsize=8)
    ax.set_xlabel("mean peak TDB force after power return [kN]")
    ax.set_ylabel("success rate")
    ax.set_ylim(min([0.0] + [p.success_ci[0] if p.success_ci else p.success for p in points]) - 0.05,
                max([1.0] + [p.success_ci[1] if p.success_ci else p.success for p in points]) + 0.08)
    ax.margins(x=0.25)
    ax.grid(True, alpha=0.3)
    ax.set_title(title + ("\n(bars: 95 % bootstrap CIs over episodes)" if with_ci
                          else "\n(no confidence intervals in the report: no error bars)"), fontsize=10)
    fig.tight_layout(rect=(0, 0.03 * len(notes), 1, 1))
    _footnote(fig, list(notes))
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return fig


def plot_failure_maps(combined: Combined, path: Path, title: str):
    """Write one panel per controller; returns the figure (closed)."""
    from matplotlib.colors import LogNorm

    plt = _pyplot()
    names = list(combined.controllers)
    maps = {n: failure_map(combined, n) for n in names}
    forces = np.concatenate([m["peak_force_kn"] for m in maps.values()])
    # Log scale (a few terminated episodes reach ~100 kN); an episode without any contact after
    # power return (peak 0) is drawn at the smallest positive peak (LogNorm clips it there).
    positive = forces[forces > 0]
    vmin = float(positive.min()) if positive.size else 1.0
    norm = LogNorm(vmin=vmin, vmax=max(float(forces.max()), vmin * 1.01), clip=True)
    cols = min(len(names), 2)
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.2 * cols, 4.6 * rows), squeeze=False, sharex=True, sharey=True)
    sc = None
    for ax, name in zip(axes.ravel(), names):
        m = maps[name]
        ok = m["success"]
        sc = ax.scatter(m["speed_hz"][ok], m["unbalance_gmm"][ok], c=m["peak_force_kn"][ok], norm=norm, cmap="viridis",
                        marker="o", s=55, edgecolors="black", linewidths=0.5, gid=f"success:{name}")
        ax.scatter(m["speed_hz"][~ok], m["unbalance_gmm"][~ok], c=m["peak_force_kn"][~ok], norm=norm, cmap="viridis",
                   marker="X", s=90, edgecolors="red", linewidths=0.9, gid=f"failure:{name}")
        ax.set_title(f"{name}: {int(ok.sum())}/{ok.size} succeed  [{combined.controllers[name].source.name}]", fontsize=9)
        ax.grid(True, alpha=0.3)
    for ax in axes.ravel()[len(names):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("speed [Hz]")
    for ax in axes[:, 0]:
        ax.set_ylabel("unbalance [g mm]")
    handles = [axes[0, 0].scatter([], [], marker="o", s=55, color="lightgrey", edgecolors="black", label="success"),
               axes[0, 0].scatter([], [], marker="X", s=90, color="lightgrey", edgecolors="red", label="failure")]
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.02 * len(combined.notes), 0.9, 1))
    _footnote(fig, combined.notes)
    fig.legend(handles=handles, fontsize=8, loc="upper right", bbox_to_anchor=(0.995, 0.97))
    cax = fig.add_axes((0.915, 0.12, 0.02, 0.7))
    bar = fig.colorbar(sc, cax=cax, label="peak TDB force after power return [kN] (log scale)")
    ticks = [t for t in (10, 15, 20, 30, 50, 70, 100, 150) if norm.vmin <= t <= norm.vmax]
    bar.set_ticks(ticks, labels=[f"{t:g}" for t in ticks])
    bar.minorticks_off()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return fig


def infer_tag(suite: list[dict[str, Any]]) -> str | None:
    tiers = {s.get("tier") for s in suite}
    return tiers.pop() if len(tiers) == 1 and None not in tiers else None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, nargs="+", required=True, help="compare.py reports of the same scenarios")
    ap.add_argument("--out", type=Path, required=True, help="folder to write the PNG files into")
    ap.add_argument("--tag", default=None, help="file name suffix (pareto-TAG.png); default: the suite's tier")
    ap.add_argument("--figures", default=",".join(FIGURES), help=f"comma-separated subset of {', '.join(FIGURES)}")
    args = ap.parse_args(argv)
    figures = [f.strip() for f in args.figures.split(",") if f.strip()]
    unknown = sorted(set(figures) - set(FIGURES))
    if unknown or not figures:
        ap.error(f"--figures: expected a subset of {', '.join(FIGURES)}, got {args.figures!r}")
    try:
        combined = combine(args.json)
    except ValueError as e:
        ap.error(str(e))
    tag = args.tag or infer_tag(combined.suite)
    if tag is None:
        ap.error("--tag: the reports' suite names no single tier; give the file name suffix")
    if args.out.exists() and not args.out.is_dir():
        ap.error(f"--out {args.out}: exists and is not a folder")
    for note in combined.notes:
        print(f"note: {note}")
    n = len(combined.suite)
    sources = ", ".join(sorted({c.source.name for c in combined.controllers.values()}))
    try:
        args.out.mkdir(parents=True, exist_ok=True)
        if "pareto" in figures:
            path = args.out / f"pareto-{tag}.png"
            plot_pareto(pareto_points(combined), path, f"{tag} tier, {n} scenarios: success vs peak TDB force\n"
                                                       f"(from {sources})", combined.notes)
            print(f"wrote {path}")
        if "failure-maps" in figures:
            path = args.out / f"failure-maps-{tag}.png"
            plot_failure_maps(combined, path, f"{tag} tier, {n} scenarios: where each controller fails "
                                              f"(o success, X failure; colour = peak TDB force after power return)")
            print(f"wrote {path}")
    except OSError as e:
        print(f"plot_compare.py: error: cannot write the output: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
