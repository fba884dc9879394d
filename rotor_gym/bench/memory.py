"""Section ``memory``: accounted heap and measured RSS per env and per model."""

from __future__ import annotations

from typing import Any

from rotor_gym.bench.env import ONE_SPEED_HZ
from rotor_gym.bench.settings import LEVITATED_RESET, MEMORY_TARGET_BYTES, NO_TRUNCATION, Settings
from rotor_gym.bench.workers import run_worker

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
                       max_episode_steps=spec["max_episode_steps"], **spec["env_kwargs"])
    out["heap_at_construction"] = env._batch.heap_bytes()
    env.reset(seed=0, options=spec["reset_options"])
    zero = np.zeros(env.action_space.shape, np.float32)
    for _ in range(spec["steps"]):
        env.step(zero)
    out["heap"] = env._batch.heap_bytes()
out["rss_kib"] = rss_kib()
print(json.dumps(out))
"""


def memory_section(s: Settings) -> dict[str, Any]:
    """Accounted heap and measured RSS per env (slope between N = 1 and N = memory_envs) and per
    model (the first env above a bare ``import rotor_gym``, less one env's share), with the
    default speed range (every env its own speed) and at one speed (``one_speed``)."""
    return {**_memory(s, {}), "one_speed": _memory(s, {"speed_range_hz": ONE_SPEED_HZ})}


def _memory(s: Settings, env_kwargs: dict[str, Any]) -> dict[str, Any]:
    big = max(2, s.memory_envs)
    spec = {"env_id": s.env_id, "max_episode_steps": NO_TRUNCATION, "reset_options": LEVITATED_RESET[s.env_id],
            "steps": s.memory_steps, "env_kwargs": env_kwargs}
    bare, one, many = (run_worker(_MEMORY_WORKER, {**spec, "num_envs": n}, threads=1) for n in (0, 1, big))
    per_env_rss = (many["rss_kib"] - one["rss_kib"]) * 1024 / (big - 1)
    per_model_rss = (one["rss_kib"] - bare["rss_kib"]) * 1024 - per_env_rss
    heap = many["heap"]
    return {"workload": f"make_vec, levitated reset, {s.memory_steps} steps, 1 thread", "env_kwargs": env_kwargs,
            "num_envs": [1, big],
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
