"""The benchmark suite (``rotor-gym bench [--json]``): every figure and the baseline it is
compared with are measured in the same run, each timing in a fresh subprocess with its thread
count fixed (``RAYON_NUM_THREADS`` and the BLAS thread variables).

Sections (names for ``--skip``):

``env``
    Env-steps/s of ``RotorDrop-v0`` in residual mode with zero actions (the LQR baseline in
    charge): the single env through ``gymnasium.make`` and ``gymnasium.make_vec`` for each
    ``--sizes`` at each ``--threads``, the median of ``--repeats`` windows of at least
    ``--min-time`` s and ``min_steps`` vector steps after a warm-up; plus the ratio to the
    lowest thread count per size. Two workloads:

    * ``levitated`` (every row): ``reset(options={"power_loss_s": 0, "unbalance_gmm": 0})``,
      so power never goes off and the LQR holds the rotor clear of the TDBs from the first step
      (with the default unbalance range a few % of the sampled envs rub the TDBs even powered),
      and no truncation inside the windows: each env-step is one 1 ms control period out of
      contact, the same for every batch size and the case of the FLOP count. (A drop reset
      simulates 30–210 ms with contact, ~0.1 s of wall time per env: 1024 of them would not fit
      the time budget.)
    * ``episodes`` (single env only): the registered defaults — 300-step episodes, each reset
      simulating the settle and a 20–200 ms drop — inside the timed windows.

``drop``
    The paper drop (levitated at 50 Hz, power cut, 0.5 s) on one core: real-time factor
    simulated / wall time of the reduced model (code default and faster configurations; median
    of ``drop_repeats``) and of the full-order model (one run), and per reduced configuration
    the largest relative deviation of the per-TDB peak force from the full model of this run.

``numpy``
    ``rotor_gym.crosscheck.compare_timing`` on the first ``numpy_window_s`` of the same drop:
    NumPy/SciPy and Rust wall time per simulated second on the identical window and model.

``memory``
    Accounted heap (``EnvBatch.heap_bytes()``) and measured RSS (``VmRSS``) per env and per
    model, from fresh processes: a bare ``import rotor_gym``, ``make_vec`` with N = 1 and with
    N = ``memory_envs``, each after a levitated reset and a few steps.

``flops``
    Analytical FLOP count (2 per multiply-add; dense kernels plus vector updates) of one
    env-step out of contact — HHT-α substeps, or the exact free-flight period map when the core
    has it — times the measured env-steps/s, against NumPy's float64 matmul GFLOP/s on the same
    threads (the machine peak).

Also: the machine (CPU, cores, load average at start and end, versions, date), the targets with
``met`` flags, and the suite's total wall time.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from typing import Any, Callable

SECTIONS = ("env", "drop", "numpy", "memory", "flops")

#: The issue's targets.
REALTIME_TARGET = 100.0  # reduced-model paper drop, x faster than real time (README)
PEAK_FORCE_TOLERANCE = 0.02  # reduced vs full model, relative, every TDB
NUMPY_SPEEDUP_TARGET = 300.0  # Rust vs the NumPy/SciPy re-implementation
MEMORY_TARGET_BYTES = 16 * 1024  # per env
THROUGHPUT_TARGET = 500_000.0  # env-steps/s of make_vec(THROUGHPUT_TARGET_ENVS) on 2 threads
THROUGHPUT_TARGET_ENVS = 256
THREAD_SCALING_TARGET = 1.8  # 2 threads vs 1 at THROUGHPUT_TARGET_ENVS

#: The paper drop scenario.
DROP_ROTOR = "paper"
DROP_SPEED_HZ = 50.0

#: Reduced-model configurations of the drop section, timed against the full model.
REDUCED_CONFIGS = (
    {"label": "reduced, code default", "modes": None, "substeps": None,
     "validation": "the code default: 32 modes / 10 substeps (docs/convergence.md)"},
    {"label": "reduced, 32 modes / 5 substeps", "modes": 32, "substeps": 5,
     "validation": "validated in docs/convergence.md: peaks within 0.04 % of the full model at 1e-11 m, "
                   "0/16 early stops at 150 Hz / 500 g mm"},
    {"label": "reduced, 16 modes / 5 substeps", "modes": 16, "substeps": 5,
     "validation": "not in the convergence study (16 modes / 10 substeps is: peaks within 0.1 %)"},
)
FULL_CONFIG = {"label": "full-order, default tolerance", "tolerance": None,
               "validation": "the baseline of the peak-force deviations (tolerance: core default, 1e-9 m)"}

#: Reset options of the levitated workload, per env id.
LEVITATED_RESET = {"RotorDrop-v0": {"power_loss_s": 0.0, "unbalance_gmm": 0.0}, "RotorLevitate-v0": {"unbalance_gmm": 0.0}}
NO_TRUNCATION = 10**9

_THREAD_VARIABLES = ("RAYON_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


@dataclass(frozen=True)
class Settings:
    """What the suite runs; ``Settings()`` is the default run, :meth:`quick_run` the smoke test."""

    env_id: str = "RotorDrop-v0"
    sizes: tuple[int, ...] = (1, 16, 64, 256, 1024)
    threads: tuple[int, ...] = (1, 2)
    repeats: int = 3
    min_time: float = 0.5  # s per window
    min_steps: int = 3  # vector steps per window
    big_batch: int = 1024  # from this num_envs on, at most big_batch_repeats windows
    big_batch_repeats: int = 2
    episode_min_time: float = 1.5  # s per window of the episodes workload
    episode_sizes: tuple[int, ...] = (64,)  # make_vec sizes also run on the episodes workload
    episode_vector_steps: int = 601  # two 300-step episodes plus their NEXT_STEP autoreset steps
    drop_duration: float = 0.5
    drop_repeats: int = 3
    numpy_window: float = 0.03
    numpy_repeats: int = 3
    memory_envs: int = 256
    memory_steps: int = 5
    flops_envs: int = 256
    matmul_size: int = 1024
    matmul_repeats: int = 10
    quick: bool = False

    @classmethod
    def quick_run(cls, **overrides: Any) -> "Settings":
        """A smoke version of every section (seconds, not minutes; the figures are not meaningful)."""
        base = dict(sizes=(1, 4), repeats=1, min_time=0.05, min_steps=2, big_batch_repeats=1, episode_min_time=0.1,
                    episode_sizes=(4,), episode_vector_steps=3,
                    drop_duration=0.02, drop_repeats=1, numpy_window=0.003, numpy_repeats=1, memory_envs=32,
                    memory_steps=2, flops_envs=4, matmul_size=256, matmul_repeats=3, quick=True)
        return cls(**{**base, **overrides})

    def repeats_for(self, num_envs: int) -> int:
        return min(self.repeats, self.big_batch_repeats) if num_envs >= self.big_batch else self.repeats


# ----------------------------------------------------------------------------- subprocess workers
# Each reads a JSON spec from argv[1] and prints one JSON document as its last stdout line.

_ENV_WORKER = r"""
import json, sys, time
import numpy as np, gymnasium as gym, rotor_gym
spec = json.loads(sys.argv[1])
n, vector = spec["num_envs"], spec["kind"] == "vector"
kwargs = {"action_mode": "residual", **spec["env_kwargs"]}
if spec["max_episode_steps"] is not None:
    kwargs["max_episode_steps"] = spec["max_episode_steps"]
env = gym.make_vec(spec["env_id"], num_envs=n, **kwargs) if vector else gym.make(spec["env_id"], **kwargs)
zero = np.zeros(env.action_space.shape, np.float32)
clock = {"t": None, "simulated": 0.0}
def account(info):  # simulated seconds: time_s restarts at a reset (elapsed_steps 0)
    t, fresh = np.asarray(info["time_s"], float), np.asarray(info["elapsed_steps"]) == 0
    clock["simulated"] += float(np.where(fresh, t, t - (clock["t"] if clock["t"] is not None else t)).sum())
    clock["t"] = t
account(env.reset(seed=0, options=spec["reset_options"])[1])
def step():
    _, _, terminated, truncated, info = env.step(zero)
    account(info)
    if not vector and (terminated or truncated):
        account(env.reset()[1])
for _ in range(spec["warmup_steps"]):
    step()
windows = []
for _ in range(spec["repeats"]):
    steps, simulated, started = 0, clock["simulated"], time.perf_counter()
    while True:
        step()
        steps += 1
        wall = time.perf_counter() - started
        if wall >= spec["min_time"] and steps >= spec["min_steps"]:
            break
    windows.append({"env_steps": steps * n, "wall_s": wall, "simulated_s": clock["simulated"] - simulated})
print(json.dumps(windows))
"""

_DROP_WORKER = r"""
import json, sys
from rotor_gym import Rotor, drop
spec = json.loads(sys.argv[1])
rotor = Rotor.preset(spec["rotor"])
print(json.dumps([[drop(rotor, spec["speed_hz"], 0.0, 0.0, spec["duration"], run["model"], modes=run.get("modes"),
                        substeps=run.get("substeps"), tolerance=run.get("tolerance")).to_dict()
                   for _ in range(run["repeats"])] for run in spec["runs"]]))
"""

_NUMPY_WORKER = r"""
import json, sys
from rotor_gym import Rotor
from rotor_gym.crosscheck import compare_timing
spec = json.loads(sys.argv[1])
rotor = Rotor.preset(spec["rotor"])
print(json.dumps([compare_timing(rotor, spec["speed_hz"], 0.0, 0.0, spec["window_s"]) for _ in range(spec["repeats"])]))
"""

_MEMORY_WORKER = r"""
import json, sys
import numpy as np, gymnasium as gym, rotor_gym
def rss_kib():
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS:"))
spec = json.loads(sys.argv[1])
out = {}
if spec["num_envs"]:
    env = gym.make_vec(spec["env_id"], num_envs=spec["num_envs"], action_mode="residual",
                       max_episode_steps=spec["max_episode_steps"])
    out["heap_at_construction"] = env._batch.heap_bytes()
    env.reset(seed=0, options=spec["reset_options"])
    zero = np.zeros(env.action_space.shape, np.float32)
    for _ in range(spec["steps"]):
        env.step(zero)
    out["heap"] = env._batch.heap_bytes()
out["rss_kib"] = rss_kib()
print(json.dumps(out))
"""

_MATMUL_WORKER = r"""
import json, sys, time
import numpy as np
spec = json.loads(sys.argv[1])
n = spec["size"]
a, b = np.random.default_rng(0).standard_normal((2, n, n))
a @ b
rates = []
for _ in range(spec["repeats"]):
    started = time.perf_counter()
    a @ b
    rates.append(2.0 * n ** 3 / (time.perf_counter() - started) / 1e9)
print(json.dumps(rates))
"""


def run_worker(script: str, spec: dict[str, Any], threads: int = 1) -> Any:
    """Runs a worker script in a fresh interpreter with ``threads`` rayon and BLAS threads."""
    env = {**os.environ, **{name: str(threads) for name in _THREAD_VARIABLES}}
    proc = subprocess.run([sys.executable, "-c", script, json.dumps(spec)], capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        raise RuntimeError(f"bench worker failed (exit {proc.returncode}, spec {spec}):\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _median(values: list[float]) -> float:
    return float(statistics.median(values))


# ----------------------------------------------------------------------------- machine


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            return next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), platform.processor())
    except OSError:
        return platform.processor() or platform.machine()


def _physical_cores() -> int | None:
    try:
        with open("/proc/cpuinfo") as f:
            text = f.read()
    except OSError:
        return None
    cores, physical = set(), "0"
    for line in text.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "physical id":
            physical = value.strip()
        elif key.strip() == "core id":
            cores.add((physical, value.strip()))
    return len(cores) or None


def _git_commit() -> str | None:
    here = os.path.dirname(os.path.abspath(__file__))
    try:
        commit = subprocess.run(["git", "-C", here, "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "-C", here, "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    if commit.returncode != 0:
        return None
    return commit.stdout.strip() + (" (with uncommitted changes)" if dirty.stdout.strip() else "")


def machine_info() -> dict[str, Any]:
    """The machine and software (call at the start; :func:`run_suite` adds the end load)."""
    import gymnasium
    import numpy
    import scipy

    import rotor_gym

    return {
        "cpu": _cpu_model(),
        "physical_cores": _physical_cores(),
        "logical_cpus": os.cpu_count(),
        "usable_cpus": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "load_average_start": list(os.getloadavg()),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "gymnasium": gymnasium.__version__,
        "rotor_gym": rotor_gym.__version__,
        "git_commit": _git_commit(),
        "platform": platform.platform(),
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }


# ----------------------------------------------------------------------------- env throughput


def env_throughput(s: Settings, kind: str, num_envs: int, threads: int, workload: str = "levitated",
                   env_kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """Env-steps/s (median of the windows) of the single env (``kind="single"``, through
    ``gymnasium.make``) or of ``make_vec`` (``kind="vector"``) on ``workload``."""
    levitated = workload == "levitated"
    n = num_envs if kind == "vector" else 1
    # A vector batch on the episodes workload runs whole episodes (all envs reset together): one
    # window of episode_vector_steps, so that resets and levitated stretches are both in it.
    vector_episodes = kind == "vector" and not levitated
    repeats = 1 if vector_episodes else s.repeats_for(n)
    min_steps = s.episode_vector_steps if vector_episodes else s.min_steps
    spec = {"env_id": s.env_id, "kind": kind, "num_envs": n, "env_kwargs": env_kwargs or {},
            "max_episode_steps": NO_TRUNCATION if levitated else None,
            "reset_options": LEVITATED_RESET[s.env_id] if levitated else None,
            "warmup_steps": 0 if vector_episodes else 5 if n <= 64 else 1, "repeats": repeats,
            "min_time": s.min_time if levitated else 0.0 if vector_episodes else s.episode_min_time, "min_steps": min_steps}
    windows = run_worker(_ENV_WORKER, spec, threads)
    rates = [w["env_steps"] / w["wall_s"] for w in windows]
    steps = sum(w["env_steps"] for w in windows)
    return {"kind": kind, "workload": workload, "num_envs": n, "threads": threads, "env_kwargs": env_kwargs or {},
            "repeats": repeats, "window_min_s": spec["min_time"], "window_min_vector_steps": min_steps,
            "median_steps_per_s": _median(rates), "rates": rates, "env_steps": steps,
            "simulated_s_per_env_step": sum(w["simulated_s"] for w in windows) / steps}


def thread_scaling(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per batch size, each thread count's rate against the lowest thread count's."""
    by_size: dict[tuple[str, int], dict[int, float]] = {}
    for r in rows:
        if r["kind"] == "vector":
            by_size.setdefault((r["workload"], r["num_envs"]), {})[r["threads"]] = r["median_steps_per_s"]
    out = []
    for (workload, n), rates in by_size.items():
        base = min(rates)
        for t, rate in sorted(rates.items()):
            if t != base:
                out.append({"workload": workload, "num_envs": n, "threads": t, "steps_per_s": rate,
                            "baseline": {"threads": base, "steps_per_s": rates[base]}, "ratio": rate / rates[base]})
    return out


def env_section(s: Settings) -> dict[str, Any]:
    rows = [env_throughput(s, "single", 1, min(s.threads), "levitated"),
            env_throughput(s, "single", 1, min(s.threads), "episodes")]
    rows += [env_throughput(s, "vector", n, t) for n in s.sizes for t in s.threads]
    rows += [env_throughput(s, "vector", n, t, "episodes") for n in s.episode_sizes for t in s.threads]
    return {"env_id": s.env_id, "action_mode": "residual", "actions": "zero",
            "workloads": {"levitated": f"reset(options={json.dumps(LEVITATED_RESET[s.env_id])}), no truncation in the "
                                       "windows: power on, no unbalance (RotorDrop-v0: levitated from the first step, every "
                                       "env-step a 1 ms control period out of contact; RotorLevitate-v0: the lift off the "
                                       "TDBs comes first)",
                          "episodes": "registered defaults: 300-step episodes, resets (settle + 20-200 ms drop) "
                                      "inside the windows; make_vec: one window of two whole episodes of every env "
                                      "(episode_vector_steps vector steps, autoresets included)"},
            "rows": rows, "thread_scaling": thread_scaling(rows)}


# ----------------------------------------------------------------------------- drop real-time factor


def _peak_forces(result: dict[str, Any]) -> dict[str, float]:
    return {name: t["peak_force_n"] for name, t in result["tdb"].items()}


def _drop_run(config: dict[str, Any], model: str, results: list[dict[str, Any]]) -> dict[str, Any]:
    walls = [r["wall_time_s"] for r in results]
    first = results[0]
    wall = _median(walls)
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


# ----------------------------------------------------------------------------- NumPy cross-check


def _simulation_default(name: str) -> Any:
    """A default argument of :class:`rotor_gym.Simulation` (the crosscheck's Rust side uses them)."""
    from rotor_gym.simulation import Simulation

    return inspect.signature(Simulation).parameters[name].default


def numpy_section(s: Settings) -> dict[str, Any]:
    """Rust against the NumPy/SciPy re-implementation on the first ``numpy_window`` s of the drop."""
    spec = {"rotor": DROP_ROTOR, "speed_hz": DROP_SPEED_HZ, "window_s": s.numpy_window, "repeats": s.numpy_repeats}
    runs = run_worker(_NUMPY_WORKER, spec, threads=1)
    numpy_s, rust_s = _median([r["numpy_s"] for r in runs]), _median([r["rust_s"] for r in runs])
    simulated = runs[0]["periods"] * _simulation_default("control_period")
    speedup = numpy_s / rust_s
    return {"scenario": f"{DROP_ROTOR} drop at {DROP_SPEED_HZ:g} Hz, first {s.numpy_window * 1e3:g} ms after the power cut",
            "model": "reduced, code default (32 modes / 10 substeps)", "threads": 1, "repeats": len(runs),
            "periods": runs[0]["periods"], "steps": runs[0]["steps"], "simulated_s": simulated,
            "numpy_wall_s": [r["numpy_s"] for r in runs], "rust_wall_s": [r["rust_s"] for r in runs],
            "numpy_s_per_simulated_s": numpy_s / simulated, "rust_s_per_simulated_s": rust_s / simulated,
            "numpy_us_per_step": 1e6 * numpy_s / runs[0]["steps"], "rust_us_per_step": 1e6 * rust_s / runs[0]["steps"],
            "rust_speedup_vs_numpy": speedup, "baseline": "rotor_gym.crosscheck (NumPy/SciPy), identical window and model",
            "target": NUMPY_SPEEDUP_TARGET, "met": speedup >= NUMPY_SPEEDUP_TARGET,
            "max_tdb_displacement_difference_m": max(r["max_tdb_displacement_difference_m"] for r in runs)}


# ----------------------------------------------------------------------------- memory


def memory_section(s: Settings) -> dict[str, Any]:
    """Accounted heap and measured RSS per env (slope between N = 1 and N = memory_envs) and per
    model (the first env above a bare ``import rotor_gym``, less one env's share)."""
    big = max(2, s.memory_envs)
    spec = {"env_id": s.env_id, "max_episode_steps": NO_TRUNCATION, "reset_options": LEVITATED_RESET[s.env_id],
            "steps": s.memory_steps}
    bare, one, many = (run_worker(_MEMORY_WORKER, {**spec, "num_envs": n}, threads=1) for n in (0, 1, big))
    per_env_rss = (many["rss_kib"] - one["rss_kib"]) * 1024 / (big - 1)
    per_model_rss = (one["rss_kib"] - bare["rss_kib"]) * 1024 - per_env_rss
    heap = many["heap"]
    return {"workload": f"make_vec, levitated reset, {s.memory_steps} steps, 1 thread", "num_envs": [1, big],
            "accounted": {"per_env_bytes": heap["per_env"], "shared_bytes": heap["shared"],
                          "per_env_bytes_at_construction": many["heap_at_construction"]["per_env"],
                          "source": "EnvBatch.heap_bytes() after the steps: matrix and vector payloads, no allocator overhead"},
            "measured_rss": {"bare_import_kib": bare["rss_kib"], "one_env_kib": one["rss_kib"], f"{big}_envs_kib": many["rss_kib"],
                             "per_env_bytes": per_env_rss, "per_model_bytes": per_model_rss,
                             "source": f"VmRSS: per env (RSS(N={big}) - RSS(N=1)) / {big - 1}; per model RSS(N=1) - "
                                       "RSS(bare import rotor_gym) - one env, i.e. everything building the first env "
                                       "leaves resident, not only model data (e.g. freed build buffers the allocator keeps)"},
            "target_per_env_bytes": MEMORY_TARGET_BYTES,
            "met": {"accounted": heap["per_env"] <= MEMORY_TARGET_BYTES, "measured_rss": per_env_rss <= MEMORY_TARGET_BYTES}}


# ----------------------------------------------------------------------------- FLOPs


@dataclass(frozen=True)
class ModelDims:
    """Sizes that set the cost of one env-step (reduced model of the env)."""

    n: int  # generalised coordinates (rows of M)
    n_local: int  # local physical DoFs (rows of P)
    n_nl: int  # nonlinear local DoFs (rows of P_n: TDB x, y)
    n_tdb_dofs: int  # 2 per TDB
    n_currents: int  # AMB current channels
    n_sensors: int  # sensor channels
    n_controller: int  # state of the baseline controller
    substeps: int  # HHT steps per env control period
    control_period_s: float


def env_model_dims(env_id: str) -> ModelDims:
    """The dimensions of the env's reduced model and baseline controller."""
    import gymnasium

    from rotor_gym.envs.config import substeps_for
    from rotor_gym.simulation import Simulation

    env = gymnasium.make(env_id, action_mode="residual").unwrapped
    substeps = substeps_for(env.args.control_period_s)
    sim = Simulation(env.rotor, 0.0, "reduced", modes=env.args.modes, substeps=substeps,
                     control_period=env.args.control_period_s)
    d = sim._sim.model_data()
    ctrl = env.baseline_design.controller_matrices()
    return ModelDims(n=len(d["M"]), n_local=len(d["P"]), n_nl=len(d["nonlinear_rows"]), n_tdb_dofs=2 * len(env.rotor.tdbs),
                     n_currents=len(sim.currents), n_sensors=len(sim.sensors()), n_controller=len(ctrl["a"]),
                     substeps=substeps, control_period_s=env.args.control_period_s)


def hht_step_flops(d: ModelDims) -> dict[str, int]:
    """One HHT-α step out of contact (``Hht::step`` in rust/rotor-core/src/sim/hht.rs, error
    estimate off as for the reduced model, then ``Simulation::refresh_tdb_forces``)."""
    n = d.n
    return {
        "M q_pred (rhs)": 2 * n * n,
        "D (kw q_pred - v_pred) (rhs)": 2 * n * n,
        "P^T f_local (rhs)": 2 * d.n_local * n,
        "S^-1 rhs (q0)": 2 * n * n,
        "P_n q_pred, P_n v_pred, P_n q0": 3 * 2 * d.n_nl * n,
        "Z F (q1 += c Z F, also with F = 0)": 2 * n * d.n_nl,
        "M a1 (memory term)": 2 * n * n,
        "TDB refresh: P_tdb q, P_tdb v": 2 * 2 * d.n_tdb_dofs * n,
        "vector updates (10 axpy/scale of length n)": 10 * 2 * n,
    }


def free_flight_period_flops(d: ModelDims, checkpoints: int = 10) -> dict[str, int]:
    """One control period by the exact free-flight map (``FreeFlight::advance`` in
    rust/rotor-core/src/sim/free_flight.rs, then ``Simulation::set_state``, which rebuilds the
    HHT state: ``Hht::initial_state`` and the TDB refresh). Augmented state
    N = 2n + 2 (unbalance phasor) + 1 (constant) + n_currents."""
    n, big = d.n, 2 * d.n + 3 + d.n_currents
    return {
        "Phi z (2n x N)": 2 * 2 * n * big,
        "checkpoint rows ((K-1) n_tdb_dofs x N)": 2 * (checkpoints - 1) * d.n_tdb_dofs * big,
        "P_tdb q, P_tdb q1 (clearance check)": 2 * 2 * d.n_tdb_dofs * n,
        "set_state: P^T f_local": 2 * d.n_local * n,
        "set_state: P_n q, P_n v, P_n^T F": 3 * 2 * d.n_nl * n,
        "set_state: D v, K q, M^-1 memory": 3 * 2 * n * n,
        "set_state: TDB refresh": 2 * 2 * d.n_tdb_dofs * n,
    }


def control_period_flops(d: ModelDims) -> dict[str, int]:
    """Per env-step, either path: the new zero-order hold (``Simulation::set_currents``: force
    jump P^T df and M^-1 P^T df), the sensors and the baseline controller (``LinearController``)."""
    nc, m, p = d.n_controller, d.n_currents, d.n_sensors
    return {
        "set_currents: P^T df, (M^-1 P^T) df": 2 * 2 * d.n_local * d.n,
        "sensors P_s q": 2 * p * d.n,
        "controller output C x + D y": 2 * m * nc + 2 * m * p,
        "controller update A x + B_y y + B_u u": 2 * nc * nc + 2 * nc * p + 2 * nc * m,
    }


def env_step_flops(d: ModelDims, path: str) -> int:
    """FLOPs of one env-step (one control period) out of contact on ``path`` ('hht': ``substeps``
    HHT steps; 'free_flight': the period map)."""
    if path == "hht":
        integration = d.substeps * sum(hht_step_flops(d).values())
    elif path == "free_flight":
        integration = sum(free_flight_period_flops(d).values())
    else:
        raise ValueError(f"path: expected 'hht' or 'free_flight', got {path!r}")
    return integration + sum(control_period_flops(d).values())


def free_flight_available() -> bool:
    """Whether the env integrates free-flight periods with the exact map (default on when the
    core and the env arguments have it)."""
    from rotor_gym import _core
    from rotor_gym.envs.config import EnvArgs

    field = {f.name: f for f in dataclasses.fields(EnvArgs)}.get("exact_free_flight")
    return field is not None and field.default is True and hasattr(_core.Simulation, "free_periods")


def matmul_peak(s: Settings, threads: int) -> dict[str, Any]:
    """NumPy float64 matmul GFLOP/s on ``threads`` BLAS threads (best and median of the repeats)."""
    rates = run_worker(_MATMUL_WORKER, {"size": s.matmul_size, "repeats": s.matmul_repeats}, threads)
    return {"threads": threads, "matmul_size": s.matmul_size, "repeats": len(rates),
            "best_gflops": max(rates), "median_gflops": _median(rates)}


def flops_section(s: Settings, env_rows: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """FLOP counts per env-step and achieved GFLOP/s against the matmul peak. The levitated env
    rates of the ``env`` section are reused when it ran; the HHT path is measured separately
    (``exact_free_flight=False``) when the free-flight map is the default."""
    dims = env_model_dims(s.env_id)
    paths = ["free_flight", "hht"] if free_flight_available() else ["hht"]
    peaks = {t: matmul_peak(s, t) for t in s.threads}
    cases = [("single", 1, min(s.threads))] + [("vector", s.flops_envs, t) for t in s.threads]
    achieved = []
    for path in paths:
        kwargs = {} if path == paths[0] else {"exact_free_flight": False}
        flops = env_step_flops(dims, path)
        for kind, n, t in cases:
            row = next((r for r in env_rows or [] if not kwargs and r["workload"] == "levitated"
                        and (r["kind"], r["num_envs"], r["threads"]) == (kind, n, t)), None)
            rate = (row or env_throughput(s, kind, n, t, "levitated", kwargs))["median_steps_per_s"]
            gflops = flops * rate / 1e9
            achieved.append({"path": path, "kind": kind, "num_envs": n, "threads": t, "env_steps_per_s": rate,
                             "flops_per_env_step": flops, "gflops": gflops, "peak_gflops": peaks[t]["best_gflops"],
                             "fraction_of_peak": gflops / peaks[t]["best_gflops"],
                             "rate_from": "env section" if row else "measured here"})
    counts = {"hht_step": hht_step_flops(dims), "control_period": control_period_flops(dims)}
    if "free_flight" in paths:
        counts["free_flight_period"] = free_flight_period_flops(dims)
    return {"dims": dataclasses.asdict(dims), "default_path": paths[0],
            "convention": "2 FLOPs per multiply-add; dense mat-vec products plus vector updates, out of contact "
                          "(contact steps add the Newton iteration)",
            "counts": {k: {**v, "total": sum(v.values())} for k, v in counts.items()},
            "per_env_step": {p: env_step_flops(dims, p) for p in paths},
            "hht_step_total": sum(hht_step_flops(dims).values()),
            "peak": list(peaks.values()), "peak_baseline": "NumPy float64 matmul, best of the repeats, same thread count",
            "achieved": achieved}


# ----------------------------------------------------------------------------- suite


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
    if "rust_speedup_vs_numpy" in results.get("numpy_crosscheck", {}):
        add("Rust speed vs NumPy/SciPy", results["numpy_crosscheck"]["rust_speedup_vs_numpy"], ">=", NUMPY_SPEEDUP_TARGET, "x")
    if "accounted" in results.get("memory", {}):
        m = results["memory"]
        add("memory per env, accounted heap", m["accounted"]["per_env_bytes"] / 1024, "<=", MEMORY_TARGET_BYTES / 1024, "KiB")
        add("memory per env, measured RSS", m["measured_rss"]["per_env_bytes"] / 1024, "<=", MEMORY_TARGET_BYTES / 1024, "KiB")
    return out


def run_suite(s: Settings, skip: tuple[str, ...] = (), progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Every section not in ``skip``; returns the JSON document."""
    started = time.perf_counter()
    say = progress or (lambda _msg: None)
    results: dict[str, Any] = {"bench": {"settings": dataclasses.asdict(s), "skipped": list(skip)},
                               "machine": machine_info()}
    sections: list[tuple[str, str, Callable[[], dict[str, Any]]]] = [
        ("env", "env_throughput", lambda: env_section(s)),
        ("drop", "drop_realtime", lambda: drop_section(s)),
        ("numpy", "numpy_crosscheck", lambda: numpy_section(s)),
        ("memory", "memory", lambda: memory_section(s)),
        ("flops", "flops", lambda: flops_section(s, results.get("env_throughput", {}).get("rows"))),
    ]
    for name, key, measure in sections:
        if name in skip:
            results[key] = {"skipped": True}
            continue
        say(f"bench: {name} ...")
        t0 = time.perf_counter()
        results[key] = {**measure(), "section_wall_s": time.perf_counter() - t0}
    results["targets"] = targets(results)
    results["machine"]["load_average_end"] = list(os.getloadavg())
    results["total_wall_s"] = time.perf_counter() - started
    return results


# ----------------------------------------------------------------------------- tables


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
        a, s = mem["accounted"], mem["measured_rss"]
        out.append("## Memory (" + mem["workload"] + ")\n\n" + _table(
            ["figure", "per env", "per model (shared)", f"target per env <= {MEMORY_TARGET_BYTES / 1024:g} KiB"],
            [["accounted heap (EnvBatch.heap_bytes)", f"{a['per_env_bytes'] / 1024:.1f} KiB "
              f"({a['per_env_bytes_at_construction'] / 1024:.1f} KiB at construction)", f"{a['shared_bytes'] / 1024:.1f} KiB",
              "met" if mem["met"]["accounted"] else "not met"],
             [f"measured RSS (N = {mem['num_envs'][0]} vs {mem['num_envs'][1]})", f"{s['per_env_bytes'] / 1024:.1f} KiB",
              f"{s['per_model_bytes'] / 1024:.0f} KiB", "met" if mem["met"]["measured_rss"] else "not met"]]))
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
    if r["targets"]:
        out.append("## Targets\n\n" + _table(["target", "measured", "required", "met"],
                                             [[t["name"], f"{t['measured']:.4g} {t['unit']}", f"{t['comparison']} {t['target']:g}",
                                               "yes" if t["met"] else "NO"] for t in r["targets"]]))
    out.append(f"Total bench wall time: {r['total_wall_s']:.1f} s")
    return "\n\n".join(out)


# ----------------------------------------------------------------------------- command line


def add_parser(sub: Any) -> None:
    p = sub.add_parser("bench", help="benchmark suite: env throughput, drop real-time factor, NumPy ratio, memory, FLOPs",
                       description="Measures, in one run: env-steps/s (single env and make_vec per --sizes and "
                                   "--threads), the paper drop's real-time factor (reduced and full model, peak-force "
                                   "accuracy), Rust vs the NumPy/SciPy cross-check, memory per env and per model, "
                                   "FLOPs per env-step and GFLOP/s vs NumPy matmul. Each timing in a fresh process.")
    p.add_argument("--env", default="RotorDrop-v0", choices=sorted(LEVITATED_RESET))
    p.add_argument("--sizes", default=None, help="comma-separated num_envs values (default 1,16,64,256,1024)")
    p.add_argument("--threads", default=None, help="comma-separated thread counts (default 1,2)")
    p.add_argument("--repeats", type=int, default=None, help="timed windows per env figure (default 3; 2 from 1024 envs)")
    p.add_argument("--min-time", type=float, default=None, help="seconds per env window (default 0.5)")
    p.add_argument("--quick", action="store_true", help="a smoke run of every section in seconds (figures not meaningful)")
    p.add_argument("--skip", default="", help=f"comma-separated sections to skip: {','.join(SECTIONS)}")
    p.add_argument("--json", action="store_true", help="print one JSON document instead of the tables")
    p.set_defaults(func=run)


def _ints(text: str, name: str) -> tuple[int, ...]:
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"{name}: expected comma-separated positive integers, got {text!r}") from None
    if not values or min(values) < 1:
        raise ValueError(f"{name}: expected comma-separated positive integers, got {text!r}")
    return values


def settings_from(args: Any) -> Settings:
    overrides: dict[str, Any] = {"env_id": args.env}
    if args.sizes is not None:
        overrides["sizes"] = _ints(args.sizes, "--sizes")
    if args.threads is not None:
        overrides["threads"] = _ints(args.threads, "--threads")
    if args.repeats is not None:
        if args.repeats < 1:
            raise ValueError(f"--repeats: expected >= 1, got {args.repeats}")
        overrides["repeats"] = args.repeats
    if args.min_time is not None:
        if not (math.isfinite(args.min_time) and args.min_time > 0):
            raise ValueError(f"--min-time: expected a positive number of seconds, got {args.min_time}")
        overrides["min_time"] = args.min_time
    return Settings.quick_run(**overrides) if args.quick else Settings(**overrides)


def _skipped(text: str) -> tuple[str, ...]:
    names = tuple(x.strip() for x in text.split(",") if x.strip())
    unknown = [x for x in names if x not in SECTIONS]
    if unknown:
        raise ValueError(f"--skip: unknown sections {unknown}; expected some of {','.join(SECTIONS)}")
    return names


def run(args: Any) -> int:
    results = run_suite(settings_from(args), _skipped(args.skip), progress=lambda msg: print(msg, file=sys.stderr))
    print(json.dumps(results, indent=2, allow_nan=False) if args.json else format_tables(results))
    return 0
