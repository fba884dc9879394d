"""Section ``drop``: real-time factor of the paper drop and peak-force deviation from the full model."""

from __future__ import annotations

from typing import Any

from rotor_gym.bench.settings import DROP_ROTOR, DROP_SPEED_HZ, FULL_CONFIG, PEAK_FORCE_TOLERANCE, REDUCED_CONFIGS, Settings
from rotor_gym.bench.workers import median, run_worker

_DROP_WORKER = r"""
import json, sys
from rotor_gym import Rotor, drop
spec = json.loads(sys.argv[1])
rotor = Rotor.preset(spec["rotor"])
print(json.dumps([[drop(rotor, spec["speed_hz"], 0.0, 0.0, spec["duration"], run["model"], modes=run.get("modes"),
                        substeps=run.get("substeps"), tolerance=run.get("tolerance")).to_dict()
                   for _ in range(run["repeats"])] for run in spec["runs"]]))
"""


def _peak_forces(result: dict[str, Any]) -> dict[str, float]:
    return {name: t["peak_force_n"] for name, t in result["tdb"].items()}


def _drop_run(config: dict[str, Any], model: str, results: list[dict[str, Any]]) -> dict[str, Any]:
    walls = [r["wall_time_s"] for r in results]
    first = results[0]
    wall = median(walls)
    return {"label": config["label"], "model": model, "modes": config.get("modes"), "substeps": config.get("substeps"),
            "tolerance_m": config.get("tolerance"), "validation": config["validation"], "repeats": len(results),
            "wall_s": walls, "median_wall_s": wall, "simulated_s": first["simulated_time_s"],
            "realtime_factor": first["simulated_time_s"] / wall, "steps": first["steps"],
            "us_per_step": 1e6 * wall / first["steps"], "peak_force_n": _peak_forces(first),
            "impacts_over_10kn": {name: t["impacts_over_10kn"] for name, t in first["tdb"].items()},
            "diverged": first["diverged"]}


def peak_deviation(reduced: dict[str, float], full: dict[str, float]) -> dict[str, float]:
    """Relative deviation (reduced − full) / full of the peak force of each TDB."""
    return {name: (reduced[name] - full[name]) / full[name] for name in full}


def drop_section(s: Settings) -> dict[str, Any]:
    """Real-time factors and peak-force deviations of the paper drop, all on one core."""
    runs = [{"model": "reduced", "modes": c["modes"], "substeps": c["substeps"], "repeats": s.drop_repeats}
            for c in REDUCED_CONFIGS]
    runs.append({"model": "full", "tolerance": FULL_CONFIG["tolerance"], "repeats": 1})
    spec = {"rotor": DROP_ROTOR, "speed_hz": DROP_SPEED_HZ, "duration": s.drop_duration, "runs": runs}
    results = run_worker(_DROP_WORKER, spec, threads=1)
    full = _drop_run(FULL_CONFIG, "full", results[-1])
    reduced = []
    for config, res in zip(REDUCED_CONFIGS, results[:-1]):
        row = _drop_run(config, "reduced", res)
        deviation = peak_deviation(row["peak_force_n"], full["peak_force_n"])
        worst = max(abs(d) for d in deviation.values())
        row.update(peak_deviation_vs_full=deviation, max_abs_peak_deviation=worst, peak_tolerance=PEAK_FORCE_TOLERANCE,
                   within_peak_tolerance=worst <= PEAK_FORCE_TOLERANCE,
                   speedup_vs_full=full["median_wall_s"] / row["median_wall_s"])
        reduced.append(row)
    return {"scenario": {"rotor": DROP_ROTOR, "speed_hz": DROP_SPEED_HZ, "unbalance_gmm": 0.0,
                         "duration_s": s.drop_duration, "start": "levitated on static currents, AMB power cut at t = 0"},
            "threads": 1, "timing": "DropResult.wall_time_s: model build, levitation and the drop, measured by the core",
            "baseline": "the full-order run of this section", "runs": reduced + [full]}
