"""Reset bank figures: cold/warm/no-bank first reset of make_vec 64, and env-steps/s of 64 envs
with uniform random direct actions, bank vs no bank, same run (medians of repeats)."""
import json, os, statistics, sys, time
import numpy as np
import gymnasium as gym
import rotor_gym  # noqa: F401

N_ENVS, STEPS, REPEATS = 64, 600, int(os.environ.get("REPEATS", "3"))
out = {"threads": os.environ.get("RAYON_NUM_THREADS", "all"), "load_before": os.getloadavg()}

def first_reset(**kw):
    env = gym.make_vec("RotorDrop-v0", N_ENVS, action_mode="direct", **kw)
    t = time.perf_counter(); env.reset(seed=0); dt = time.perf_counter() - t
    return env, dt

# Reset times: no bank, cold bank (256 entries, first batch builds what it draws), warm (second batch, same process).
_, out["reset_no_bank_s"] = first_reset()
_, out["reset_bank_cold_s"] = first_reset(reset_bank=256)
_, out["reset_bank_warm_s"] = first_reset(reset_bank=256)
# (a different seed on the warm batch draws some unbuilt entries; seed 0 again draws the same ones)

def throughput(env):
    rng = np.random.default_rng(1)
    env.reset(seed=123)
    actions = rng.uniform(-1, 1, size=(STEPS, N_ENVS, 6))
    t = time.perf_counter()
    ends = 0
    for a in actions:
        _, _, term, trunc, info = env.step(a)
        ends += int((term | trunc).sum())
    dt = time.perf_counter() - t
    return N_ENVS * STEPS / dt, ends

envs = {"no_bank": gym.make_vec("RotorDrop-v0", N_ENVS, action_mode="direct"),
        "bank256": gym.make_vec("RotorDrop-v0", N_ENVS, action_mode="direct", reset_bank=256)}
# Warm the bank up fully first (its build is a one-off cost): 256 entries.
t = time.perf_counter()
warm = gym.make_vec("RotorDrop-v0", 256, action_mode="direct", reset_bank=256)
for s in range(4):
    warm.reset(seed=10_000 + 256 * s)
out["bank_fill_extra_s"] = time.perf_counter() - t
rates = {k: [] for k in envs}
episodes = {k: [] for k in envs}
for r in range(REPEATS):
    for k, env in envs.items():
        rate, ends = throughput(env)
        rates[k].append(rate); episodes[k].append(ends)
out["steps_per_s"] = {k: statistics.median(v) for k, v in rates.items()}
out["steps_per_s_all"] = rates
out["episode_ends_per_run"] = episodes
out["ratio"] = out["steps_per_s"]["bank256"] / out["steps_per_s"]["no_bank"]
out["load_after"] = os.getloadavg()
print(json.dumps(out, indent=1))
