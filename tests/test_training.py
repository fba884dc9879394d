"""Training paths (issue 14): a smoke run of each library path (train.py --library sb3 / native,
PPO and SAC) gives a policy that agents/compare.py evaluates; the NEXT_STEP reset step never
enters a native learner's training batch or replay buffer; GAE ignores whatever the reset steps
carry; thread settings are applied and oversubscription is warned about; the native policy file
is loaded without unpickling."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

torch = pytest.importorskip("torch")
import rotor_gym  # noqa: E402,F401  (registers the env ids)

#: Short power losses keep the resets (which simulate the drop) cheap in the small rollouts.
FAST_ENV = {"action_mode": "residual", "power_loss_range_s": (0.02, 0.03)}


def run_train(out: Path, *extra: str, env: dict | None = None) -> subprocess.CompletedProcess:
    cmd = [sys.executable, str(ROOT / "agents" / "train.py"), "--timesteps", "512", "--eval-freq", "512",
           "--eval-episodes", "1", "--seed", "7", "--out", str(out), "--no-progress", *extra]
    return subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=ROOT,
                          env={**os.environ, **(env or {})})


def run_compare(model: Path, json_path: Path) -> dict:
    cmd = [sys.executable, str(ROOT / "agents" / "compare.py"), "--policies", f"lqr,{model}", "--scenarios", "quick",
           "--limit", "1", "--json", str(json_path)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=ROOT).stdout
    assert f"| {model.parent.name} |" in out
    return json.loads(json_path.read_text())


CASES = {
    "sb3-ppo": (["--library", "sb3", "--algo", "ppo", "--n-envs", "4", "-H", "n_steps=128"], "model.zip"),
    "native-ppo": (["--library", "native", "--algo", "ppo", "--n-envs", "4", "-H", "n_steps=64"], "model.pt"),
    "native-sac": (["--library", "native", "--algo", "sac", "--n-envs", "8", "-H", "learning_starts=256",
                    "-H", "gradient_steps=1"], "model.pt"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_smoke_run_gives_a_policy_compare_evaluates(case, tmp_path):
    extra, model_name = CASES[case]
    out = tmp_path / case
    run_train(out, *extra)
    record = json.loads((out / "run.json").read_text())
    assert record["library"] == case.split("-")[0] and record["algo"] == case.split("-")[1]
    assert record["num_timesteps"] >= 512 and record["steps_per_s"] > 0
    split = record["wall_time_split_s"]
    for part in ("env", "inference", "update", "evaluation", "glue", "total"):
        assert split[part] >= 0.0, part
    assert split["env"] > 0 and split["update"] > 0 and split["inference"] > 0
    parts = sum(split[p] for p in ("env", "inference", "update", "evaluation", "glue"))
    assert parts == pytest.approx(split["total"], rel=1e-3, abs=1e-3)
    assert split["total"] <= record["wall_time_s"] * 1.05 + 0.5
    assert (out / "eval_curve.csv").read_text().startswith("timesteps,mean_return")
    assert (out / model_name).is_file()
    report = run_compare(out / model_name, tmp_path / "r.json")
    m = report["policies"][out.name]
    assert 0.0 <= m["success_rate"] <= 1.0 and m["peak_current_a"] <= 10.0 + 1e-9
    assert m["action_mode"] == "residual"


def test_native_policy_acts_as_the_trained_network(tmp_path):
    import gymnasium as gym

    from agents.common import load_policy
    from agents.learners import policy_file
    from agents.learners.ppo import PPO, PPOConfig

    venv = gym.make_vec("RotorDrop-v0", num_envs=2, **FAST_ENV)
    ppo = PPO(venv, PPOConfig(n_envs=2, n_steps=4), seed=3)
    with torch.no_grad():
        for p in ppo.model.pi.parameters():
            p.add_(torch.randn(p.shape) * 0.5)   # a network whose actions reach the clip
    net, spec = ppo.policy_export()
    policy_file.save(tmp_path, net, spec)
    (tmp_path / "run.json").write_text(json.dumps({"env_id": "RotorDrop-v0", "action_mode": "residual"}))
    with pytest.warns(UserWarning, match="outside"):
        policy = load_policy(tmp_path / "model.pt")
    obs = np.random.default_rng(0).normal(0, 2, (16, 21)).astype(np.float32)
    expected = ppo.act_deterministic(obs)
    got, _ = policy.predict(obs, deterministic=True)
    np.testing.assert_array_equal(got, expected)
    assert np.abs(got).max() == 1.0          # clipped like SB3's predict
    assert policy.predict(obs[0])[0].shape == (6,)


def test_native_policy_file_is_never_unpickled(tmp_path):
    import pickle

    from agents.common import PolicyFileError, load_policy
    from agents.learners import policy_file

    net = policy_file.mlp(21, [8], 6, "tanh")
    policy_file.save(tmp_path, net, policy_file.spec("ppo", 21, 6, [8], "tanh", "clip"))
    marker = tmp_path / "ran"

    class Evil:
        def __reduce__(self):
            return (os.system, (f"touch {marker}",))

    torch.save({"0.weight": Evil()}, tmp_path / "model.pt", pickle_protocol=pickle.DEFAULT_PROTOCOL)
    with pytest.raises(PolicyFileError, match="refused"):
        load_policy(tmp_path / "model.pt", *_spaces())
    assert not marker.exists()
    policy_file.save(tmp_path, net, policy_file.spec("ppo", 21, 6, [8], "tanh", "clip"))
    spec = json.loads((tmp_path / "policy.json").read_text())
    for key, value, match in (("activation", "os.system", "activation"), ("output", "exec", "output"),
                              ("hidden", [8, 0], "hidden"), ("obs_dim", 20, "observation shape")):
        (tmp_path / "policy.json").write_text(json.dumps({**spec, key: value}))
        with pytest.raises(PolicyFileError, match=match):
            load_policy(tmp_path / "model.pt", *_spaces())
    (tmp_path / "policy.json").write_text(json.dumps({**spec, "hidden": [16]}))
    with pytest.raises(PolicyFileError, match="do not fit"):
        load_policy(tmp_path / "model.pt", *_spaces())


def _spaces():
    from gymnasium import spaces

    return spaces.Box(-10, 10, (21,), np.float32), spaces.Box(-1, 1, (6,), np.float32)


class RecordingVenv:
    """The native vector env, recording each step's info['autoreset'] and returned observation."""

    def __init__(self, venv):
        self.venv = venv
        self.single_observation_space = venv.single_observation_space
        self.single_action_space = venv.single_action_space
        self.max_episode_steps = venv.max_episode_steps
        self.autoreset, self.obs_in, self.final_obs, self.masked_resets = [], [], [], []
        self._last = None

    def reset(self, **kw):
        obs, info = self.venv.reset(**kw)
        if "reset_mask" in (kw.get("options") or {}):
            self.masked_resets.append((len(self.obs_in), kw["options"]["reset_mask"].copy()))
        self._last = obs
        return obs, info

    def step(self, action):
        self.obs_in.append(self._last.copy())
        obs, r, term, trunc, info = self.venv.step(action)
        self.autoreset.append(np.asarray(info["autoreset"], bool).copy())
        self.final_obs.append(np.where((term | trunc)[:, None], obs, np.nan))
        self._last = obs
        return obs, r, term, trunc, info


def tiny_venv(n: int, steps: int) -> RecordingVenv:
    import gymnasium as gym

    return RecordingVenv(gym.make_vec("RotorDrop-v0", num_envs=n, max_episode_steps=steps, **FAST_ENV))


def test_next_step_reset_step_never_enters_the_ppo_batch():
    from agents.learners.ppo import PPO, PPOConfig

    venv = tiny_venv(3, 4)                 # episodes of 4 steps: 2 resets per env in a 12-step rollout
    ppo = PPO(venv, PPOConfig(n_envs=3, n_steps=12, stagger_first_episodes=False), seed=5)
    ppo.start(5)
    rollout = ppo.collect()
    auto = np.array(venv.autoreset)        # (12, 3): the env's own marks of its reset steps
    assert auto.sum() >= 6
    np.testing.assert_array_equal(rollout.valid.numpy() > 0, ~auto)
    obs, act, logp, adv, ret = ppo.training_batch(rollout)
    assert obs.shape[0] == int((~auto).sum()) == ppo.num_timesteps
    reset_inputs = np.array(venv.obs_in)[auto]          # what the policy saw at the reset steps
    batch = obs.numpy()
    for x in reset_inputs:
        assert not (np.abs(batch - x).max(axis=1) == 0).any(), "a reset step's observation is in the batch"
    np.testing.assert_array_equal(batch, np.array(venv.obs_in)[~auto])
    # Episode statistics count 4 steps per episode, not 5.
    assert ppo.log.finished and all(length == 4 for _, length, _, _ in ppo.log.finished)


@pytest.mark.parametrize("groups", [0, 2])
def test_staggered_first_episodes_are_cut_bootstrapped_and_reset_at_once(groups):
    from agents.learners.ppo import PPO, PPOConfig

    venv = tiny_venv(4, 6)
    ppo = PPO(venv, PPOConfig(n_envs=4, n_steps=16, stagger_groups=groups), seed=11)
    ppo.start(11)
    cut_at = ppo._cut_at.copy()
    if groups:
        np.testing.assert_array_equal(cut_at, [0, 3, 0, 3])       # group 1 cut at half the horizon, together
    else:
        assert ((1 <= cut_at) & (cut_at <= 6)).all()
    rollout = ppo.collect()
    auto = np.array(venv.autoreset)
    np.testing.assert_array_equal(rollout.valid.numpy() > 0, ~auto)        # still only NEXT_STEP steps invalid
    obs, *_ = ppo.training_batch(rollout)
    np.testing.assert_array_equal(obs.numpy(), np.array(venv.obs_in)[~auto])
    done, term = rollout.dones.numpy(), rollout.terminated.numpy()
    cuts = [i for i in range(4) if 0 < cut_at[i] < 6]
    if groups:
        assert cuts == [1, 3] and [m.tolist() for _, m in venv.masked_resets] == [[False, True, False, True]]
    for i in cuts:                    # env i's first episode ends at step cut_at - 1 (a cut, not the env's end)
        t = cut_at[i] - 1
        assert done[t, i] == 1 and term[t, i] == 1 and not auto[t + 1, i]
        assert any(step == t + 1 and mask[i] for step, mask in venv.masked_resets)
    assert all(length == 6 for _, length, _, _ in ppo.log.finished)        # cut episodes are not logged
    assert (ppo._cut_at == 0).all()


def test_gae_ignores_reset_steps_and_bootstraps_truncation_from_the_final_observation():
    from agents.learners.ppo import Rollout, gae

    T, N, g, lam = 6, 2, 0.9, 0.8
    rng = np.random.default_rng(1)
    rew = torch.tensor(rng.normal(size=(T, N)), dtype=torch.float32)
    val = torch.tensor(rng.normal(size=(T, N)), dtype=torch.float32)
    term, done, valid = torch.zeros(T, N), torch.zeros(T, N), torch.ones(T, N)
    done[2, 0] = 1.0                         # env 0 truncated at t=2: t=3 is its reset step
    valid[3, 0] = 0.0
    done[1, 1] = term[1, 1] = 1.0            # env 1 terminated at t=1: t=2 is its reset step
    valid[2, 1] = 0.0
    last = torch.tensor([0.3, -0.2])
    base = Rollout(None, None, None, val, rew, term, done, valid, last)
    adv, _ = gae(base, g, lam)
    # Garbage at the reset steps (their reward is 0 in the env; anything here) changes no valid advantage...
    rew2, val2 = rew.clone(), val.clone()
    rew2[3, 0], rew2[2, 1] = 1e6, -1e6
    adv2, _ = gae(Rollout(None, None, None, val2, rew2, term, done, valid, last), g, lam)
    np.testing.assert_allclose(adv2[valid > 0], adv[valid > 0], rtol=1e-6)
    assert adv[3, 0] == 0 and adv[2, 1] == 0
    # ... except through the bootstrap of the truncated step: V(final obs) is the value stored for the reset step.
    np.testing.assert_allclose(adv[2, 0], rew[2, 0] + g * val[3, 0] - val[2, 0], rtol=1e-6)
    np.testing.assert_allclose(adv[1, 1], rew[1, 1] - val[1, 1], rtol=1e-6)        # terminated: no bootstrap
    # A plain step: the GAE recursion.
    d10 = rew[1, 0] + g * val[2, 0] - val[1, 0]
    np.testing.assert_allclose(adv[1, 0], d10 + g * lam * adv[2, 0], rtol=1e-5)


def test_next_step_reset_step_never_enters_the_sac_replay_buffer():
    from agents.learners.sac import SAC, SACConfig

    venv = tiny_venv(3, 4)
    sac = SAC(venv, SACConfig(n_envs=3, buffer_size=100, learning_starts=10_000, batch_size=4), seed=2)
    sac.learn(27)                          # 9 valid steps per env: two reset steps each (t = 4, 9)
    auto = np.array(venv.autoreset)
    stored = sac.buf_pos
    assert stored == int((~auto).sum()) == sac.num_timesteps and auto.sum() >= 4
    obs_in = np.array(venv.obs_in)
    np.testing.assert_array_equal(sac.buf_obs[:stored].numpy(), obs_in[~auto])
    # Transitions that ended an episode carry the final observation (returned in the done step) as next_obs.
    finals = np.array(venv.final_obs)[~auto]
    ended = ~np.isnan(finals[:, 0])
    assert ended.sum() >= 4
    np.testing.assert_array_equal(sac.buf_next[:stored].numpy()[ended], finals[ended])


def test_thread_settings_are_applied(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                                           "RAYON_NUM_THREADS")}
    out = tmp_path / "run"
    cmd = [sys.executable, str(ROOT / "agents" / "train.py"), "--library", "native", "--timesteps", "256",
           "--n-envs", "4", "-H", "n_steps=64", "-H", "n_epochs=1", "--eval-freq", "100000", "--out", str(out),
           "--no-progress"]
    res = subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=ROOT, env=env)
    assert "Oversubscription" not in res.stderr
    threads = json.loads((out / "run.json").read_text())["threads"]
    assert threads["torch_threads"] == 1 and threads["torch_interop_threads"] == 1
    assert threads["OMP_NUM_THREADS"] == threads["MKL_NUM_THREADS"] == threads["OPENBLAS_NUM_THREADS"] == "1"
    # A user's choice is kept, and warned about when it oversubscribes the cores: train.py's own
    # thread setup (the first lines of its main), in a fresh process.
    cores = len(os.sched_getaffinity(0))
    code = ("import json, agents.train as t; "
            "print(json.dumps(t.setup_threads(t.parse_args(['--torch-threads', '2', '--library', 'native']))))")
    res = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, cwd=ROOT,
                         env={**env, "OMP_NUM_THREADS": "3", "RAYON_NUM_THREADS": str(cores)})
    threads = json.loads(res.stdout.strip().splitlines()[-1])
    assert threads["OMP_NUM_THREADS"] == "3" and threads["torch_threads"] == 2 and threads["MKL_NUM_THREADS"] == "1"
    assert threads["torch_interop_threads"] == 1
    assert "OversubscriptionWarning" in res.stderr and "torch uses 2 threads" in res.stderr
    assert "OMP_NUM_THREADS=3" in res.stderr


def test_oversubscription_check(monkeypatch):
    from agents.learners import threads

    monkeypatch.setattr(threads, "cpu_cores", lambda: 2)
    for var in threads.BLAS_VARS:
        monkeypatch.setenv(var, "1")
    monkeypatch.setenv("RAYON_NUM_THREADS", "2")
    assert threads.check_oversubscription(1, warn=False) == []
    assert len(threads.check_oversubscription(2, warn=False)) == 1
    monkeypatch.setenv("RAYON_NUM_THREADS", "4")
    assert any("RAYON_NUM_THREADS=4" in p for p in threads.check_oversubscription(1, warn=False))
    monkeypatch.setenv("RAYON_NUM_THREADS", "2")
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")
    with pytest.warns(threads.OversubscriptionWarning, match="OPENBLAS_NUM_THREADS=2"):
        threads.check_oversubscription(1)


def test_shipped_native_policy_loads_without_warning_and_compare_parses_it():
    import warnings

    from agents import compare
    from agents.common import load_policy

    path = ROOT / "agents" / "policies" / "ppo-drop-residual-native" / "model.pt"
    record = json.loads(path.with_name("run.json").read_text())
    assert record["library"] == "native" and record["command"].startswith("train.py --library native")
    assert record["steps_per_s"] > 0 and set(record["wall_time_split_s"]) >= {"env", "inference", "update", "glue"}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        policy = load_policy(path)
    action, _ = policy.predict(np.zeros(21, np.float32))
    assert action.shape == (6,) and np.all(np.abs(action) <= 1.0)
    (lqr, learned), = [compare.parse_policies(f"lqr,{path}")]
    assert learned.name == "ppo-drop-residual-native" and learned.action_mode == "residual"


@pytest.mark.parametrize("item, message", [
    ("bogus=1", "unexpected keyword argument 'bogus'"),
    ("reset_bank=-1", "'reset_bank'"),
    ('reward_weights={"forc": 1}', "'reward_weights.forc'"),
    ('reward_weights={"force": "x"}', "'reward_weights.force'"),
    ("reset_bank=abc", "--env-kwarg reset_bank: not a JSON value"),
    ("action_mode=1", "use --action-mode"),
    ("reset_bank", "expected KEY=VALUE"),
])
def test_bad_env_kwarg_is_refused_before_training(item, message, capsys, tmp_path):
    from agents import train

    with pytest.raises(SystemExit) as e:
        train.parse_args(["--env", "RotorDrop-v1", "--env-kwarg", item, "--out", str(tmp_path / "x")])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "--env-kwarg" in err and message in err
    assert not (tmp_path / "x").exists()


def test_env_kwargs_reach_training_and_evaluation_envs_on_v1(tmp_path):
    out = tmp_path / "v1"
    run_train(out, "--env", "RotorDrop-v1", "--n-envs", "4", "-H", "n_steps=64", "--timesteps", "256",
              "--eval-freq", "256", "--env-kwarg", "reset_bank=4", "--env-kwarg", 'reward_weights={"force": 3.0}',
              "--env-kwarg", "power_loss_range_s=[0.02, 0.03]")
    record = json.loads((out / "run.json").read_text())
    assert record["env_id"] == "RotorDrop-v1" and record["hyperparameters_entry"] == "RotorDrop-v0"
    assert record["env_kwargs"] == {"reset_bank": 4, "reward_weights": {"force": 3.0}, "power_loss_range_s": [0.02, 0.03]}
    cfg = record["env_config"]
    assert cfg["integrator"] == "modal" and cfg["reset_bank"] == 4 and cfg["reward_weights"]["force"] == 3.0
    assert cfg["reward_weights"]["levitated"] == 1.0 and list(cfg["power_loss_range_s"]) == [0.02, 0.03]
    assert (out / "evaluations.npz").is_file() and (out / "model.zip").is_file()
