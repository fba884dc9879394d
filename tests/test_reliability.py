"""Issue 8, reliability: internal errors surface as Python exceptions, and a long soak of the
vector env neither leaks memory nor produces a non-finite observation.

The soak counts *env-steps* (num_envs x vector steps). It uses RotorDrop-v0 with the power loss
simulated inside the episode (``power_loss_in_reset=False``, no settling), a 0.1 ms control
period (10 integration steps per env-step) and 8-step episodes, so that 1,000,000 env-steps
include more than 100,000 resets (autoreset) and the drop's contact phase is exercised in every
episode. Actions are uniform random in residual mode. RSS is read from /proc after a warm-up of
10 % of the steps and at the end; growth must stay below 2 %.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import gymnasium as gym
import numpy as np
import pytest

import rotor_gym
from rotor_gym import RotorGymError


def test_internal_error_in_a_worker_thread_is_a_python_exception_not_an_abort():
    env = gym.make_vec("RotorDrop-v0", num_envs=4, action_mode="residual")
    env.reset(seed=0)
    batch = env.unwrapped._batch if hasattr(env.unwrapped, "_batch") else env._batch
    with pytest.raises(rotor_gym.InternalError, match=r"internal error in step: provoked internal error in env 3.*bug"):
        batch._provoke_internal_error()
    # The batch's state may be inconsistent after a panic: it refuses further use, loudly.
    with pytest.raises(RotorGymError, match="unusable after an earlier internal error"):
        env.step(np.zeros((4, 6), np.float32))
    # The process and the library are fine: a new env works.
    fresh = gym.make_vec("RotorDrop-v0", num_envs=2, action_mode="residual")
    obs, _ = fresh.reset(seed=1)
    obs, *_ = fresh.step(np.zeros((2, 6), np.float32))
    assert np.isfinite(obs).all()


def test_internal_error_is_caught_by_except_exception_in_a_child_process():
    # pyo3's own PanicException derives from BaseException; ours must not, and must not abort.
    code = textwrap.dedent("""
        import gymnasium as gym, rotor_gym
        env = gym.make_vec("RotorDrop-v0", num_envs=2)
        env.reset(seed=0)
        try:
            env._batch._provoke_internal_error()
        except Exception as e:
            print("caught", type(e).__name__, isinstance(e, rotor_gym.RotorGymError))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "caught InternalError True" in out.stdout


_SOAK = textwrap.dedent("""
    import json, sys
    import numpy as np, gymnasium as gym, rotor_gym

    def rss_bytes():
        with open("/proc/self/status") as f:
            return next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmRSS:"))

    num_envs, total_steps, episode_steps = 64, 1_000_000, 8
    env = gym.make_vec("RotorDrop-v0", num_envs=num_envs, action_mode="residual", control_period_s=1e-4,
                       power_loss_in_reset=False, settle_time_s=0.0, max_episode_steps=episode_steps)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    vector_steps = total_steps // num_envs
    warmup = vector_steps // 10
    resets, rss_warm, non_finite = num_envs, None, 0
    for k in range(vector_steps):
        if k == warmup:
            rss_warm = rss_bytes()
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, (num_envs, 6)).astype(np.float32))
        non_finite += int(not (np.isfinite(obs).all() and np.isfinite(reward).all()))
        resets += int(np.count_nonzero(terminated | truncated))
    print(json.dumps({"env_steps": vector_steps * num_envs, "resets": resets, "non_finite_steps": non_finite,
                      "rss_warm": rss_warm, "rss_end": rss_bytes()}))
""")


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="RSS is read from /proc (Linux)")
def test_soak_one_million_env_steps_and_100k_resets_without_leak_or_nan():
    # In a child process, so the RSS is the soak's alone (not pytest's).
    out = subprocess.run([sys.executable, "-c", _SOAK], capture_output=True, text=True, timeout=3600)
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout.strip().splitlines()[-1])
    growth = (r["rss_end"] - r["rss_warm"]) / r["rss_warm"]
    print(f"soak: {r['env_steps']} env-steps, {r['resets']} resets, RSS {r['rss_warm'] / 2**20:.1f} MiB after warm-up "
          f"-> {r['rss_end'] / 2**20:.1f} MiB at the end ({100 * growth:+.2f} %)")
    assert r["env_steps"] == 1_000_000 and r["resets"] >= 100_000
    assert r["non_finite_steps"] == 0
    assert growth < 0.02, f"RSS grew {100 * growth:.2f} % after warm-up ({r['rss_warm']} -> {r['rss_end']} bytes)"
