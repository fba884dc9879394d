"""Section ``env``: env-steps/s of the single env and of ``make_vec`` per size and thread count."""

from __future__ import annotations

import json
from typing import Any

from rotor_gym.bench.settings import LEVITATED_RESET, NO_TRUNCATION, Settings
from rotor_gym.bench.workers import median, run_worker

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


def env_throughput(s: Settings, kind: str, num_envs: int, threads: int, workload: str = "levitated",
                   env_kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """Env-steps/s (median of the windows) of the single env (``kind="single"``, through
    ``gymnasium.make``) or of ``make_vec`` (``kind="vector"``) on ``workload``."""
    levitated = workload in ("levitated", ONE_SPEED)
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
            "median_steps_per_s": median(rates), "rates": rates, "env_steps": steps,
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


#: The levitated workload with every env at one speed (shared spin matrices).
ONE_SPEED = "levitated one speed"
ONE_SPEED_HZ = 100.0


def env_section(s: Settings) -> dict[str, Any]:
    rows = [env_throughput(s, "single", 1, min(s.threads), "levitated"),
            env_throughput(s, "single", 1, min(s.threads), "episodes")]
    rows += [env_throughput(s, "vector", n, t) for n in s.sizes for t in s.threads]
    rows += [env_throughput(s, "vector", n, t, ONE_SPEED, {"speed_range_hz": ONE_SPEED_HZ})
             for n in s.one_speed_sizes for t in s.threads]
    rows += [env_throughput(s, "vector", n, t, "episodes") for n in s.episode_sizes for t in s.threads]
    return {"env_id": s.env_id, "action_mode": "residual", "actions": "zero",
            "workloads": {"levitated": f"reset(options={json.dumps(LEVITATED_RESET[s.env_id])}), no truncation in the "
                                       "windows: power on, no unbalance (RotorDrop-v0: levitated from the first step, every "
                                       "env-step a 1 ms control period out of contact; RotorLevitate-v0: the lift off the "
                                       "TDBs comes first)",
                          ONE_SPEED: f"levitated, every env at {ONE_SPEED_HZ:g} Hz (speed_range_hz={ONE_SPEED_HZ:g}): the "
                                     "envs share the spin-dependent matrices and the free-flight map (one copy in cache)",
                          "episodes": "registered defaults: 300-step episodes, resets (settle + 20-200 ms drop) "
                                      "inside the windows; make_vec: one window of two whole episodes of every env "
                                      "(episode_vector_steps vector steps, autoresets included)"},
            "rows": rows, "thread_scaling": thread_scaling(rows)}
