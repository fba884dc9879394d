"""Gymnasium environments: API checkers, registration, NEXT_STEP autoreset, determinism across
batch sizes and thread counts, pickling, reset options, action errors, divergence, rendering,
and the LQR baseline catching the rotor through the observation path."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import rotor_gym
from rotor_gym.envs import RotorDropEnv, RotorDropVectorEnv, RotorLevitateVectorEnv
from rotor_gym.lqr import LqrPolicy

IDS = ["RotorDrop-v0", "RotorDrop-v1", "RotorLevitate-v0"]
#: The versions of RotorDrop (v1: the modal contact integrator): determinism holds for each.
DROP_IDS = ["RotorDrop-v0", "RotorDrop-v1"]
# Short power losses keep the resets of these tests cheap; the default range is 20-200 ms.
FAST = {"power_loss_range_s": (0.02, 0.04)}


def rollout(env, seed: int, actions: np.ndarray, options=None):
    """Observations and rewards of a single env driven by a fixed action sequence."""
    obs, _ = env.reset(seed=seed, options=options)
    observations, rewards = [obs], []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        observations.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(observations), np.array(rewards)


def random_actions(n_steps: int, n_envs: int | None = None, seed: int = 0) -> np.ndarray:
    shape = (n_steps, 6) if n_envs is None else (n_steps, n_envs, 6)
    return np.random.default_rng(seed).uniform(-0.3, 0.3, shape).astype(np.float32)


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_env_checker_passes_without_warnings(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, **(FAST if env_id.startswith("RotorDrop") else {}))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []


def test_sb3_env_checker_passes_on_the_single_env():
    from stable_baselines3.common.env_checker import check_env

    env = gym.make("RotorDrop-v0", **FAST).unwrapped   # (Gymnasium notes that v1 exists: not the checker's)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    assert [str(w.message) for w in caught] == []


def test_make_with_module_prefix_needs_no_prior_import():
    code = ("import gymnasium, sys; env = gymnasium.make('rotor_gym:RotorDrop-v0'); "
            "print(type(env.unwrapped).__name__, 'rotor_gym' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["RotorDropEnv", "True"]


@pytest.mark.parametrize("env_id, cls", [("RotorDrop-v0", RotorDropVectorEnv), ("RotorLevitate-v0", RotorLevitateVectorEnv)])
def test_make_vec_gives_the_native_vector_env(env_id, cls):
    venv = gym.make_vec(env_id, num_envs=3)
    assert type(venv) is cls
    assert venv.num_envs == 3
    assert venv.max_episode_steps == gym.spec(env_id).max_episode_steps
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    assert venv.observation_space.shape == (3, 21) and venv.action_space.shape == (3, 6)


def test_single_env_spaces_and_step_types():
    env = gym.make("RotorDrop-v0", **FAST)
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (21,) and env.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert type(reward) is float and type(terminated) is bool and type(truncated) is bool
    terms = sum(info[k] for k in ("reward_displacement", "reward_force", "reward_current", "reward_levitated", "reward_termination"))
    assert reward == pytest.approx(terms, rel=1e-12, abs=1e-12)
    assert info["tdb_force_n"].shape == (3,) and info["power_on"] is True


def test_next_step_autoreset_returns_the_reset_observation_with_zero_reward():
    """After the done step, the next step is the reset: reset obs, reward 0, not done; the
    reset obs equals what a single env gives on reset() after the same episode."""
    steps = 3
    venv = gym.make_vec("RotorDrop-v0", num_envs=2, max_episode_steps=steps, **FAST)
    single = gym.make("RotorDrop-v0", max_episode_steps=steps, **FAST)
    actions = random_actions(steps + 2, n_envs=2)
    venv.reset(seed=10)
    single.reset(seed=10)
    for k in range(steps):
        obs, reward, terminated, truncated, info = venv.step(actions[k])
        s_obs, s_reward, s_term, s_trunc, _ = single.step(actions[k, 0])
        np.testing.assert_array_equal(obs[0], s_obs)
    assert truncated.all() and not terminated.any() and s_trunc
    obs, reward, terminated, truncated, info = venv.step(actions[steps])
    s_obs, _ = single.reset()
    np.testing.assert_array_equal(obs[0], s_obs)
    np.testing.assert_array_equal(reward, [0.0, 0.0])
    assert not terminated.any() and not truncated.any() and info["autoreset"].all() and info["_autoreset"].all()
    obs, reward, *_ = venv.step(actions[steps + 1])
    s_obs, s_reward, *_ = single.step(actions[steps + 1, 0])
    np.testing.assert_array_equal(obs[0], s_obs)
    assert reward[0] == s_reward


def vector_rollout(num_envs: int, seed: int, n_steps: int, env_id: str = "RotorDrop-v0") -> np.ndarray:
    venv = gym.make_vec(env_id, num_envs=num_envs, **FAST)
    obs, _ = venv.reset(seed=seed)
    out = [obs]
    actions = random_actions(n_steps, n_envs=64)[:, :num_envs]
    for k in range(n_steps):
        obs, *_ = venv.step(actions[k])
        out.append(obs)
    return np.stack(out, axis=1)   # (num_envs, n_steps + 1, obs_dim)


@pytest.mark.parametrize("env_id", DROP_IDS)
def test_env_i_of_any_batch_size_equals_the_single_env_with_seed_plus_i(env_id):
    n_steps = 15
    results = {n: vector_rollout(n, seed=100, n_steps=n_steps, env_id=env_id) for n in (1, 7, 64)}
    for i in (0, 3, 6):
        np.testing.assert_array_equal(results[7][i], results[64][i])
    np.testing.assert_array_equal(results[1][0], results[64][0])
    actions = random_actions(n_steps, n_envs=64)
    for i in (0, 6, 63):
        single, _ = rollout(gym.make(env_id, **FAST), 100 + i, actions[:, i])
        np.testing.assert_array_equal(single, results[64][i])
    # Different seeds differ.
    assert not np.array_equal(results[64][0], results[64][1])


def test_envs_at_one_speed_share_their_spin_matrices_and_keep_their_trajectories():
    """At a fixed speed the spin-dependent matrices (D, HHT iteration matrices, free-flight map) are
    held once per batch (docs/performance.md): accounted heap per env (shared payloads divided
    by their holders) <= 16 KiB at 64 envs, and env i still
    equals the single env with seed + i bitwise (unshared)."""
    kwargs = dict(action_mode="residual", speed_range_hz=100.0, power_loss_range_s=(0.02, 0.04), max_episode_steps=60)
    venv = gym.make_vec("RotorDrop-v0", num_envs=64, **kwargs)
    obs, _ = venv.reset(seed=40)
    actions = np.random.default_rng(1).uniform(-1, 1, (60, 64, 6)).astype(np.float32)
    traj = [obs]
    for k in range(60):
        obs, *_ = venv.step(actions[k])
        traj.append(obs)
    traj = np.stack(traj, axis=1)
    assert venv._batch.heap_bytes()["per_env"] <= 16 * 1024
    for i in (0, 63):
        single = gym.make("RotorDrop-v0", **kwargs)
        o, _ = single.reset(seed=40 + i)
        out = [o]
        for k in range(60):
            o, *_ = single.step(actions[k, i])
            out.append(o)
        np.testing.assert_array_equal(np.stack(out), traj[i])
        assert single.unwrapped._batch.heap_bytes()["per_env"] > 100 * 1024  # alone, it holds the whole map


@pytest.mark.parametrize("env_id", DROP_IDS)
def test_trajectories_do_not_depend_on_the_thread_count(env_id):
    code = ("import numpy as np, gymnasium as gym, rotor_gym, hashlib\n"
            f"v = gym.make_vec('{env_id}', num_envs=6, power_loss_range_s=(0.02, 0.04))\n"
            "o, _ = v.reset(seed=5); h = hashlib.sha256(o.tobytes())\n"
            "a = np.random.default_rng(0).uniform(-0.3, 0.3, (20, 6, 6)).astype(np.float32)\n"
            "for k in range(20):\n"
            "    o, r, *_ = v.step(a[k]); h.update(o.tobytes()); h.update(r.tobytes())\n"
            "print(h.hexdigest())\n")
    digests = []
    for threads in ("1", "2"):
        env = {**os.environ, "RAYON_NUM_THREADS": threads}
        digests.append(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env).stdout)
    assert digests[0] == digests[1] and len(digests[0]) > 60


def test_same_seed_same_trajectory_and_different_seed_differs():
    env = gym.make("RotorDrop-v0", **FAST)
    actions = random_actions(20)
    a, ra = rollout(env, 7, actions)
    b, rb = rollout(env, 7, actions)
    c, _ = rollout(env, 8, actions)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ra, rb)
    assert not np.array_equal(a[: len(c)], c[: len(a)])


def test_pickle_round_trip_keeps_the_configuration():
    env = RotorDropEnv(action_mode="residual", speed_range_hz=(60, 70), **FAST)
    clone = pickle.loads(pickle.dumps(env))
    assert clone.args == env.args
    actions = random_actions(10)
    np.testing.assert_array_equal(rollout(env, 3, actions)[0], rollout(clone, 3, actions)[0])


@pytest.mark.parametrize("env_id", DROP_IDS)
@pytest.mark.parametrize("kind", ["single", "vector"])
def test_pickle_mid_episode_continues_bitwise(kind, env_id):
    """Pickled mid-episode (sensor noise on, so the random streams matter too), the copy and
    the original continue identically, through the next autoreset for the vector env."""
    if kind == "single":
        env = gym.make(env_id, **FAST).unwrapped
        env.reset(seed=12)
        step = lambda e, a: e.step(a[0])[:2]           # noqa: E731
    else:
        env = gym.make_vec(env_id, num_envs=3, max_episode_steps=8, **FAST)
        env.reset(seed=12)
        step = lambda e, a: e.step(a)[:2]              # noqa: E731
    actions = random_actions(20, n_envs=3)
    for a in actions[:5]:
        step(env, a)
    clone = pickle.loads(pickle.dumps(env))
    for a in actions[5:]:
        o1, r1 = step(env, a)
        o2, r2 = step(clone, a)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
    # A reset without a seed continues the same random stream in both.
    np.testing.assert_array_equal(env.reset()[0], clone.reset()[0])


@pytest.mark.parametrize("start_method", ["fork", "spawn"])
def test_subproc_vec_env_equals_single_envs_bitwise(start_method):
    """SubprocVecEnv (seed s: env i seeded s + i) in child processes gives bitwise the
    trajectories of single envs in this process with the same seeds and actions."""
    from stable_baselines3.common.vec_env import SubprocVecEnv

    def make():
        # "rotor_gym:" imports the package in a spawned child, which starts without it.
        return gym.make("rotor_gym:RotorDrop-v0", power_loss_range_s=(0.02, 0.04))

    actions = random_actions(12, n_envs=2, seed=5)
    venv = SubprocVecEnv([make, make], start_method=start_method)
    try:
        venv.seed(4)
        sub_obs = [venv.reset()]
        sub_rewards = []
        for a in actions:
            obs, rewards, dones, infos = venv.step(a)
            assert not dones.any(), "no episode may end inside the compared window"
            sub_obs.append(obs)
            sub_rewards.append(rewards)
    finally:
        venv.close()
    sub_obs, sub_rewards = np.array(sub_obs), np.array(sub_rewards)
    assert sub_obs.shape == (13, 2, 21)
    for i in range(2):
        single_obs, single_rewards = rollout(make(), 4 + i, actions[:, i])
        np.testing.assert_array_equal(sub_obs[:, i], single_obs)
        np.testing.assert_array_equal(sub_rewards[:, i], single_rewards.astype(sub_rewards.dtype))
    assert not np.array_equal(sub_obs[:, 0], sub_obs[:, 1]), "the two envs have different seeds"


def test_fault_mode_and_power_loss_in_reset_reach_the_episode():
    """Through the Python constructor: with ``power_loss_in_reset=False`` the episode starts
    with round(23.4 ms / 1 ms) = 23 unpowered steps (power flag 0, currents 0 whatever the
    action); ``controller_trip`` keeps the AMBs' negative stiffness, so the rotor falls faster
    than after a power loss (before the first touch at ~6 ms)."""
    kwargs = {"power_loss_range_s": 0.0234, "power_loss_in_reset": False, "speed_range_hz": 50.0,
              "unbalance_range_gmm": 0.0, "sensor_noise_m": 0.0}
    sensors = {}
    for mode in ("power_loss", "controller_trip"):
        env = gym.make("RotorDrop-v0", fault_mode=mode, **kwargs)
        obs, info = env.reset(seed=2)
        assert obs[19] == 0.0 and not info["power_on"]
        off, trace = 0, []
        while True:
            obs, _, terminated, truncated, info = env.step(np.ones(6, np.float32))
            trace.append(obs[:6].copy())
            if info["power_on"]:
                break
            assert np.all(info["currents_a"] == 0.0) and obs[19] == 0.0
            off += 1
        assert off + 1 == 23, mode        # the 23rd step returns the power
        assert obs[19] == 1.0
        sensors[mode] = np.array(trace)
    # 5 ms: sensor y of every AMB lower under the trip (y / c, negative = down).
    assert np.all(sensors["controller_trip"][4, 1::2] < sensors["power_loss"][4, 1::2])


def test_reset_options_fix_the_scenario_and_unknown_keys_are_rejected():
    env = gym.make("RotorDrop-v0")
    _, info = env.reset(seed=0, options={"speed_hz": 75.0, "unbalance_gmm": 250.0, "phase_deg": 30.0, "power_loss_s": 0.05})
    assert info["speed_hz"] == pytest.approx(75.0)
    assert info["unbalance_gmm"] == pytest.approx(250.0)
    assert info["phase_deg"] == pytest.approx(30.0)
    assert info["power_loss_s"] == pytest.approx(0.05)
    obs, _ = env.reset(seed=0, options={"speed_hz": 75.0})
    assert obs[18] == pytest.approx(75.0 / 150.0, rel=1e-6)     # spin / (2 pi 150 rad/s)
    _, info2 = env.reset(options={"speed_range_hz": (100, 120)})
    assert 100 <= info2["speed_hz"] <= 120
    with pytest.raises(ValueError, match="'options.speed': unknown field `speed`, expected one of `speed_hz`"):
        env.reset(options={"speed": 50})
    with pytest.raises(ValueError, match="'options.power_loss_s': invalid type: boolean"):
        env.reset(options={"power_loss_s": True})
    with pytest.raises(ValueError, match="speed_range_hz"):
        env.reset(options={"speed_range_hz": (100, 50)})


def test_constructor_errors_name_the_argument():
    with pytest.raises(ValueError, match="action_mode"):
        gym.make("RotorDrop-v0", action_mode="torque")
    with pytest.raises(ValueError, match="power_loss_range"):
        gym.make("RotorDrop-v0", power_loss_range_s=(-1, 0.1))
    with pytest.raises(ValueError, match="force_limit"):
        gym.make("RotorDrop-v0", force_limit_n=0.0)
    with pytest.raises(TypeError, match="speed_range"):
        gym.make("RotorDrop-v0", speed_range=(1, 2))


def test_bad_actions_raise_value_errors_naming_the_problem():
    env = gym.make("RotorDrop-v0", **FAST)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"expected shape \(6,\), got \(5,\)"):
        env.step(np.zeros(5, np.float32))
    bad = np.zeros(6, np.float32)
    bad[2] = np.nan
    with pytest.raises(ValueError, match="component 2"):
        env.step(bad)
    venv = gym.make_vec("RotorDrop-v0", num_envs=3, **FAST)
    venv.reset(seed=0)
    a = np.zeros((3, 6), np.float32)
    a[1, 4] = np.inf
    with pytest.raises(ValueError, match="env 1, component 4"):
        venv.step(a)
    # Out-of-range values are clipped: +5 acts as +1.
    e1, e2 = gym.make("RotorDrop-v0", **FAST), gym.make("RotorDrop-v0", **FAST)
    e1.reset(seed=2)
    e2.reset(seed=2)
    np.testing.assert_array_equal(e1.step(np.full(6, 5.0, np.float32))[0], e2.step(np.ones(6, np.float32))[0])


def test_reset_mask_resets_only_the_masked_envs():
    venv = gym.make_vec("RotorDrop-v0", num_envs=3, **FAST)
    obs0, _ = venv.reset(seed=0)
    for _ in range(3):
        obs, *_ = venv.step(np.zeros((3, 6), np.float32))
    obs_masked, info = venv.reset(options={"reset_mask": np.array([False, True, False])})
    np.testing.assert_array_equal(obs_masked[0], obs[0])
    np.testing.assert_array_equal(obs_masked[2], obs[2])
    assert info["elapsed_steps"].tolist() == [3, 0, 3]


def test_lqr_policy_through_the_sb3_adapter_relevitates_the_rotor_at_50_hz():
    """A default RotorDrop-v0 episode (unbalance, phase and power-loss duration drawn from the
    default ranges) at 50 Hz: the LQR through the observation path catches the rotor and holds
    it levitated at the end of the episode."""
    from rotor_gym.sb3 import RotorVecEnv

    venv = RotorVecEnv("RotorDrop-v0", num_envs=1, seed=11)
    venv.set_options({"speed_hz": 50.0})
    policy = LqrPolicy.for_env(venv)
    obs = venv.reset()
    state, start = None, np.array([True])
    levitated_steps = 0
    for _ in range(venv.max_episode_steps):
        action, state = policy.predict(obs, state, episode_start=start)
        obs, rewards, dones, infos = venv.step(action)
        start = dones
        levitated_steps += infos[0]["levitated"]
        if dones[0]:
            break
    end = infos[0]
    assert dones[0] and end["TimeLimit.truncated"] and not end["diverged"]
    assert end["speed_hz"] == pytest.approx(50.0)
    assert end["is_success"] and end["levitated_time_s"] >= 0.05
    assert np.isfinite(end["terminal_observation"]).all()
    assert levitated_steps > 0.5 * venv.max_episode_steps


def test_residual_mode_with_zero_action_matches_the_lqr_policy_in_direct_mode():
    residual = gym.make("RotorDrop-v0", action_mode="residual", **FAST)
    direct = gym.make("RotorDrop-v0", action_mode="direct", **FAST)
    policy = LqrPolicy.for_env(direct)
    o_r, _ = residual.reset(seed=21)
    o_d, _ = direct.reset(seed=21)
    state = None
    for k in range(100):
        action, state = policy.predict(o_d, state, episode_start=k == 0)
        o_d, r_d, *_ = direct.step(action.astype(np.float32))
        o_r, r_r, *_ = residual.step(np.zeros(6, np.float32))
    # Same controller; differences come only from the float32 observation path.
    np.testing.assert_allclose(o_r[:6], o_d[:6], atol=2e-3)
    assert abs(r_r - r_d) < 1e-2


def test_lqr_lifts_the_rotor_from_rest_in_the_levitate_env():
    env = gym.make("RotorLevitate-v0")
    policy = LqrPolicy.for_env(env)
    obs, info = env.reset(seed=0)
    assert not info["levitated"] and obs[1] < -0.9    # resting on the TDBs: sensors ~ -c in y
    state = None
    for k in range(env.spec.max_episode_steps):
        action, state = policy.predict(obs, state, episode_start=k == 0)
        obs, reward, terminated, truncated, info = env.step(action.astype(np.float32))
        if terminated or truncated:
            break
    assert truncated and info["is_success"] and np.abs(obs[:6]).max() < 0.25


def test_sb3_ppo_runs_2048_steps_on_the_adapter():
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from rotor_gym.sb3 import RotorVecEnv

    torch.set_num_threads(1)
    venv = VecNormalize(VecMonitor(RotorVecEnv("RotorDrop-v0", num_envs=4, seed=0, max_episode_steps=100, **FAST)))
    model = PPO("MlpPolicy", venv, n_steps=512, batch_size=256, n_epochs=1, seed=0, verbose=0, stats_window_size=1000)
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(2048)
    # Counted by the wrappers, not by PPO: VecNormalize saw 4 reset observations and 512 steps of
    # 4 envs (its running count starts at 1e-4), the returns of 2048 env-steps; VecMonitor's
    # finished episodes plus the 4 running ones add up to the 2048 env-steps.
    assert venv.obs_rms.count == pytest.approx(4 + 2048 + 1e-4, rel=1e-12)
    assert venv.ret_rms.count == pytest.approx(2048 + 1e-4, rel=1e-12)
    ep_info = model.ep_info_buffer
    monitor = venv.venv
    assert len(ep_info) == monitor.episode_count
    assert sum(e["l"] for e in ep_info) + monitor.episode_lengths.sum() == 2048
    assert len(ep_info) >= 2048 // 4 // 100 * 4 - 4 and all(np.isfinite(e["r"]) for e in ep_info)
    assert all(e["l"] <= 100 for e in ep_info)
    # The policy was trained: every parameter tensor moved.
    assert all(not torch.equal(b, a) for b, a in zip(before, model.policy.parameters()))


def test_sb3_adapter_reports_terminal_observation_and_truncation():
    from rotor_gym.sb3 import RotorVecEnv

    venv = RotorVecEnv("RotorDrop-v0", num_envs=2, seed=3, max_episode_steps=4, **FAST)
    reference = gym.make("RotorDrop-v0", max_episode_steps=4, **FAST)
    obs = venv.reset()
    r_obs, _ = reference.reset(seed=3)
    np.testing.assert_array_equal(obs[0], r_obs)
    for k in range(4):
        obs, rewards, dones, infos = venv.step(np.zeros((2, 6), np.float32))
        r_obs, *_ = reference.step(np.zeros(6, np.float32))
    assert dones.all() and infos[0]["TimeLimit.truncated"]
    np.testing.assert_array_equal(infos[0]["terminal_observation"], r_obs)
    np.testing.assert_array_equal(obs[0], reference.reset()[0])


#: Reset options that make the drop diverge while staying inside the accepted bounds (absurd
#: values such as a 1e25 contact stiffness or 1e6 Hz are refused at construction since issue 16):
#: 1 kHz with 1e5 g mm (0.1 kg m) unbalance — 4e6 N of unbalance force — runs away in the TDBs.
DIVERGING = {"speed_hz": 1000.0, "unbalance_gmm": 1e5}


def test_divergence_ends_the_episode_with_a_finite_observation():
    env = gym.make("RotorDrop-v0", power_loss_range_s=(0.05, 0.05))
    obs, info = env.reset(seed=0, options=DIVERGING)
    assert np.isfinite(obs).all() and info["diverged"]
    obs, reward, terminated, truncated, info = env.step(np.zeros(6, np.float32))
    assert terminated and info["diverged"] and np.isfinite(obs).all() and np.isfinite(reward)
    assert info["reward_termination"] == -100.0


def test_rgb_array_frames_show_the_orbit():
    env = gym.make("RotorDrop-v0", render_mode="rgb_array", **FAST)
    env.reset(seed=0)
    first = env.render()
    assert first.dtype == np.uint8 and first.shape == (200 + 8, 3 * 200, 3)   # three 200 px panels + power strip
    for _ in range(20):
        env.step(np.zeros(6, np.float32))
    later = env.render()
    assert later.shape == first.shape and not np.array_equal(first, later)
    blue = np.all(later == [40, 90, 220], axis=-1)
    assert blue.sum() > 20       # the orbit trail is drawn


def test_privileged_observation_appends_the_model_state():
    from gymnasium.utils.env_checker import check_env

    plain = gym.make("RotorDrop-v0", **FAST)
    privileged = gym.make("RotorDrop-v0", privileged_obs=True, **FAST)
    o_plain, _ = plain.reset(seed=4)
    o_priv, _ = privileged.reset(seed=4)
    n = (o_priv.shape[0] - 21) // 2
    assert o_priv.shape[0] == 21 + 2 * n and n > 20            # Craig-Bampton coordinates and rates
    np.testing.assert_array_equal(o_priv[:21], o_plain)
    check_env(privileged.unwrapped)


def test_a_diverging_env_leaves_the_rest_of_the_batch_untouched():
    """Env 1 is reset at an extreme but valid speed and unbalance and diverges; envs 0 and 2 follow
    exactly the trajectories they have in a batch where env 1 is sane; env 1 ends with
    `diverged`, a finite observation and the penalty, then autoresets."""
    seeds = [40, 41, 42]
    runs = {}
    for label, options in (("diverging", DIVERGING), ("sane", {"speed_hz": 100.0})):
        venv = gym.make_vec("RotorDrop-v0", num_envs=3, **FAST)
        venv.reset(seed=seeds)
        obs, info = venv.reset(seed=seeds, options={"reset_mask": np.array([False, True, False]), **options,
                                                    "power_loss_s": 0.05})
        assert info["diverged"].tolist() == [False, label == "diverging", False]   # diverged during the drop in reset
        out = [obs]
        flags = []
        for a in random_actions(6, n_envs=3):
            obs, reward, terminated, truncated, info = venv.step(a)
            assert np.isfinite(obs).all() and np.isfinite(reward).all()
            out.append(obs)
            flags.append((terminated[1], bool(info["diverged"][1]), reward[1], bool(info["autoreset"][1])))
        runs[label] = (np.array(out), flags)
    diverging, sane = runs["diverging"][0], runs["sane"][0]
    np.testing.assert_array_equal(diverging[:, [0, 2]], sane[:, [0, 2]])
    first = runs["diverging"][1][0]
    assert first[0] and first[1] and first[2] == -100.0          # terminated, diverged, penalty
    assert runs["diverging"][1][1][3]                             # next step: autoreset
    assert not any(f[1] for f in runs["sane"][1])


def test_rotordrop_v1_is_v0_with_the_modal_integrator():
    """Gymnasium versioning: v1 differs from v0 only by its registered arguments (the modal
    contact integrator); v0 keeps HHT, so its trajectories stay reproducible."""
    v0, v1 = gym.make("RotorDrop-v0", **FAST).unwrapped, gym.make("RotorDrop-v1", **FAST).unwrapped
    assert (v0.args["integrator"], v1.args["integrator"]) == ("hht", "modal")
    assert {k: v for k, v in v0.args.items() if k != "integrator"} == {k: v for k, v in v1.args.items() if k != "integrator"}
    venv = gym.make_vec("RotorDrop-v1", num_envs=2, **FAST)
    assert venv.unwrapped._batch.config["integrator"] == "modal"
