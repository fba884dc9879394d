"""The targets with their ``met`` flags, and the results as markdown tables."""

from __future__ import annotations

from typing import Any

from rotor_gym.bench.settings import (MEMORY_TARGET_BYTES, MODAL_TARGETS_S, NUMPY_SPEEDUP_TARGET, PEAK_FORCE_TOLERANCE, REALTIME_TARGET,
                                     RL_CARTPOLE_TARGET, RL_DROP_TARGET, RL_STALL_TARGET, RL_FIRST_RESET_TARGET, RL_RANDOM_TARGET,
                                     THREAD_SCALING_TARGET, THROUGHPUT_TARGET, THROUGHPUT_TARGET_ENVS)


def targets(results: dict[str, Any]) -> list[dict[str, Any]]:
    """Each target with its measured value and whether it is met (sections that ran)."""
    out = []

    def add(name: str, measured: float, comparison: str, target: float, unit: str) -> None:
        met = measured >= target if comparison == ">=" else measured <= target
        out.append({"name": name, "measured": measured, "comparison": comparison, "target": target, "unit": unit, "met": met})

    env = results.get("env_throughput", {})
    for r in env.get("rows", []):
        if r["kind"] == "vector" and r["num_envs"] == THROUGHPUT_TARGET_ENVS and r["threads"] == 2:
            add(f"make_vec {r['num_envs']} on 2 threads, {r['workload']} workload", r["median_steps_per_s"], ">=",
                THROUGHPUT_TARGET, "env-steps/s")
    for x in env.get("thread_scaling", []):
        if x["num_envs"] == THROUGHPUT_TARGET_ENVS and x["threads"] == 2 and x["baseline"]["threads"] == 1:
            add(f"make_vec {x['num_envs']}, 2 threads vs 1, {x['workload']} workload", x["ratio"], ">=",
                THREAD_SCALING_TARGET, "x")
    if "runs" in results.get("drop_realtime", {}):
        for r in results["drop_realtime"]["runs"]:
            if r["model"] == "reduced":
                add(f"drop real-time factor, {r['label']}", r["realtime_factor"], ">=", REALTIME_TARGET, "x real time")
                add(f"peak TDB force vs full, {r['label']}", r["max_abs_peak_deviation"], "<=", PEAK_FORCE_TOLERANCE,
                    "relative")
    rl = results.get("rl_workloads", {})
    if "random_direct" in rl:
        for x in rl["random_direct"]["rows"]:
            add(f"make_vec {x['num_envs']}, random direct actions, default episodes: {x['label']}", x["steps_per_s"], ">=",
                RL_RANDOM_TARGET, "env-steps/s")
        for x in rl["first_reset"]["rows"]:
            add(f"first reset of make_vec {x['num_envs']}: {x['label']}", x["first_reset_s"], "<=", RL_FIRST_RESET_TARGET, "s")
        for x in rl["levitated"]["rows"]:
            add(f"levitated make_vec {rl['levitated']['num_envs']} vs CartPoleVectorEnv: {x['env_id']}", x["ratio_to_cartpole"], ">=",
                RL_CARTPOLE_TARGET, "x")
        for x in rl.get("stall", {}).get("rows", []):
            add(f"batch stall vs a 300-step episode's wall time, make_vec {x['num_envs']}: {x['label']}",
                x["stall_fraction_of_episode"], "<=", RL_STALL_TARGET, "of the episode")
        for x in rl["drop"]["rows"]:
            add(f"paper drop 150 Hz / 500 g mm, {x['integrator']}", x["realtime_factor"], ">=", RL_DROP_TARGET, "x real time")
    for x in results.get("modal_scale", {}).get("rows", []):
        if x["elements"] in MODAL_TARGETS_S:
            add(f"damped Rotor.modal, {x['elements']} elements, {x['modes']} modes", x["median_s"], "<=", MODAL_TARGETS_S[x["elements"]], "s")
    if "rust_speedup_vs_numpy" in results.get("numpy_crosscheck", {}):
        add("Rust speed vs NumPy/SciPy", results["numpy_crosscheck"]["rust_speedup_vs_numpy"], ">=", NUMPY_SPEEDUP_TARGET, "x")
    if "accounted" in results.get("memory", {}):
        m = results["memory"]
        add("memory per env, accounted heap", m["accounted"]["per_env_bytes"] / 1024, "<=", MEMORY_TARGET_BYTES / 1024, "KiB")
        add("memory per env, measured RSS", m["measured_rss"]["per_env_bytes"] / 1024, "<=", MEMORY_TARGET_BYTES / 1024, "KiB")
        if "one_speed" in m:
            one = m["one_speed"]
            add("memory per env at one speed, accounted heap", one["accounted"]["per_env_bytes"] / 1024, "<=",
                MEMORY_TARGET_BYTES / 1024, "KiB")
            add("memory per env at one speed, measured RSS", one["measured_rss"]["per_env_bytes"] / 1024, "<=",
                MEMORY_TARGET_BYTES / 1024, "KiB")
    return out


def _table(header: list[str], rows: list[list[Any]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _kn(forces: dict[str, float]) -> str:
    return " / ".join(f"{f / 1e3:.2f}" for f in forces.values())


def _pct(x: float) -> str:
    return f"{100 * x:.2f} %"


def format_tables(r: dict[str, Any]) -> str:
    """The results as markdown tables (one per section)."""
    out = []
    m = r["machine"]
    out.append("## Machine\n\n" + _table(
        ["CPU", "cores (physical / logical)", "load average start -> end (1/5/15 min)", "Python", "NumPy", "rotor_gym", "date"],
        [[m["cpu"], f"{m['physical_cores']} / {m['logical_cpus']}",
          " ".join(f"{x:.2f}" for x in m["load_average_start"]) + " -> " + " ".join(f"{x:.2f}" for x in m["load_average_end"]),
          m["python"], m["numpy"], m["rotor_gym"], m["date"]]]))
    e = r["env_throughput"]
    if "rows" in e:
        ratio = {(x["workload"], x["num_envs"], x["threads"]): x for x in e["thread_scaling"]}
        rows = []
        for x in e["rows"]:
            what = "gymnasium.make (single)" if x["kind"] == "single" else "make_vec (native)"
            scale = ratio.get((x["workload"], x["num_envs"], x["threads"])) if x["kind"] == "vector" else None
            rows.append([what, x["workload"], x["num_envs"], x["threads"], f"{x['median_steps_per_s']:,.0f}",
                         f"{x['repeats']} x >= {x['window_min_s']:g} s" if x["window_min_s"] else f"{x['window_min_vector_steps']} steps",
                         f"{scale['ratio']:.2f}x of {scale['baseline']['threads']} thread" if scale else ""])
        out.append(f"## Environment throughput ({e['env_id']}, residual, zero actions)\n\n" + _table(
            ["what", "workload", "num_envs", "threads", "env-steps/s (median)", "windows", "thread ratio"], rows)
            + "\n\n" + "\n".join(f"* {k}: {v}" for k, v in e["workloads"].items()))
    d = r["drop_realtime"]
    if "runs" in d:
        rows = [[x["label"], f"{x['median_wall_s']:.3f} ({x['repeats']} run{'s' if x['repeats'] > 1 else ''})",
                 f"{x['realtime_factor']:.2f}x", f"{x['us_per_step']:.1f}", _kn(x["peak_force_n"]),
                 _pct(x["max_abs_peak_deviation"]) if "max_abs_peak_deviation" in x else "(baseline)",
                 ("yes" if x["within_peak_tolerance"] else "NO") if "within_peak_tolerance" in x else "",
                 f"{x['speedup_vs_full']:.1f}x" if "speedup_vs_full" in x else ""] for x in d["runs"]]
        sc = d["scenario"]
        out.append(f"## Paper drop real-time factor ({sc['rotor']}, {sc['speed_hz']:g} Hz, {sc['duration_s']:g} s, 1 thread)\n\n"
                   + _table(["model", "wall s (median)", "x real time", "us / step", "peak CD1 / CD2 / ES (kN)",
                             "max \\|peak deviation\\| vs full", f"within {100 * PEAK_FORCE_TOLERANCE:g} %", "vs full"], rows))
    c = r["numpy_crosscheck"]
    if "rust_speedup_vs_numpy" in c:
        out.append("## NumPy/SciPy cross-check (" + c["scenario"] + ", 1 thread)\n\n" + _table(
            ["window", "NumPy s / simulated s", "Rust s / simulated s", "NumPy us / step", "Rust us / step",
             "Rust speed / NumPy speed", "target"],
            [[f"{c['simulated_s'] * 1e3:g} ms ({c['steps']} steps, median of {c['repeats']})",
              f"{c['numpy_s_per_simulated_s']:.2f}", f"{c['rust_s_per_simulated_s']:.3f}", f"{c['numpy_us_per_step']:.0f}",
              f"{c['rust_us_per_step']:.2f}", f"{c['rust_speedup_vs_numpy']:.0f}x",
              f">= {c['target']:g}x ({'met' if c['met'] else 'not met'})"]]))
    mem = r["memory"]
    if "accounted" in mem:
        rows = []
        for label, m in (("every env its own speed", mem), (f"one speed ({m1['env_kwargs']})" if (m1 := mem.get("one_speed")) else "", m1)):
            if not m:
                continue
            a, s = m["accounted"], m["measured_rss"]
            rows += [[label, "accounted heap (EnvBatch.heap_bytes)", f"{a['per_env_bytes'] / 1024:.1f} KiB "
                      f"({a['per_env_bytes_at_construction'] / 1024:.1f} KiB at construction)", f"{a['shared_bytes'] / 1024:.1f} KiB",
                      "met" if m["met"]["accounted"] else "not met"],
                     [label, f"measured RSS (N = {m['num_envs'][0]} vs {m['num_envs'][1]})", f"{s['per_env_bytes'] / 1024:.1f} KiB",
                      f"{s['per_model_bytes'] / 1024:.0f} KiB", "met" if m["met"]["measured_rss"] else "not met"]]
        out.append("## Memory (" + mem["workload"] + ")\n\n" + _table(
            ["speeds", "figure", "per env", "per model (shared)", f"target per env <= {MEMORY_TARGET_BYTES / 1024:g} KiB"], rows))
    f = r["flops"]
    if "achieved" in f:
        dims = f["dims"]
        counts = [[path, f"{f['counts']['hht_step']['total']:,} per HHT step x {dims['substeps']}" if path == "hht"
                   else f"{f['counts']['free_flight_period']['total']:,} per period map",
                   f"{f['counts']['control_period']['total']:,}", f"{flops:,}"] for path, flops in f["per_env_step"].items()]
        rows = [[x["path"], "single" if x["kind"] == "single" else f"make_vec {x['num_envs']}", x["threads"],
                 f"{x['env_steps_per_s']:,.0f}", f"{x['gflops']:.2f}", f"{x['peak_gflops']:.1f}",
                 f"{100 * x['fraction_of_peak']:.1f} %"] for x in f["achieved"]]
        out.append(f"## FLOPs (n = {dims['n']}, n_local = {dims['n_local']}, n_nl = {dims['n_nl']}, "
                   f"{dims['substeps']} substeps per {dims['control_period_s'] * 1e3:g} ms env-step; default path: "
                   f"{f['default_path']})\n\n"
                   + _table(["path", "integration FLOPs", "control FLOPs", "FLOPs per env-step"], counts) + "\n\n"
                   + _table(["path", "what", "threads", "env-steps/s", "GFLOP/s", "peak GFLOP/s (NumPy matmul)",
                             "achieved / peak"], rows))
    rl = r.get("rl_workloads", {})
    if "random_direct" in rl:
        rd, fr, lev, dr = rl["random_direct"], rl["first_reset"], rl["levitated"], rl["drop"]
        base = rd["rows"][0]["steps_per_s"]
        out.append("## Issue 13 workloads: " + rd["workload"] + "\n\n" + _table(
            ["variant", "num_envs", "vector steps", "env-steps/s", "vs first row", "first reset s", "median / max vector step s"],
            [[x["label"], x["num_envs"], x["vector_steps"], f"{x['steps_per_s']:,.0f}", f"{x['steps_per_s'] / base:.2f}x",
              f"{x['first_reset_s']:.2f}", f"{x['median_step_s']:.4f} / {x['max_step_s']:.3f}"] for x in rd["rows"]]))
        out.append("## Issue 13 workloads: " + fr["workload"] + "\n\n" + _table(
            ["variant", "num_envs", "first reset s"], [[x["label"], x["num_envs"], f"{x['first_reset_s']:.3f}"] for x in fr["rows"]]))
        if "stall" in rl:
            out.append("## Issue 13 workloads: " + rl["stall"]["workload"] + "\n\n" + _table(
                ["variant", "median step s", "slowest step s (index)", "stall s", "stall / 300-step episode", "episodes ended"],
                [[x["label"], f"{x['median_step_s']:.4f}", f"{x['max_step_s']:.3f} ({x['slowest_step']})", f"{x['stall_s']:.3f}",
                  f"{100 * x['stall_fraction_of_episode']:.1f} %",
                  x["episodes_ended"]] for x in rl["stall"]["rows"]]))
        out.append("## Issue 13 workloads: levitated\n\n" + lev["workload"] + "\n\n" + _table(
            ["env", "num_envs", "env-steps/s", "CartPoleVectorEnv env-steps/s", "ratio"],
            [[x["env_id"], lev["num_envs"], f"{x['steps_per_s']:,.0f}", f"{lev['cartpole_steps_per_s']:,.0f}",
              f"{x['ratio_to_cartpole']:.3f}"] for x in lev["rows"]]))
        out.append("## Issue 13 workloads: " + dr["workload"] + "\n\n" + _table(
            ["integrator", "wall s (median)", "x real time", "vs HHT", "peak CD1 / CD2 / ES (kN)", "impacts > 10 kN"],
            [[x["integrator"], f"{x['median_wall_s']:.3f}", f"{x['realtime_factor']:.2f}x", f"{x['speedup_vs_hht']:.2f}x",
              _kn(x["peak_force_n"]), " / ".join(str(v) for v in x["impacts_over_10kn"].values())] for x in dr["rows"]]))
    mo = r.get("modal_scale", {})
    if "rows" in mo:
        out.append("## Damped modal analysis at scale: " + mo["workload"] + "\n\n" + _table(
            ["elements", "states", "modes", "Rotor.modal s (median)", "SciPy ARPACK shift-invert s", "speed vs SciPy",
             "worst relative frequency difference"],
            [[x["elements"], x["states"], x["modes"], f"{x['median_s']:.3f}", f"{x['scipy_sparse_shift_invert_s']:.3f}",
              f"{x['speedup_vs_scipy']:.2f}x", f"{x['worst_relative_frequency_difference']:.1e} ({x['modes_compared']} modes)"]
             for x in mo["rows"]]))
    if r["targets"]:
        out.append("## Targets\n\n" + _table(["target", "measured", "required", "met"],
                                             [[t["name"], f"{t['measured']:.4g} {t['unit']}", f"{t['comparison']} {t['target']:g}",
                                               "yes" if t["met"] else "NO"] for t in r["targets"]]))
    out.append(f"Total bench wall time: {r['total_wall_s']:.1f} s")
    return "\n\n".join(out)
