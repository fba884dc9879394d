#!/usr/bin/env python3
"""Speed-up from 1 to 2 Ray workers on this machine (docs/scale-out.md): the distributed sweep
and a Tune run, each against its baseline in the same run, repeats interleaved, medians.

    python docs/scale-out/bench.py --repeats 3 --json docs/scale-out/bench.json

Sweep: ``--speeds``x``--phases`` paper dropdown cases (1 s each) timed as one
``ray_sweep.dropdown_batch`` call on a local Ray cluster (``ray.cluster_utils.Cluster``) of 1
and of 2 simulated nodes with one CPU each (cluster started and workers warmed up outside the
timing; the Ray start-up is reported apart), against the local ``dropdown.dropdown_batch`` with
``RAYON_NUM_THREADS`` = 1 and 2. Tune: ``agents/tune.py`` with ``--tune-trials`` PPO seeds
(FIFO, so that every trial runs to the end) on a local Ray of 1 and of 2 CPUs: its
``tuner.fit`` wall time and the whole command's. Every measurement runs in a fresh process.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
THREADS = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def cases(speeds: int, phases: int) -> list[dict[str, float]]:
    from rotor_gym.dropdown import sweep_cases

    return sweep_cases([50.0, 100.0, 150.0][:speeds], phases, 500.0)


def child_sweep(mode: str, n: int, speeds: int, phases: int) -> dict[str, float]:
    """In a fresh process: one timed sweep (local with n threads, or ray with n nodes)."""
    from rotor_gym import Rotor

    rotor = Rotor.preset("paper")
    cs = cases(speeds, phases)
    if mode == "local":
        from rotor_gym.dropdown import dropdown_batch

        dropdown_batch(rotor, [{"speed_hz": 50.0, "unbalance_gmm": 0.0, "phase_deg": 0.0}] * n, duration=0.51)  # warm-up
        t = time.perf_counter()
        dropdown_batch(rotor, cs, duration=1.0)
        return {"sweep_s": time.perf_counter() - t}
    import ray
    from ray.cluster_utils import Cluster

    from rotor_gym import ray_sweep

    t0 = time.perf_counter()
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
    for _ in range(n - 1):
        cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    ray.init(address=cluster.address, log_to_driver=False)
    startup = time.perf_counter() - t0
    try:
        warm = [{"speed_hz": 50.0, "unbalance_gmm": 0.0, "phase_deg": 0.0}] * n
        ray_sweep.dropdown_batch("paper", warm, duration=0.51, keep_traces=False)  # starts the workers
        t = time.perf_counter()
        ray_sweep.dropdown_batch("paper", cs, duration=1.0, keep_traces=False, rotor=rotor)
        return {"sweep_s": time.perf_counter() - t, "ray_startup_s": startup}
    finally:
        ray.shutdown()
        cluster.shutdown()


def _spin(n: int) -> None:
    x = 0
    for i in range(n):
        x += i * i


def calibrate(n: int = 6_000_000) -> float:
    """What this machine gives from 1 to 2 busy processes right now (its other load included):
    the same pure-Python loop in 1 process, then in 2 at once; throughput ratio (2.0 = two idle
    cores). The ceiling of any 1 -> 2 worker speed-up measured in the same repeat."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    times = {}
    for k in (1, 2):
        procs = [ctx.Process(target=_spin, args=(n,)) for _ in range(k)]
        t = time.perf_counter()
        for pr in procs:
            pr.start()
        for pr in procs:
            pr.join()
        times[k] = time.perf_counter() - t
    return 2 * times[1] / times[2]


def run_child(args: list[str], env: dict[str, str]) -> dict[str, float]:
    out = subprocess.run([sys.executable, __file__, "--child", *args], check=True, capture_output=True, text=True,
                         env={**os.environ, **THREADS, **env}, cwd=ROOT)
    return json.loads(out.stdout.strip().splitlines()[-1])


def tune_run(cpus: int, trials: int, timesteps: int) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        argv = [sys.executable, str(ROOT / "agents" / "tune.py"), "--seeds", ",".join(str(s) for s in range(trials)),
                "--timesteps", str(timesteps), "--eval-freq", str(timesteps), "--eval-episodes", "2", "--n-envs", "8",
                "-H", "n_steps=256", "--scheduler", "fifo", "--num-cpus", str(cpus), "--storage", tmp, "--name", "b"]
        t = time.perf_counter()
        subprocess.run(argv, check=True, capture_output=True, text=True, env={**os.environ, **THREADS}, cwd=ROOT)
        total = time.perf_counter() - t
        summary = json.loads((Path(tmp) / "b" / "summary.json").read_text())
    sps = [r["steps_per_s"] for r in summary["trials"]]
    return {"fit_s": summary["wall_time_s"], "command_s": total, "trial_steps_per_s_median": statistics.median(sps)}


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--child", nargs=4, metavar=("MODE", "N", "SPEEDS", "PHASES"), default=None)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--speeds", type=int, default=3)
    p.add_argument("--phases", type=int, default=4)
    p.add_argument("--tune-trials", type=int, default=4)
    p.add_argument("--tune-timesteps", type=int, default=4096)
    p.add_argument("--skip-tune", action="store_true")
    p.add_argument("--json", type=Path, default=None)
    a = p.parse_args()
    if a.child:
        mode, n, speeds, phases = a.child[0], int(a.child[1]), int(a.child[2]), int(a.child[3])
        print(json.dumps(child_sweep(mode, n, speeds, phases)))
        return 0
    sweep_args = [str(a.speeds), str(a.phases)]
    configs = {"local 1 thread": (["local", "1"], {"RAYON_NUM_THREADS": "1"}),
               "local 2 threads": (["local", "2"], {"RAYON_NUM_THREADS": "2"}),
               "ray 1 worker": (["ray", "1"], {}), "ray 2 workers": (["ray", "2"], {})}
    load_before = os.getloadavg()
    runs: dict[str, list[dict[str, float]]] = {k: [] for k in configs}
    tune: dict[str, list[dict[str, float]]] = {"tune 1 worker": [], "tune 2 workers": []}
    machine: list[float] = []
    for rep in range(a.repeats):
        machine.append(calibrate())
        print(f"[{rep}] machine 1 -> 2 processes: {machine[-1]:.2f}x", file=sys.stderr)
        for name, (cargs, env) in configs.items():
            runs[name].append(run_child(cargs + sweep_args, env))
            print(f"[{rep}] {name}: {runs[name][-1]}", file=sys.stderr)
        if not a.skip_tune:
            for cpus, name in ((1, "tune 1 worker"), (2, "tune 2 workers")):
                tune[name].append(tune_run(cpus, a.tune_trials, a.tune_timesteps))
                print(f"[{rep}] {name}: {tune[name][-1]}", file=sys.stderr)

    def med(rs: list[dict[str, float]], key: str) -> float:
        return statistics.median(r[key] for r in rs)

    n_cases = a.speeds * a.phases
    report: dict = {"cases": n_cases, "repeats": a.repeats, "cpu_count": os.cpu_count(),
                    "load_average_before_after": [load_before[0], os.getloadavg()[0]],
                    "machine_1_to_2_processes": {"median": statistics.median(machine), "all": machine},
                    "tune_trials": a.tune_trials, "tune_timesteps": a.tune_timesteps, "sweep": {}, "tune": {}}
    for name, rs in runs.items():
        report["sweep"][name] = {"median_s": med(rs, "sweep_s"), "all_s": [r["sweep_s"] for r in rs]}
        if "ray_startup_s" in rs[0]:
            report["sweep"][name]["ray_startup_median_s"] = med(rs, "ray_startup_s")
    s = report["sweep"]
    report["sweep_speedups"] = {
        "ray 1 -> 2 workers": s["ray 1 worker"]["median_s"] / s["ray 2 workers"]["median_s"],
        "local 1 -> 2 threads": s["local 1 thread"]["median_s"] / s["local 2 threads"]["median_s"],
        "ray 2 workers vs local 2 threads": s["local 2 threads"]["median_s"] / s["ray 2 workers"]["median_s"],
        "ray 1 worker vs local 1 thread": s["local 1 thread"]["median_s"] / s["ray 1 worker"]["median_s"],
    }
    if not a.skip_tune:
        for name, rs in tune.items():
            report["tune"][name] = {k: med(rs, k) for k in rs[0]}
            report["tune"][name]["all_fit_s"] = [r["fit_s"] for r in rs]
        t = report["tune"]
        report["tune_speedups"] = {
            "fit 1 -> 2 workers": t["tune 1 worker"]["fit_s"] / t["tune 2 workers"]["fit_s"],
            "command 1 -> 2 workers": t["tune 1 worker"]["command_s"] / t["tune 2 workers"]["command_s"],
            "per-trial steps/s, 2 workers vs 1": (t["tune 2 workers"]["trial_steps_per_s_median"]
                                                  / t["tune 1 worker"]["trial_steps_per_s_median"]),
        }
    text = json.dumps(report, indent=2)
    print(text)
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
