"""``rotor-gym bench``: the suite runs and reports every section with finite, positive figures.

Speed is measured, not tested: nothing here asserts a timing. ``--quick`` runs every section on
tiny windows (about 10 s on the 2-core dev machine).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from typing import Any, Iterator

import pytest

from rotor_gym import bench
from rotor_gym.cli import main

SECTION_KEYS = {
    "bench": {"settings", "skipped"},
    "machine": {"cpu", "physical_cores", "logical_cpus", "load_average_start", "load_average_end", "python", "numpy",
                "rotor_gym", "date"},
    "env_throughput": {"env_id", "workloads", "rows", "thread_scaling", "section_wall_s"},
    "drop_realtime": {"scenario", "threads", "baseline", "runs", "section_wall_s"},
    "numpy_crosscheck": {"numpy_s_per_simulated_s", "rust_s_per_simulated_s", "rust_speedup_vs_numpy", "baseline",
                         "target", "met", "numpy_wall_s", "rust_wall_s", "simulated_s", "section_wall_s"},
    "memory": {"accounted", "measured_rss", "target_per_env_bytes", "met", "section_wall_s"},
    "flops": {"dims", "default_path", "counts", "per_env_step", "peak", "achieved", "section_wall_s"},
    "rl_workloads": {"random_direct", "first_reset", "stall", "levitated", "drop", "section_wall_s"},
    "modal_scale": {"workload", "rows", "section_wall_s"},
}
ENV_ROW_KEYS = {"kind", "workload", "num_envs", "threads", "repeats", "median_steps_per_s", "rates",
                "simulated_s_per_env_step"}
DROP_RUN_KEYS = {"label", "model", "repeats", "median_wall_s", "simulated_s", "realtime_factor", "us_per_step",
                 "peak_force_n", "steps"}
REDUCED_RUN_KEYS = DROP_RUN_KEYS | {"peak_deviation_vs_full", "max_abs_peak_deviation", "within_peak_tolerance",
                                    "speedup_vs_full"}
ACHIEVED_KEYS = {"path", "kind", "num_envs", "threads", "env_steps_per_s", "flops_per_env_step", "gflops", "peak_gflops",
                 "fraction_of_peak"}
#: Measured figures that must be > 0 wherever they appear.
POSITIVE = {"median_steps_per_s", "rates", "simulated_s_per_env_step", "wall_s", "median_wall_s", "simulated_s",
            "realtime_factor", "us_per_step", "speedup_vs_full", "numpy_wall_s", "rust_wall_s", "numpy_s_per_simulated_s",
            "rust_s_per_simulated_s", "rust_speedup_vs_numpy", "per_env_bytes", "shared_bytes", "per_model_bytes",
            "bare_import_kib", "one_env_kib", "env_steps_per_s", "flops_per_env_step", "gflops", "peak_gflops",
            "best_gflops", "fraction_of_peak", "section_wall_s", "total_wall_s"}


@pytest.fixture(scope="module")
def report() -> dict[str, Any]:
    """``rotor-gym bench --quick --json`` through the console entry point, in its own process."""
    out = subprocess.run([sys.executable, "-m", "rotor_gym", "bench", "--quick", "--json"], capture_output=True,
                         text=True, check=True, timeout=300)
    return json.loads(out.stdout)


def _numbers(node: Any, key: str = "") -> Iterator[tuple[str, float]]:
    """Every (key, number) in the document, bools excluded; list items carry the list's key."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _numbers(v, k)
    elif isinstance(node, list):
        for v in node:
            yield from _numbers(v, key)
    elif isinstance(node, (int, float)) and not isinstance(node, bool):
        yield key, node


def test_quick_json_has_every_section_and_key(report):
    assert set(report) == set(SECTION_KEYS) | {"targets", "total_wall_s"}
    for section, keys in SECTION_KEYS.items():
        assert keys <= set(report[section]), (section, keys - set(report[section]))

    env = report["env_throughput"]
    settings = report["bench"]["settings"]
    sizes, threads = settings["sizes"], settings["threads"]
    assert [(r["kind"], r["workload"], r["num_envs"], r["threads"]) for r in env["rows"]] == \
        [("single", "levitated", 1, 1), ("single", "episodes", 1, 1)] + \
        [("vector", "levitated", n, t) for n in sizes for t in threads] + \
        [("vector", "levitated one speed", n, t) for n in settings["one_speed_sizes"] for t in threads] + \
        [("vector", "episodes", n, t) for n in settings["episode_sizes"] for t in threads]
    assert all(ENV_ROW_KEYS <= set(r) for r in env["rows"])
    assert [(s["workload"], s["num_envs"], s["threads"]) for s in env["thread_scaling"]] == \
        [("levitated", n, t) for n in sizes for t in threads[1:]] + \
        [("levitated one speed", n, t) for n in settings["one_speed_sizes"] for t in threads[1:]] + \
        [("episodes", n, t) for n in settings["episode_sizes"] for t in threads[1:]]
    assert all(s["baseline"]["threads"] == threads[0] and s["ratio"] > 0 for s in env["thread_scaling"])
    levitated = [r for r in env["rows"] if r["workload"].startswith("levitated")]
    assert all(r["simulated_s_per_env_step"] == pytest.approx(1e-3) for r in levitated)  # one 1 ms period per step

    runs = report["drop_realtime"]["runs"]
    assert [r["model"] for r in runs] == ["reduced"] * len(bench.REDUCED_CONFIGS) + ["full"]
    assert all(REDUCED_RUN_KEYS <= set(r) for r in runs[:-1]) and DROP_RUN_KEYS <= set(runs[-1])
    assert all(set(r["peak_force_n"]) == set(runs[-1]["peak_force_n"]) for r in runs)
    assert all(isinstance(r["within_peak_tolerance"], bool) for r in runs[:-1])

    memory = report["memory"]
    assert {"per_env_bytes", "shared_bytes", "per_env_bytes_at_construction"} <= set(memory["accounted"])
    assert {"per_env_bytes", "per_model_bytes", "bare_import_kib", "one_env_kib"} <= set(memory["measured_rss"])

    flops = report["flops"]
    assert flops["default_path"] in flops["per_env_step"]
    assert {"hht_step", "control_period"} <= set(flops["counts"])
    assert [p["threads"] for p in flops["peak"]] == threads
    assert all(ACHIEVED_KEYS <= set(a) for a in flops["achieved"])
    cases = [("single", 1, threads[0])] + [("vector", settings["flops_envs"], t) for t in threads]
    assert [(a["path"], a["kind"], a["num_envs"], a["threads"]) for a in flops["achieved"]] == \
        [(p, *c) for p in flops["per_env_step"] for c in cases]

    rl = report["rl_workloads"]
    # Issue 13's rows, each variant against v0 (HHT) in the same run; the bank also warm.
    labels = [r["label"] for r in rl["random_direct"]["rows"]]
    assert labels[:2] == ["RotorDrop-v0 (HHT)", "RotorDrop-v1 (modal)"] and len(labels) == 4 and "warm" in labels[3]
    assert all(r["steps_per_s"] > 0 and r["max_step_s"] >= r["median_step_s"] > 0 for r in rl["random_direct"]["rows"])
    assert len(rl["first_reset"]["rows"]) == 4 and all(r["first_reset_s"] > 0 for r in rl["first_reset"]["rows"])
    assert [r["env_id"] for r in rl["levitated"]["rows"]] == ["RotorDrop-v0", "RotorDrop-v1"]
    assert all(r["steps_per_s"] > 0 for r in rl["levitated"]["rows"]) and rl["levitated"]["cartpole_steps_per_s"] > 0
    stall = rl["stall"]["rows"]
    assert len(stall) == 3 and all(r["max_step_s"] >= r["median_step_s"] > 0 and r["vector_steps"] == settings["rl_stall_steps"]
                                   for r in stall)
    modal = report["modal_scale"]["rows"]
    assert [r["elements"] for r in modal] == list(settings["modal_elements"])
    # Rotor.modal and SciPy's ARPACK find the same lowest modes of the 250-element rotor.
    assert all(r["modes_compared"] == r["modes"] and r["worst_relative_frequency_difference"] < 1e-8 for r in modal)
    assert [r["integrator"] for r in rl["drop"]["rows"]] == ["hht", "modal"]
    assert all(r["realtime_factor"] > 0 and r["speedup_vs_hht"] > 0 for r in rl["drop"]["rows"])

    names = [t["name"] for t in report["targets"]]
    # Throughput targets need a 256-env, 2-thread row, which the quick run does not have.
    # + random rows 4, first resets 4, levitated 2, drops 2, stalls 3, modal rows.
    assert len(names) == 2 * len(bench.REDUCED_CONFIGS) + 5 + 2 * (256 in sizes and 2 in threads) + 4 + 4 + 2 + 2 + 3 \
        + len(modal)
    assert all(isinstance(t["met"], bool) and t["comparison"] in (">=", "<=") for t in report["targets"])


def test_quick_json_numbers_are_finite_and_measured_ones_positive(report):
    numbers = list(_numbers(report))
    assert numbers and all(math.isfinite(v) for _, v in numbers)
    assert {k for k, _ in numbers} >= POSITIVE
    # RSS slopes between two processes (1 vs 32 envs in --quick) are noise-dominated: a clean-clone
    # CI run under load measured -8.3 MB between them (-275 KB "per env") while the accounted heap
    # was positive. They must be finite (above), not positive; the accounted heap must be.
    import copy

    scanned = copy.deepcopy(report)
    for memory in (scanned["memory"], scanned["memory"].get("one_speed", {})):
        for key in ("per_env_bytes", "per_model_bytes"):
            memory.get("measured_rss", {}).pop(key, None)
    numbers = list(_numbers(scanned))
    bad = [(k, v) for k, v in numbers if k in POSITIVE and not v > 0]
    assert not bad
    assert all(f > 0 for r in report["drop_realtime"]["runs"] for f in r["peak_force_n"].values())


def test_sizes_threads_repeats_and_skip_options(capsys):
    """The original smoke test: chosen sizes and threads, one window; skipped sections are marked."""
    argv = ["bench", "--sizes", "2", "--threads", "1", "--repeats", "1", "--min-time", "0.05", "--quick",
            "--skip", "drop,numpy,memory,flops,rl,modal", "--json"]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    rows = report["env_throughput"]["rows"]
    assert [(r["kind"], r["num_envs"], r["threads"], r["repeats"]) for r in rows] == \
        [("single", 1, 1, 1), ("single", 1, 1, 1), ("vector", 2, 1, 1), ("vector", 4, 1, 1), ("vector", 4, 1, 1)]
    assert all(r["median_steps_per_s"] > 0 for r in rows)
    assert report["env_throughput"]["thread_scaling"] == []
    assert all(report[k] == {"skipped": True} for k in ("drop_realtime", "numpy_crosscheck", "memory", "flops", "rl_workloads", "modal_scale"))
    assert report["targets"] == []


def test_table_output_is_markdown(capsys):
    assert main(["bench", "--quick", "--sizes", "1", "--skip", "drop,numpy,memory,flops,rl,modal"]) == 0
    text = capsys.readouterr().out
    assert "## Machine" in text and "## Environment throughput" in text
    assert "| what | workload | num_envs | threads | env-steps/s (median) |" in text
    assert "Total bench wall time" in text


def test_bad_options_are_usage_errors(capsys):
    assert main(["bench", "--skip", "gpu"]) == 2
    assert "--skip" in capsys.readouterr().err
    assert main(["bench", "--sizes", "0"]) == 2
    assert main(["bench", "--min-time", "-1"]) == 2


def test_flop_counts_rest_on_the_env_model_and_its_dense_products():
    """What the GFLOP/s figures rest on, checked without restating the per-term formulas:
    the dimensions against the env's construction (Craig-Bampton: 32 fixed-interface modes plus
    the 20 local interface DoFs; 100 substeps of 10 us per 1 ms period; 3 AMBs, 3 TDBs; the
    LQR's design states plus 6 integrators), and the leading-order cost of each path: an HHT
    step is 4 dense n x n mat-vecs (M, D, S^-1, M: 8 n^2), a free-flight period the 2n x (2n + 9)
    map plus the 3 n x n products of set_state (14 n^2)."""
    import dataclasses

    import gymnasium

    d = bench.env_model_dims("RotorDrop-v0")
    env = gymnasium.make("RotorDrop-v0", action_mode="residual").unwrapped
    rotor = env.rotor
    assert d.n_tdb_dofs == d.n_nl == 2 * len(rotor.tdbs) == 6
    assert d.n_currents == d.n_sensors == 2 * len(rotor.ambs) == 6
    assert d.n_local == 2 * len({a["node"] for a in rotor.ambs} | {a["sensor_node"] for a in rotor.ambs}
                                | {t["node"] for t in rotor.tdbs} | {rotor.unbalance["node"]}) == 20
    assert d.n == env.args.modes + d.n_local == 52
    assert d.substeps == 100 and d.control_period_s == 1e-3
    assert d.n_controller == env.baseline_design.n_states + d.n_sensors
    for n, rel in ((2000, 0.02), (20000, 0.002)):
        big = dataclasses.replace(d, n=n)
        assert sum(bench.hht_step_flops(big).values()) == pytest.approx(8 * n * n, rel=rel)
        assert sum(bench.free_flight_period_flops(big).values()) == pytest.approx(14 * n * n, rel=rel)
        assert bench.env_step_flops(big, "hht") == pytest.approx(d.substeps * 8 * n * n, rel=rel)
    with pytest.raises(ValueError, match="path"):
        bench.env_step_flops(d, "gpu")
