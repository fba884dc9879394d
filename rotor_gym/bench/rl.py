"""Section ``rl``: the workloads of issue 13 ("speed where RL lives"), each against its baseline
in the same run: random direct actions on default episodes (RotorDrop-v0 vs v1 vs v1 with the
reset bank), the first reset of a large batch, the levitated step against Gymnasium's
``CartPoleVectorEnv``, and the 150 Hz / 500 g mm paper drop with the HHT vs the modal integrator."""

from __future__ import annotations

from typing import Any

from rotor_gym.bench.settings import Settings
from rotor_gym.bench.workers import median, run_worker

_RANDOM_WORKER = r"""
import json, sys, time, warnings
warnings.simplefilter("ignore", DeprecationWarning)   # (Gymnasium's note that RotorDrop-v1 exists)
import numpy as np, gymnasium as gym, rotor_gym
spec = json.loads(sys.argv[1])
out = []
for batch in range(spec["batches"]):
    env = gym.make_vec(spec["env_id"], num_envs=spec["num_envs"], action_mode="direct", **spec["env_kwargs"])
    t = time.perf_counter(); env.reset(seed=batch); first_reset = time.perf_counter() - t
    rng = np.random.default_rng(0)
    step_times = []
    for _ in range(spec["steps"]):
        a = rng.uniform(-1, 1, size=env.action_space.shape).astype(np.float32)
        t = time.perf_counter(); env.step(a); step_times.append(time.perf_counter() - t)
    env.close()
    out.append({"first_reset_s": first_reset, "step_s": step_times})
print(json.dumps(out))
"""

_LEVITATED_WORKER = r"""
import json, sys, time, warnings
warnings.simplefilter("ignore", DeprecationWarning)
import numpy as np, gymnasium as gym, rotor_gym
spec = json.loads(sys.argv[1])
n = spec["num_envs"]
def rate(env, action):
    for _ in range(3):
        env.step(action)
    rates = []
    for _ in range(spec["repeats"]):
        steps, t = 0, time.perf_counter()
        while steps < spec["min_steps"] or time.perf_counter() - t < spec["min_time"]:
            env.step(action); steps += 1
        rates.append(steps * n / (time.perf_counter() - t))
    return rates
out = {}
for env_id in spec["env_ids"]:
    rotor = gym.make_vec(env_id, num_envs=n, action_mode="residual", max_episode_steps=10**9)
    rotor.reset(seed=0, options={"power_loss_s": 0.0, "unbalance_gmm": 0.0})
    out[env_id] = rate(rotor, np.zeros(rotor.action_space.shape, np.float32))
    rotor.close()
from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv
cart = CartPoleVectorEnv(num_envs=n)
cart.reset(seed=0)
theirs = rate(cart, np.zeros(n, np.int64))
print(json.dumps({"rotor": out, "cartpole": theirs}))
"""

_STALL_WORKER = r"""
import json, sys, time, warnings
warnings.simplefilter("ignore", DeprecationWarning)
import numpy as np, gymnasium as gym, rotor_gym
spec = json.loads(sys.argv[1])
out = []
for batch in range(spec["batches"]):
    env = gym.make_vec(spec["env_id"], num_envs=spec["num_envs"], action_mode="residual", **spec["env_kwargs"])
    env.reset(seed=batch)
    zero = np.zeros(env.action_space.shape, np.float32)
    times, ended = [], []
    for _ in range(spec["steps"]):
        t = time.perf_counter(); _, _, term, trunc, _ = env.step(zero); times.append(time.perf_counter() - t)
        ended.append(int(np.sum(term | trunc)))
    env.close()
    out.append({"step_s": times, "ended": ended})
print(json.dumps(out))
"""

_DROP_WORKER = r"""
import json, sys
from rotor_gym import Rotor, drop
spec = json.loads(sys.argv[1])
rotor = Rotor.preset("paper")
out = {}
for integrator in ("hht", "modal"):
    runs = [drop(rotor, speed_hz=150.0, unbalance_gmm=500.0, duration=spec["duration"], integrator=integrator).to_dict()
            for _ in range(spec["repeats"])]
    out[integrator] = runs
print(json.dumps(out))
"""

#: The variants of the random-action and first-reset rows: (label, env id, kwargs).
VARIANTS = (("RotorDrop-v0 (HHT)", "RotorDrop-v0", {}),
            ("RotorDrop-v1 (modal)", "RotorDrop-v1", {}),
            ("RotorDrop-v1 + reset_bank={n}", "RotorDrop-v1", {"reset_bank": 256}))


def _variants(s: Settings) -> list[tuple[str, str, dict[str, Any]]]:
    """VARIANTS with the bank size of this run (4 entries in a quick run)."""
    out = []
    for label, env_id, kwargs in VARIANTS:
        if "reset_bank" in kwargs and s.quick:
            kwargs = {"reset_bank": 4}
        out.append((label.format(n=kwargs.get("reset_bank")), env_id, kwargs))
    return out


def _random_rows(s: Settings) -> list[dict[str, Any]]:
    rows = []
    for label, env_id, kwargs in _variants(s):
        # Two batches in one process: the second shows a warm reset bank (same configuration).
        batches = run_worker(_RANDOM_WORKER, {"env_id": env_id, "env_kwargs": kwargs, "num_envs": s.rl_envs,
                                              "steps": s.rl_steps, "batches": 2 if "reset_bank" in kwargs else 1}, threads=2)
        for k, b in enumerate(batches):
            steps = b["step_s"]
            rows.append({"label": label + (" (bank warm: second batch in the process)" if k else ""), "env_id": env_id,
                         "env_kwargs": kwargs, "num_envs": s.rl_envs, "threads": 2, "vector_steps": len(steps),
                         "steps_per_s": s.rl_envs * len(steps) / sum(steps), "first_reset_s": b["first_reset_s"],
                         "max_step_s": max(steps), "median_step_s": median(steps)})
    return rows


def _first_reset_rows(s: Settings) -> list[dict[str, Any]]:
    rows = []
    for label, env_id, kwargs in _variants(s):
        batches = run_worker(_RANDOM_WORKER, {"env_id": env_id, "env_kwargs": kwargs, "num_envs": s.rl_reset_envs,
                                              "steps": 0, "batches": 2 if "reset_bank" in kwargs else 1}, threads=2)
        for k, b in enumerate(batches):
            rows.append({"label": label + (" (warm)" if k else " (cold)" if "reset_bank" in kwargs else ""),
                         "num_envs": s.rl_reset_envs, "threads": 2, "first_reset_s": b["first_reset_s"]})
    return rows


def _stall_rows(s: Settings) -> list[dict[str, Any]]:
    """Default episodes under the residual LQR (zero actions): the envs of a batch truncate on the
    same step and reset together on the next (NEXT_STEP autoreset); the stall is the slowest step
    against the median step."""
    rows = []
    for label, env_id, kwargs in _variants(s):
        batches = run_worker(_STALL_WORKER, {"env_id": env_id, "env_kwargs": kwargs, "num_envs": s.rl_envs, "steps": s.rl_stall_steps,
                                             "batches": 2 if "reset_bank" in kwargs else 1}, threads=2)
        b = batches[-1]
        steps = b["step_s"]
        rows.append({"label": label + (" (bank warm: second batch)" if len(batches) > 1 else ""), "num_envs": s.rl_envs,
                     "vector_steps": len(steps), "median_step_s": median(steps), "max_step_s": max(steps),
                     "slowest_step": steps.index(max(steps)), "stall_s": max(steps) - median(steps),
                     "stall_fraction_of_episode": (max(steps) - median(steps)) / (300 * median(steps)),
                     "episodes_ended": sum(b["ended"])})
    return rows


def rl_section(s: Settings) -> dict[str, Any]:
    random_rows = _random_rows(s)
    reset_rows = _first_reset_rows(s)
    stall_rows = _stall_rows(s)
    lev = run_worker(_LEVITATED_WORKER, {"env_ids": ["RotorDrop-v0", "RotorDrop-v1"], "num_envs": s.rl_levitated_envs,
                                         "repeats": s.repeats, "min_time": s.min_time, "min_steps": s.min_steps}, threads=2)
    cart = median(lev["cartpole"])
    levitated = {"num_envs": s.rl_levitated_envs, "threads": 2, "cartpole_steps_per_s": cart, "cartpole_rates": lev["cartpole"],
                 "rows": [{"env_id": env_id, "steps_per_s": median(rates), "rates": rates, "ratio_to_cartpole": median(rates) / cart}
                          for env_id, rates in lev["rotor"].items()]}
    best = max(levitated["rows"], key=lambda r: r["steps_per_s"])
    levitated["rotor_steps_per_s"] = best["steps_per_s"]
    levitated["ratio_to_cartpole"] = best["ratio_to_cartpole"]
    drops = run_worker(_DROP_WORKER, {"duration": s.rl_drop_duration, "repeats": s.drop_repeats}, threads=1)
    drop_rows = []
    for integrator, runs in drops.items():
        wall = median([r["wall_time_s"] for r in runs])
        first = runs[0]
        drop_rows.append({"integrator": integrator, "median_wall_s": wall, "simulated_s": first["simulated_time_s"],
                          "realtime_factor": first["simulated_time_s"] / wall, "steps": first["steps"],
                          "peak_force_n": {k: t["peak_force_n"] for k, t in first["tdb"].items()},
                          "impacts_over_10kn": {k: t["impacts_over_10kn"] for k, t in first["tdb"].items()}})
    base = next(r for r in drop_rows if r["integrator"] == "hht")
    for r in drop_rows:
        r["speedup_vs_hht"] = base["median_wall_s"] / r["median_wall_s"]
    return {"random_direct": {"workload": "make_vec, uniform random direct actions, default episodes (resets included), "
                                          "2 threads; the step time includes the resets of the envs that ended",
                              "rows": random_rows},
            "first_reset": {"workload": "first reset(seed) of make_vec, 2 threads", "rows": reset_rows},
            "stall": {"workload": f"make_vec {s.rl_envs}, residual zero actions (the LQR), default episodes, "
                                  f"{s.rl_stall_steps} vector steps, 2 threads: the slowest step (the batch's common "
                                  "truncation and reset) against the median", "rows": stall_rows},
            "levitated": {**levitated, "workload": "RotorDrop-v0 and -v1 residual, zero actions, power_loss_s=0, unbalance_gmm=0, "
                                                    "no truncation, vs gymnasium CartPoleVectorEnv (action 0) in the same process"},
            "drop": {"workload": f"paper drop, 150 Hz, 500 g mm, {s.rl_drop_duration:g} s, reduced model, 1 thread",
                     "rows": drop_rows}}
