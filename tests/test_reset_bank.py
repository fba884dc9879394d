"""The reset bank (issue 13, ``reset_bank=N``): banked starts are distributed as direct resets
(two-sample tests over the start parameters, the TDB positions and the observation), a bank of N
entries gives at most N start states, options bypass it, N=0 is the direct reset, and the disk
cache (``reset_bank_dir``) serves a second process. Bitwise equivalence of entry i with a direct
reset of seed s_i, thread and batch-size independence: the Rust tests
(rust/rotor-core/src/env/episode.rs)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.stats import ks_2samp

import gymnasium as gym

import rotor_gym  # noqa: F401  (registers the ids)

#: Narrow fault durations keep the drop simulations short.
FAST = {"power_loss_range_s": (0.02, 0.04)}
N_STARTS = 200


def starts(reset_bank: int, seed: int, **kwargs) -> tuple[np.ndarray, dict]:
    env = gym.make_vec("RotorDrop-v0", N_STARTS, reset_bank=reset_bank, **FAST, **kwargs)
    try:
        return env.reset(seed=seed)
    finally:
        env.close()


def samples(obs: np.ndarray, info: dict) -> dict[str, np.ndarray]:
    """The power-return state: the drawn parameters, the rotor centre at each TDB, the
    observation's sensor block (normalised displacements)."""
    out = {k: np.asarray(info[k]) for k in ("speed_hz", "unbalance_gmm", "phase_deg", "power_loss_s")}
    for k in range(info["tdb_x_m"].shape[1]):
        out[f"tdb_x_m[{k}]"] = info["tdb_x_m"][:, k]
        out[f"tdb_y_m[{k}]"] = info["tdb_y_m"][:, k]
    for j in range(6):
        out[f"obs[{j}]"] = obs[:, j]
    return out


def p_values(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, float]:
    return {k: float(ks_2samp(a[k], b[k], method="asymp").pvalue) for k in a}


@pytest.fixture(scope="module")
def direct():
    obs, info = starts(0, seed=12_345)
    assert (info["reset_bank_entry"] == -1).all()
    return samples(obs, info)


def test_banked_starts_are_distributed_as_direct_resets(direct):
    """200 envs drawing from a bank of 200 (with replacement) vs 200 direct resets. The distinct
    entries drawn are independent starts of the configured distribution (entry i is a direct
    reset with its own seed s_i, and which entries are drawn does not depend on their content), so
    they are compared with the direct starts: no two-sample KS test rejects at a family-wise 1%
    (Bonferroni over the quantities). (The 200 draws themselves repeat entries, which a
    two-sample test of independent samples would misread.)"""
    obs, info = starts(N_STARTS, seed=777)
    entries = info["reset_bank_entry"]
    assert ((entries >= 0) & (entries < N_STARTS)).all()
    # Sampling with replacement: about (1 - 1/e) N distinct entries.
    _, first = np.unique(entries, return_index=True)
    assert 100 < len(first) < N_STARTS
    distinct = {k: v[first] for k, v in samples(obs, info).items()}
    p = p_values(distinct, direct)
    level = 0.01 / len(p)
    assert min(p.values()) > level, {k: round(v, 4) for k, v in p.items()}


def test_entries_are_drawn_uniformly():
    """400 draws from a bank of 4 (200 envs, two resets each): chi-square against uniform."""
    from scipy.stats import chisquare

    env = gym.make_vec("RotorDrop-v0", N_STARTS, reset_bank=4, **FAST)
    draws = [env.reset(seed=2024)[1]["reset_bank_entry"], env.reset()[1]["reset_bank_entry"]]
    env.close()
    counts = np.bincount(np.concatenate(draws), minlength=4)
    assert counts.sum() == 2 * N_STARTS and len(counts) == 4
    assert chisquare(counts).pvalue > 0.01, counts


def test_the_two_sample_test_detects_a_small_bank(direct):
    """Power check of the test above: 200 draws from a bank of 3 are three start states, which
    the same test rejects."""
    obs, info = starts(3, seed=777)
    assert len(set(info["reset_bank_entry"].tolist())) <= 3
    p = p_values(samples(obs, info), direct)
    assert p["speed_hz"] < 1e-6 and p["power_loss_s"] < 1e-6, p


def test_a_bank_of_n_entries_gives_at_most_n_start_states():
    env = gym.make("RotorDrop-v0", reset_bank=3, **FAST)
    states: dict[int, bytes] = {}
    distinct = set()
    env.reset(seed=3)
    for _ in range(15):
        obs, info = env.reset()
        entry = int(info["reset_bank_entry"])
        key = obs.tobytes() + np.asarray([info["speed_hz"], info["power_loss_s"]]).tobytes()
        assert states.setdefault(entry, key) == key, "one entry, one start state"
        distinct.add(key)
    assert 0 < len(distinct) <= 3 and set(states) <= {0, 1, 2}
    # reset(seed) restarts the env's stream (Gymnasium): the same entries again.
    first = [int(env.reset(seed=3)[1]["reset_bank_entry"])] + [int(env.reset()[1]["reset_bank_entry"]) for _ in range(4)]
    again = [int(env.reset(seed=3)[1]["reset_bank_entry"])] + [int(env.reset()[1]["reset_bank_entry"]) for _ in range(4)]
    assert first == again


def test_sensor_noise_is_reseeded_after_a_banked_start():
    """Two episodes from the same entry start alike but do not replay the same sensor noise."""
    env = gym.make("RotorDrop-v0", reset_bank=1, **FAST)
    runs = []
    for seed in (1, 2):
        obs0, info = env.reset(seed=seed)
        assert info["reset_bank_entry"] == 0
        obs1 = env.step(np.zeros(6))[0]
        runs.append((obs0, obs1))
    assert np.array_equal(runs[0][0], runs[1][0])
    assert not np.array_equal(runs[0][1], runs[1][1])


def test_reset_options_bypass_the_bank_and_n_zero_is_the_direct_reset():
    options = {"power_loss_s": 0.03, "speed_hz": 80.0}
    banked = gym.make("RotorDrop-v0", reset_bank=4, **FAST)
    plain = gym.make("RotorDrop-v0", **FAST)
    a, ia = banked.reset(seed=5, options=options)
    b, ib = plain.reset(seed=5, options=options)
    assert ia["reset_bank_entry"] == -1 and ib["reset_bank_entry"] == -1
    assert np.array_equal(a, b) and ia["speed_hz"] == ib["speed_hz"] == 80.0
    for _ in range(3):
        a, b = banked.step(np.full(6, 0.1))[0], plain.step(np.full(6, 0.1))[0]
        assert np.array_equal(a, b)
    assert plain.unwrapped.args.reset_bank == 0 and plain.unwrapped.args.reset_bank_dir is None


def test_the_disk_cache_serves_a_second_process(tmp_path):
    code = f"""
import json, sys, gymnasium as gym, rotor_gym
env = gym.make("RotorDrop-v0", reset_bank=2, reset_bank_dir={str(tmp_path)!r}, power_loss_range_s=(0.02, 0.03))
out = []
for seed in range(4):
    obs, info = env.reset(seed=seed)
    out.append([int(info["reset_bank_entry"]), obs.tolist()])
print(json.dumps(out))
"""
    run = lambda: json.loads(subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout)
    first = run()
    (key_dir,) = tmp_path.iterdir()
    written = {p.name for p in key_dir.iterdir()}
    assert "key.txt" in written and written >= {f"{e}.json" for e, _ in first}
    saved = json.loads((key_dir / f"{first[0][0]}.json").read_text())
    assert saved["index"] == first[0][0] and saved["key"] == key_dir.name and saved["format"] >= 1
    second = run()
    assert second == first
    # Another configuration: another key, another directory.
    gym.make("RotorDrop-v0", reset_bank=2, reset_bank_dir=str(tmp_path), power_loss_range_s=(0.02, 0.025)).reset(seed=0)
    assert len(list(tmp_path.iterdir())) == 2


def test_banked_batches_do_not_depend_on_the_thread_count():
    """The same banked vector env run with RAYON_NUM_THREADS=1 and 2 (fresh processes, so each
    builds its bank): bitwise the same observations and entries over resets and autoresets."""
    code = """
import hashlib, sys, numpy as np, gymnasium as gym, rotor_gym
env = gym.make_vec("RotorDrop-v0", 6, reset_bank=4, power_loss_range_s=(0.02, 0.03), max_episode_steps=4)
h = hashlib.sha256()
obs, info = env.reset(seed=50)
h.update(obs.tobytes()); h.update(info["reset_bank_entry"].tobytes())
rng = np.random.default_rng(0)
for _ in range(12):
    obs, reward, term, trunc, info = env.step(rng.uniform(-1, 1, size=(6, 6)))
    h.update(obs.tobytes()); h.update(reward.tobytes()); h.update(info["reset_bank_entry"].tobytes())
print(h.hexdigest())
"""

    def digest(threads: int) -> str:
        env = {**os.environ, "RAYON_NUM_THREADS": str(threads)}
        return subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, env=env).stdout.strip()

    assert digest(1) == digest(2)
