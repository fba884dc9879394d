#!/usr/bin/env python3
"""Training throughput side by side: SB3 vs the native learners vs library candidates on the
same env settings, in one process, windows interleaved round-robin (A B C A B C ...), medians.

    python agents/bench_training.py --candidates env,sb3-ppo,native-ppo --windows 3 --json out.json

Every candidate trains (its own policy, exploring) on ``RotorDrop-v0`` in ``--action-mode``;
a window runs it for ``--window`` env transitions (rounded up to its rollout) and counts the
transitions it learned from (reset steps of a NEXT_STEP batch not counted). Thread settings:
OMP/MKL/OPENBLAS = 1 (set here before NumPy), torch 1 intra-op + 1 inter-op thread, the Rust
pool on all cores. Candidates:

- ``env``: the native vector env alone (128 envs, Gaussian residual actions of std 0.37, as
  the initial PPO policy explores) — the env-bound ceiling;
- ``env16``: the same with 16 envs (SB3 PPO's batch);
- ``sb3-ppo`` / ``sb3-sac``: stable-baselines3 with agents/hyperparams/{ppo,sac}.yml on
  ``RotorVecEnv`` + ``VecMonitor`` (what train.py --library sb3 runs);
- ``sb3-ppo-128``: SB3 PPO with the native learner's batch (128 envs x 32 steps, 1024-sample
  minibatches);
- ``native-ppo`` / ``native-sac``: agents/learners (train.py --library native);
- ``skrl-ppo``: skrl 2 PPO (same network, batch and epochs as native-ppo) on the native
  vector env in SAME_STEP mode (skrl has no NEXT_STEP handling);
- ``torchrl-ppo``: torchrl ``SyncDataCollector`` + ``ClipPPOLoss`` + ``GAE`` over a batched
  ``EnvBase`` on the Rust batch (same-step autoreset, reset observations served from it);
- ``sbx-ppo`` / ``sbx-sac``: SBX (SB3 on JAX) with the SB3 hyperparameters on ``RotorVecEnv``;
- ``env-zero``: ``env`` with zero residual actions (what ``rotor-gym bench`` measures);
- ``native-ppo:KEY=VALUE...``: a native learner with hyperparameters overridden;
- ``<candidate>@null`` (sb3-ppo, sb3-sac, native-ppo, native-sac, skrl-ppo, torchrl-ppo,
  sbx-ppo, sbx-sac): the same learner on a stand-in batch that simulates nothing (random
  observations, 300-step episodes) — the learner-bound ceiling, i.e. the throughput if the env
  were free.

The split columns (env / inference / update / glue, shares of the window's wall time) come from
timers around the env's step, the policy's forward pass while collecting, and the update (for
torchrl "inference" is the collector's time outside the env; SBX is not split).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

for _v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_v, "1")
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

ENV_ID = "RotorDrop-v0"


class Candidate:
    name = ""
    split: Any = None

    def run(self, steps: int) -> int:
        raise NotImplementedError

    def parts(self) -> dict[str, float]:
        return dict(self.split.parts) if self.split is not None else {}


class EnvOnly(Candidate):
    def __init__(self, mode: str, n: int, seed: int, std: float = 0.37):
        import gymnasium as gym

        self.name = ("env" if n == 128 else f"env{n}") + ("-zero" if std == 0 else "")
        self.venv = gym.make_vec(ENV_ID, num_envs=n, action_mode=mode)
        self.venv.reset(seed=seed)
        self.rng = np.random.default_rng(seed)
        self.n, self.prev, self.std = n, np.zeros(n, bool), std

    def run(self, steps: int) -> int:
        done = 0
        while done < steps:
            a = np.clip(self.rng.normal(0.0, self.std, (self.n, 6)), -1, 1).astype(np.float32)
            _, _, term, trunc, _ = self.venv.step(a)
            done += int((~self.prev).sum())
            self.prev = term | trunc
        return done


class NullBatch:
    """Stands in for the Rust batch (``@null`` candidates): random observations, zero reward,
    episodes of 300 steps staggered over the envs, no simulation — the learner's own ceiling."""

    def __init__(self, n: int, autoreset: str, seed: int):
        self.num_envs, self.obs_dim, self.n_actions = n, 21, 6
        self.rng = np.random.default_rng(seed)
        self.t = np.arange(n) % 300
        self.autoreset = autoreset
        self.prev = np.zeros(n, bool)

    def _info(self, done: np.ndarray) -> dict[str, np.ndarray]:
        z = np.zeros(self.num_envs, bool)
        return {"is_success": z, "levitated": z, "power_on": ~z, "diverged": z, "autoreset": self.prev.copy(),
                "final_obs": self.rng.normal(size=(self.num_envs, 21)).astype(np.float32), "has_final": done}

    def reset(self, seeds: Any = None, mask: Any = None, options: Any = None) -> Any:
        return self.rng.normal(size=(self.num_envs, 21)).astype(np.float32), self._info(np.zeros(self.num_envs, bool))

    def step(self, actions: Any) -> Any:
        self.t += 1
        trunc = self.t % 300 == 0
        if self.autoreset == "next_step":
            trunc &= ~self.prev
        info = self._info(trunc)
        self.prev = trunc.copy()
        obs = self.rng.normal(size=(self.num_envs, 21)).astype(np.float32)
        return obs, np.zeros(self.num_envs), np.zeros(self.num_envs, bool), trunc, info


def nullify(env: Any, autoreset: str, seed: int) -> None:
    env._batch = NullBatch(env.num_envs, autoreset, seed)


class SB3(Candidate):
    def __init__(self, algo: str, mode: str, seed: int, n_envs: int | None = None, overrides: dict | None = None,
                 library: str = "sb3", null: bool = False):
        from stable_baselines3.common.vec_env import VecMonitor

        from agents.common import algo_class, load_hyperparams
        from agents.learners.common import WallSplit
        from agents.learners.sb3_timing import instrument
        from agents.train import model_kwargs
        from rotor_gym.sb3 import RotorVecEnv

        hp = load_hyperparams(algo, ENV_ID)
        hp.update(overrides or {})
        n = n_envs or int(hp["n_envs"])
        self.name = f"{library}-{algo}" + ("" if n_envs is None else f"-{n}")
        inner = RotorVecEnv(ENV_ID, num_envs=n, seed=seed, action_mode=mode)
        if null:
            nullify(inner, "same_step", seed)
            self.name += "@null"
        venv = VecMonitor(inner)
        kw = model_kwargs(algo, hp, 6)
        if "learning_starts" in kw:
            kw["learning_starts"] = 1000
        if library == "sbx":
            import sbx

            cls = {"ppo": sbx.PPO, "sac": sbx.SAC}[algo]
            kw["policy_kwargs"].pop("activation_fn", None)
            kw["policy_kwargs"].pop("log_std_init", None) if algo != "ppo" else None
            self.model = cls("MlpPolicy", venv, seed=seed, verbose=0, **kw)
        else:
            self.model = algo_class(algo)("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, **kw)
        self.split = WallSplit()
        if library == "sb3":
            instrument(self.model, inner, self.split)
        self.first = True

    def run(self, steps: int) -> int:
        before = self.model.num_timesteps
        self.model.learn(steps, reset_num_timesteps=self.first)
        self.first = False
        return self.model.num_timesteps - before


class Native(Candidate):
    def __init__(self, algo: str, mode: str, seed: int, overrides: dict[str, Any] | None = None, null: bool = False):
        import gymnasium as gym

        from agents.train import load_native_hyperparams

        hp = load_native_hyperparams(algo, ENV_ID)
        hp.update(overrides or {})
        self.name = f"native-{algo}" + "".join(f":{k}={v}" for k, v in (overrides or {}).items())
        if algo == "ppo":
            from agents.learners.ppo import PPO, PPOConfig

            cfg: Any = PPOConfig.from_dict(hp)
            cls: Any = PPO
        else:
            from agents.learners.sac import SAC, SACConfig

            hp["learning_starts"] = 1000
            cfg, cls = SACConfig.from_dict(hp), SAC
        venv = gym.make_vec(ENV_ID, num_envs=cfg.n_envs, action_mode=mode)
        if null:
            nullify(venv, "next_step", seed)
            self.name += "@null"
        self.learner = cls(venv, cfg, seed)
        self.split = self.learner.split

    def run(self, steps: int) -> int:
        before = self.learner.num_timesteps
        self.learner.learn(before + steps)
        return self.learner.num_timesteps - before


class Skrl(Candidate):
    def __init__(self, mode: str, seed: int, null: bool = False):
        import gymnasium as gym
        import torch
        from gymnasium.vector import AutoresetMode
        from skrl.agents.torch.ppo import PPO, PPO_CFG
        from skrl.envs.wrappers.torch import wrap_env
        from skrl.memories.torch import RandomMemory
        from skrl.utils.model_instantiators.torch import deterministic_model, gaussian_model

        from agents.learners.common import WallSplit

        self.name = "skrl-ppo"
        n, rollouts = 128, 32
        venv = gym.make_vec(ENV_ID, num_envs=n, action_mode=mode, autoreset_mode=AutoresetMode.SAME_STEP)
        if null:
            nullify(venv, "disabled", seed)
            self.name += "@null"
        self.split = WallSplit()
        step = venv.step

        def timed_step(a: Any) -> Any:
            with self.split("env"):
                return step(a)

        venv.step = timed_step
        env = wrap_env(venv, wrapper="gymnasium")
        env._seed = seed
        net = [{"name": "net", "input": "OBSERVATIONS", "layers": [64, 64], "activations": "tanh"}]
        models = {"policy": gaussian_model(observation_space=env.observation_space, action_space=env.action_space,
                                           device="cpu", clip_actions=True, initial_log_std=-1.0, network=net,
                                           output="ACTIONS"),
                  "value": deterministic_model(observation_space=env.observation_space, action_space=env.action_space,
                                               device="cpu", network=net, output="ONE")}
        cfg = PPO_CFG(rollouts=rollouts, learning_epochs=10, mini_batches=4, learning_rate=3e-4, discount_factor=0.99,
                      gae_lambda=0.95, ratio_clip=0.2,
                      grad_norm_clip=0.5, entropy_loss_scale=0.0, value_loss_scale=0.5)
        cfg.experiment.write_interval = 0
        cfg.experiment.checkpoint_interval = 0
        memory = RandomMemory(memory_size=rollouts, num_envs=n, device="cpu")
        self.agent = PPO(models=models, memory=memory, observation_space=env.observation_space,
                         action_space=env.action_space, device="cpu", cfg=cfg)
        self.agent.init()
        self.agent.enable_training_mode(True)
        self.env, self.n, self.t = env, n, 0
        self.obs, _ = env.reset()
        update = self.agent.update

        def timed_update(*a: Any, **k: Any) -> Any:
            with self.split("update"):
                return update(*a, **k)

        self.agent.update = timed_update
        act = self.agent.act

        def timed_act(*a: Any, **k: Any) -> Any:
            with self.split("inference"):
                return act(*a, **k)

        self.agent.act = timed_act
        self.torch = torch

    def run(self, steps: int) -> int:
        done, T = 0, 10 ** 9
        while done < steps:
            self.agent.pre_interaction(timestep=self.t, timesteps=T)
            with self.torch.no_grad():
                actions, _ = self.agent.act(self.obs, None, timestep=self.t, timesteps=T)
                nxt, rew, term, trunc, info = self.env.step(actions)
                self.agent.record_transition(observations=self.obs, states=None, actions=actions, rewards=rew,
                                             next_observations=nxt, next_states=None, terminated=term,
                                             truncated=trunc, infos=info, timestep=self.t, timesteps=T)
            self.agent.post_interaction(timestep=self.t, timesteps=T)
            self.obs = nxt
            self.t += 1
            done += self.n
        return done


def torchrl_env(mode: str, n: int, seed: int, null: bool = False) -> Any:
    """A batched torchrl ``EnvBase`` over the Rust batch (same-step autoreset inside Rust; the
    reset observations of the ended envs are served by ``_reset`` without another call)."""
    import gymnasium as gym
    import torch
    from tensordict import TensorDict
    from torchrl.data import Bounded, Categorical, Composite, Unbounded
    from torchrl.envs import EnvBase

    from rotor_gym.envs.config import attach_batch, env_args

    class RotorBatchEnv(EnvBase):
        def __init__(self) -> None:
            super().__init__(batch_size=torch.Size([n]), device="cpu")
            holder = type("H", (), {})()
            attach_batch(holder, env_args("drop", {"action_mode": mode}, "RotorBatchEnv"), n, "same_step",
                         gym.spec(ENV_ID).max_episode_steps)
            self.batch = NullBatch(n, "same_step", seed) if null else holder._batch
            self.observation_spec = Composite(observation=Unbounded(shape=(n, self.batch.obs_dim)), shape=(n,))
            self.action_spec = Bounded(-1.0, 1.0, shape=(n, 6))
            self.reward_spec = Unbounded(shape=(n, 1))
            self.done_spec = Composite(done=Categorical(2, shape=(n, 1), dtype=torch.bool),
                                       terminated=Categorical(2, shape=(n, 1), dtype=torch.bool),
                                       truncated=Categorical(2, shape=(n, 1), dtype=torch.bool), shape=(n,))
            self._next_obs: Any = None
            self._first = True
            self.env_time = 0.0

        def _reset(self, td: Any) -> Any:
            t = time.perf_counter()
            if self._first:
                obs, _ = self.batch.reset(seeds=[seed + i for i in range(n)])
                self._next_obs = torch.from_numpy(obs)
                self._first = False
            self.env_time += time.perf_counter() - t
            z = torch.zeros(n, 1, dtype=torch.bool)
            return TensorDict({"observation": self._next_obs.clone(), "done": z, "terminated": z.clone(),
                               "truncated": z.clone()}, batch_size=[n])

        def _step(self, td: Any) -> Any:
            t = time.perf_counter()
            obs, rew, term, trunc, info = self.batch.step(td["action"].numpy().astype(np.float64))
            self.env_time += time.perf_counter() - t
            done = term | trunc
            self._next_obs = torch.from_numpy(obs)
            out_obs = self._next_obs.clone()
            if done.any():
                final = torch.from_numpy(np.asarray(info["final_obs"], np.float32))
                d = torch.from_numpy(done)
                out_obs[d] = final[d]
            return TensorDict({"observation": out_obs, "reward": torch.from_numpy(rew.astype(np.float32)).unsqueeze(-1),
                               "done": torch.from_numpy(done).unsqueeze(-1),
                               "terminated": torch.from_numpy(term).unsqueeze(-1),
                               "truncated": torch.from_numpy(trunc).unsqueeze(-1)}, batch_size=[n])

        def _set_seed(self, s: Any) -> None:
            pass

    return RotorBatchEnv()


class TorchRL(Candidate):
    def __init__(self, mode: str, seed: int, null: bool = False):
        import torch
        from tensordict.nn import TensorDictModule
        from torchrl.collectors import Collector as SyncDataCollector
        from torchrl.data import LazyTensorStorage, ReplayBuffer
        from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
        from torchrl.modules import MLP, ProbabilisticActor, ValueOperator
        from torchrl.modules.distributions import IndependentNormal
        from torchrl.objectives import ClipPPOLoss
        from torchrl.objectives.value import GAE

        from agents.learners.common import WallSplit

        self.name = "torchrl-ppo" + ("@null" if null else "")
        n, T = 128, 32
        self.env = torchrl_env(mode, n, seed, null)

        class Mean(torch.nn.Module):
            def __init__(self) -> None:
                super().__init__()
                self.mlp = MLP(in_features=21, out_features=6, num_cells=[64, 64], activation_class=torch.nn.Tanh)
                self.log_std = torch.nn.Parameter(torch.full((6,), -1.0))

            def forward(self, x: Any) -> Any:
                loc = self.mlp(x)
                return loc, self.log_std.exp().expand_as(loc)

        actor = ProbabilisticActor(TensorDictModule(Mean(), in_keys=["observation"], out_keys=["loc", "scale"]),
                                   in_keys=["loc", "scale"], distribution_class=IndependentNormal,
                                   return_log_prob=True, spec=self.env.action_spec)
        critic = ValueOperator(MLP(in_features=21, out_features=1, num_cells=[64, 64], activation_class=torch.nn.Tanh),
                               in_keys=["observation"])
        self.collector = SyncDataCollector(self.env, actor, frames_per_batch=n * T, total_frames=-1, device="cpu")
        self.gae = GAE(gamma=0.99, lmbda=0.95, value_network=critic, average_gae=False)
        self.loss = ClipPPOLoss(actor, critic, clip_epsilon=0.2, entropy_bonus=False, critic_coeff=0.5,
                                normalize_advantage=True)
        self.opt = torch.optim.Adam(self.loss.parameters(), lr=3e-4, eps=1e-5)
        self.rb = ReplayBuffer(storage=LazyTensorStorage(n * T), sampler=SamplerWithoutReplacement(),
                               batch_size=n * T // 4)
        self.iter = iter(self.collector)
        self.split = WallSplit()
        self.torch = torch

    def run(self, steps: int) -> int:
        done = 0
        while done < steps:
            e0 = self.env.env_time
            t = time.perf_counter()
            data = next(self.iter)
            collect = time.perf_counter() - t
            self.split.parts["env"] += self.env.env_time - e0
            self.split.parts["inference"] += collect - (self.env.env_time - e0)   # collector's policy + glue
            with self.split("update"):
                for _ in range(10):
                    with self.torch.no_grad():
                        self.gae(data)
                    self.rb.extend(data.reshape(-1))
                    for _ in range(4):
                        mb = self.rb.sample()
                        losses = self.loss(mb)
                        loss = losses["loss_objective"] + losses["loss_critic"]
                        self.opt.zero_grad()
                        loss.backward()
                        self.torch.nn.utils.clip_grad_norm_(self.loss.parameters(), 0.5)
                        self.opt.step()
            done += data.numel()
        return done


def make(name: str, mode: str, seed: int) -> Candidate:
    if name.endswith("@null"):
        base = name[:-5]
        if base in ("sb3-ppo", "sb3-sac"):
            return SB3(base[4:], mode, seed, null=True)
        if base in ("native-ppo", "native-sac"):
            return Native(base[7:], mode, seed, null=True)
        if base in ("sbx-ppo", "sbx-sac"):
            return SB3(base[4:], mode, seed, library="sbx", null=True)
        if base == "skrl-ppo":
            return Skrl(mode, seed, null=True)
        if base == "torchrl-ppo":
            return TorchRL(mode, seed, null=True)
        raise ValueError(f"no null-env variant of {base!r}")
    if name == "env-zero":
        return EnvOnly(mode, 128, seed, std=0.0)
    if name.startswith(("native-ppo:", "native-sac:")):
        # e.g. native-sac:gradient_steps=2:batch_size=512 (integer or float overrides)
        base, *items = name.split(":")
        over = {k: (float(v) if "." in v or "e" in v else int(v)) for k, v in (i.split("=") for i in items)}
        return Native(base[7:], mode, seed, over)
    if name == "env":
        return EnvOnly(mode, 128, seed)
    if name == "env16":
        return EnvOnly(mode, 16, seed)
    if name in ("sb3-ppo", "sb3-sac"):
        return SB3(name[4:], mode, seed)
    if name == "sb3-ppo-128":
        return SB3("ppo", mode, seed, n_envs=128, overrides={"n_steps": 32, "batch_size": 1024})
    if name == "sbx-ppo":
        return SB3("ppo", mode, seed, library="sbx")
    if name == "sbx-sac":
        return SB3("sac", mode, seed, library="sbx")
    if name in ("native-ppo", "native-sac"):
        return Native(name[7:], mode, seed)
    if name == "skrl-ppo":
        return Skrl(mode, seed)
    if name == "torchrl-ppo":
        return TorchRL(mode, seed)
    raise ValueError(f"unknown candidate {name!r}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--candidates", default="env,sb3-ppo,native-ppo")
    ap.add_argument("--action-mode", default="residual", choices=["residual", "direct"])
    ap.add_argument("--windows", type=int, default=3)
    ap.add_argument("--window", type=int, default=38_912, help="env transitions per window (default: one 300-step "
                                                                "episode cycle of 128 envs)")
    ap.add_argument("--warmup", type=int, default=8_192)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    import torch

    from agents.learners.threads import apply_torch_threads, check_oversubscription, thread_record

    apply_torch_threads(1)
    check_oversubscription(1)
    import rotor_gym  # noqa: F401

    names = [c.strip() for c in args.candidates.split(",") if c.strip()]
    cands = []
    for i, name in enumerate(names):
        c = make(name, args.action_mode, 1000 * (i + 1) + args.seed)
        t = time.perf_counter()
        c.run(args.warmup)
        print(f"{c.name}: built and warmed up ({time.perf_counter() - t:.1f} s)", file=sys.stderr, flush=True)
        cands.append(c)
    rates: dict[str, list[float]] = {c.name: [] for c in cands}
    splits: dict[str, list[dict[str, float]]] = {c.name: [] for c in cands}
    for w in range(args.windows):
        for c in cands:
            p0 = c.parts()
            t = time.perf_counter()
            n = c.run(args.window)
            dt = time.perf_counter() - t
            p1 = c.parts()
            part = {k: p1[k] - p0.get(k, 0.0) for k in p1}
            part = {k: v / dt for k, v in part.items() if v > 0}
            rates[c.name].append(n / dt)
            splits[c.name].append(part)
            print(f"window {w}: {c.name:12s} {n / dt:8.0f} steps/s  " +
                  " ".join(f"{k} {100 * v:.0f}%" for k, v in part.items()), file=sys.stderr, flush=True)
    out = {"action_mode": args.action_mode, "window": args.window, "windows": args.windows, "threads": thread_record(),
           "torch": torch.__version__, "results": {}}
    base = float(np.median(rates["sb3-ppo"])) if "sb3-ppo" in rates else None
    print(f"| candidate | env-steps/s (median of {args.windows}) | windows | vs sb3-ppo | env | inference | update | glue |")
    print("|---|---|---|---|---|---|---|---|")
    for name, r in rates.items():
        med = float(np.median(r))
        sp = {k: float(np.median([s.get(k, 0.0) for s in splits[name]])) for k in ("env", "inference", "update")}
        sp["glue"] = max(0.0, 1.0 - sum(sp.values()))
        out["results"][name] = {"median_steps_per_s": med, "windows_steps_per_s": r, "split_fraction_median": sp}
        ratio = f"{med / base:.2f}x" if base else "–"
        cells = " | ".join(f"{100 * sp[k]:.0f} %" for k in ("env", "inference", "update", "glue")) if not name.startswith("env") else "100 % | – | – | –"
        print(f"| {name} | {med:,.0f} | {', '.join(f'{x:,.0f}' for x in r)} | {ratio} | {cells} |")
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
