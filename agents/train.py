#!/usr/bin/env python3
"""Train a controller (PPO, SAC or TD3) on RotorDrop-v0, RotorDrop-v1 or RotorLevitate-v0.

    python agents/train.py --algo ppo --env RotorDrop-v0 --action-mode residual --timesteps 1000000 --seed 0
    python agents/train.py --library native --algo ppo --timesteps 1000000 --seed 0     # batch-native learner

``--library sb3`` (default): stable-baselines3 on the SB3 adapter (``rotor_gym.sb3.RotorVecEnv``);
``--env-kwarg KEY=VALUE`` (repeatable, VALUE read as JSON) passes an env constructor argument to
the training and the evaluation envs, e.g. ``--env-kwarg reset_bank=256 --env-kwarg
'reward_weights={"force": 3.0}'`` (docs/environments.md); the env checks it before training starts.
``RotorDrop-v1`` (same physics and spaces as v0, modal integrator) uses v0's hyperparameter entry.

``--library native``: the batch-native learners of ``agents/learners/`` (PPO, SAC) on the Rust
vector env (``gymnasium.make_vec``, NEXT_STEP autoreset masked), docs/training.md.

Each run folder (``--out``, default ``agents/runs/<env>-<algo>-<mode>-s<seed>`` plus ``-native``)
receives: ``run.json`` (arguments, command line, hyperparameters, env configuration, versions,
thread settings, wall time, throughput ``steps_per_s`` and its split ``wall_time_split_s`` into
env / inference / update / evaluation / glue), ``monitor.csv`` (training episodes),
``evaluations.npz`` and ``eval_curve.csv`` (deterministic evaluations on held-out seeds during
training) and the final policy: ``model.zip`` (SB3; plus ``best/best_model.zip``) or
``model.pt`` + ``policy.json`` (native: a tensor state dict and the network's shape, loaded
without unpickling, agents/learners/policy_file.py). Hyperparameters:
``agents/hyperparams/<algo>.yml`` (SB3) and ``agents/hyperparams/native/<algo>.yml``, keyed by env id.

Threads: the env batch runs on rayon threads (``RAYON_NUM_THREADS``, default all cores); torch
is limited to ``--torch-threads`` (default 1) with one inter-op thread, OpenMP/MKL/OpenBLAS to
1 thread unless ``OMP_NUM_THREADS`` / ``MKL_NUM_THREADS`` / ``OPENBLAS_NUM_THREADS`` are set; a
warning says when the settings give the cores to more busy threads than there are
(agents/learners/threads.py).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path
from typing import Any

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

# NumPy's and SciPy's OpenBLAS pools (and torch's OpenMP) would otherwise spin on the cores the env
# batch needs (after the LQR design they took ~15 % of the CPU in a profile, docs/performance.md);
# set before NumPy is imported, and only if the user has not chosen.
from agents.learners.threads import limit_blas_threads  # noqa: E402  (imports nothing heavy)

limit_blas_threads(1)

from agents.common import AGENTS_DIR, ALGOS, HYPERPARAMS_DIR, EVAL_SEED_BASE, algo_class, assert_disjoint, load_hyperparams, train_seed_base

ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU", "elu": "ELU"}
LIBRARIES = ("sb3", "native")
#: Algorithms of the native learners.
NATIVE_ALGOS = ("ppo", "sac")
#: Training env seeds of run seed s are s*1000 + i and its evaluation callback's s*1000 + 500 + i:
#: at most 500 training envs.
MAX_N_ENVS = 500
ENV_IDS = ("RotorDrop-v0", "RotorDrop-v1", "RotorLevitate-v0")
#: Env ids without their own hyperparameter entry -> the entry they use (same physics, spaces and
#: reward; v1 differs from v0 only in the integrator, docs/environments.md).
HYPERPARAM_ENV = {"RotorDrop-v1": "RotorDrop-v0"}
#: Constructor arguments train.py sets itself (``--action-mode``, ``--n-envs``, ``--seed``).
RESERVED_ENV_KWARGS = ("action_mode", "num_envs", "seed", "max_episode_steps", "render_mode")


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--library", choices=LIBRARIES, default="sb3",
                   help="sb3 (stable-baselines3, default) or native (batch-native PPO/SAC, agents/learners/)")
    p.add_argument("--algo", choices=ALGOS, default="ppo")
    p.add_argument("--env", choices=ENV_IDS, default="RotorDrop-v0")
    p.add_argument("--action-mode", choices=["residual", "direct"], default="residual")
    p.add_argument("--timesteps", type=int, default=1_000_000, help="environment steps (default 1e6)")
    p.add_argument("--seed", type=int, default=0, help="run seed 0..999 (training env seeds seed*1000 + i)")
    p.add_argument("--n-envs", type=int, default=None, help="parallel envs (default: from the hyperparameter file)")
    p.add_argument("--out", type=Path, default=None, help="run folder")
    p.add_argument("--eval-freq", type=int, default=50_000, help="env steps between evaluations, >= 1 (default 50000)")
    p.add_argument("--eval-episodes", type=int, default=8, help="episodes per evaluation, >= 1 (default 8)")
    p.add_argument("--torch-threads", type=int, default=1, help="torch threads, >= 1 (default 1)")
    p.add_argument("--hyperparameter", "-H", action="append", default=[], metavar="KEY=VALUE",
                   help="override a hyperparameter of the file (value read as YAML, plain data), repeatable")
    p.add_argument("--env-kwarg", action="append", default=[], metavar="KEY=VALUE",
                   help="env constructor argument for the training and evaluation envs (value read as JSON, "
                        "e.g. reset_bank=256 or 'reward_weights={\"force\": 3.0}'), repeatable")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = p.parse_args(argv)
    if args.timesteps < 1:
        p.error(f"--timesteps: expected >= 1, got {args.timesteps}")
    if args.n_envs is not None and not 1 <= args.n_envs <= MAX_N_ENVS:
        p.error(f"--n-envs: expected 1..{MAX_N_ENVS} (seed layout), got {args.n_envs}")
    for option, value in (("--eval-freq", args.eval_freq), ("--eval-episodes", args.eval_episodes),
                          ("--torch-threads", args.torch_threads)):
        if value < 1:
            p.error(f"{option}: expected an integer >= 1, got {value}")
    try:
        args.overrides = parse_overrides(args.hyperparameter)
        args.env_kwargs = parse_env_kwargs(args.env_kwarg)
        check_env_kwargs(args.env, args.action_mode, args.env_kwargs)
    except ValueError as e:
        p.error(str(e))
    if args.library == "native" and args.algo not in NATIVE_ALGOS:
        p.error(f"--algo {args.algo}: the native library has {', '.join(NATIVE_ALGOS)}; use --library sb3 for {args.algo}")
    if args.library == "native" and args.eval_episodes > 500:
        p.error(f"--eval-episodes: the native evaluation uses one env per episode, seeds s*1000 + 500 + i: at most 500, "
                f"got {args.eval_episodes}")
    if args.out is not None:
        from rotor_gym.cli_checks import check_output_dir

        try:
            check_output_dir(args.out, "--out")
        except ValueError as e:
            p.error(str(e))
    try:
        train_seed_base(args.seed)
    except ValueError as e:
        p.error(str(e))
    return args


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """``KEY=VALUE`` strings -> {key: yaml.safe_load(value)} (plain data only)."""
    import yaml

    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--hyperparameter: expected KEY=VALUE, got {item!r}")
        try:
            out[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError as e:
            raise ValueError(f"--hyperparameter {key}: not a plain YAML value ({e})") from None
    return out


def parse_env_kwargs(items: list[str]) -> dict[str, Any]:
    """``KEY=VALUE`` strings -> {key: json.loads(value)}; a key train.py sets itself is refused."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--env-kwarg: expected KEY=VALUE, got {item!r}")
        if key in RESERVED_ENV_KWARGS:
            option = {"action_mode": "--action-mode", "num_envs": "--n-envs", "seed": "--seed"}.get(key)
            raise ValueError(f"--env-kwarg {key}: set by train.py" + (f"; use {option}" if option else ""))
        if key in out:
            raise ValueError(f"--env-kwarg {key}: given twice")
        try:
            out[key] = json.loads(value)
        except ValueError as e:
            raise ValueError(f"--env-kwarg {key}: not a JSON value ({e}); strings need quotes, e.g. {key}='\"name\"'") from None
        if isinstance(out[key], list):     # JSON has no tuples; the range arguments take (low, high)
            out[key] = tuple(out[key])
    return out


def check_env_kwargs(env_id: str, action_mode: str, env_kwargs: dict[str, Any]) -> None:
    """Build one env with the arguments (cheap: nothing is simulated before a reset), so that an
    unknown name or a bad value fails now, with the env's own message naming the argument."""
    if not env_kwargs:
        return
    from rotor_gym.sb3 import RotorVecEnv

    try:
        RotorVecEnv(env_id, num_envs=1, seed=0, action_mode=action_mode, **env_kwargs).close()
    except (TypeError, ValueError) as e:
        raise ValueError(f"--env-kwarg: {env_id} refuses {sorted(env_kwargs)}: {e}") from None


def hyperparam_env(env_id: str) -> str:
    return HYPERPARAM_ENV.get(env_id, env_id)


def model_kwargs(algo: str, hp: dict[str, Any], n_actions: int) -> dict[str, Any]:
    """Hyperparameter file entry -> SB3 constructor arguments (names mapped, nothing evaluated)."""
    import numpy as np
    import torch.nn as nn

    kw = {k: v for k, v in hp.items() if k not in ("n_envs", "policy", "log_std_init", "action_noise_std")}
    policy_kwargs = dict(kw.pop("policy_kwargs", {}) or {})
    if "activation_fn" in policy_kwargs:
        name = policy_kwargs["activation_fn"]
        if name not in ACTIVATIONS:
            raise ValueError(f"policy_kwargs.activation_fn: expected one of {sorted(ACTIVATIONS)}, got {name!r}")
        policy_kwargs["activation_fn"] = getattr(nn, ACTIVATIONS[name])
    if "log_std_init" in hp:
        policy_kwargs["log_std_init"] = float(hp["log_std_init"])
    kw["policy_kwargs"] = policy_kwargs
    if "action_noise_std" in hp:
        from stable_baselines3.common.noise import NormalActionNoise

        kw["action_noise"] = NormalActionNoise(np.zeros(n_actions), float(hp["action_noise_std"]) * np.ones(n_actions))
    return kw


def base_record(args: argparse.Namespace, argv: list[str] | None, hp: dict[str, Any], n_envs: int, train_seeds: range,
                eval_seeds: range, env_args: Any) -> dict[str, Any]:
    import stable_baselines3
    import torch

    import rotor_gym
    from agents.learners.threads import thread_record

    return {
        "algo": args.algo, "library": args.library, "env_id": args.env, "action_mode": args.action_mode,
        "timesteps": args.timesteps, "seed": args.seed, "train_env_seeds": [train_seeds.start, train_seeds.stop - 1],
        "eval_callback_seeds": [eval_seeds.start, eval_seeds.stop - 1], "n_envs": n_envs,
        "hyperparameters": hp, "hyperparameters_entry": hyperparam_env(args.env), "env_kwargs": args.env_kwargs,
        "command": " ".join([Path(sys.argv[0]).name] + (argv if argv is not None else sys.argv[1:])),
        "env_config": {k: (v if isinstance(v, (int, float, str, bool, type(None), list, tuple, dict)) else repr(v))
                       for k, v in dict(env_args).items()},
        "versions": {"rotor_gym": rotor_gym.__version__, "stable_baselines3": stable_baselines3.__version__,
                     "torch": torch.__version__, "python": platform.python_version()},
        "torch_threads": args.torch_threads, "threads": thread_record(),
    }


def write_curve(out: Path, record: dict[str, Any]) -> None:
    import numpy as np

    evals = out / "evaluations.npz"
    if evals.exists():
        data = np.load(evals)
        lines = ["timesteps,mean_return,std_return,mean_length"]
        for t, r, l in zip(data["timesteps"], data["results"], data["ep_lengths"]):
            lines.append(f"{int(t)},{float(np.mean(r)):.4f},{float(np.std(r)):.4f},{float(np.mean(l)):.1f}")
        (out / "eval_curve.csv").write_text("\n".join(lines) + "\n")
        record["final_eval_mean_return"] = float(np.mean(data["results"][-1]))


def train_sb3(args: argparse.Namespace, argv: list[str] | None, out: Path) -> dict[str, Any]:
    from stable_baselines3.common.callbacks import EvalCallback
    from stable_baselines3.common.vec_env import VecMonitor

    from agents.learners.common import WallSplit
    from agents.learners.sb3_timing import instrument
    from rotor_gym.sb3 import RotorVecEnv

    hp = load_hyperparams(args.algo, hyperparam_env(args.env))
    hp.update(args.overrides)
    n_envs = args.n_envs or int(hp.get("n_envs", 8))
    if not 1 <= n_envs <= MAX_N_ENVS:
        raise SystemExit(f"n_envs: expected 1..{MAX_N_ENVS} (seed layout), got {n_envs}")
    base = train_seed_base(args.seed)
    train_seeds = range(base, base + n_envs)
    eval_seeds_cb = range(base + 500, base + 500 + 4)
    assert_disjoint(list(train_seeds) + list(eval_seeds_cb), [EVAL_SEED_BASE])
    env_kwargs = {"action_mode": args.action_mode, **args.env_kwargs}
    inner = RotorVecEnv(args.env, num_envs=n_envs, seed=base, **env_kwargs)
    venv = VecMonitor(inner, filename=str(out / "monitor.csv"), info_keywords=("is_success",))
    eval_env = VecMonitor(RotorVecEnv(args.env, num_envs=4, seed=eval_seeds_cb.start, **env_kwargs))
    callback = EvalCallback(eval_env, n_eval_episodes=args.eval_episodes, eval_freq=max(1, args.eval_freq // n_envs),
                            log_path=str(out), best_model_save_path=str(out / "best"), deterministic=True, verbose=0)
    cls = algo_class(args.algo)
    # SB3 seeds the VecEnv with `seed` (env i: seed + i): pass the run's seed base.
    model = cls(hp.get("policy", "MlpPolicy"), venv, seed=base, device="cpu", verbose=0,
                **model_kwargs(args.algo, hp, venv.action_space.shape[0]))
    record = base_record(args, argv, hp, n_envs, train_seeds, eval_seeds_cb, inner.args)
    (out / "run.json").write_text(json.dumps(record, indent=2))
    split = WallSplit()
    instrument(model, inner, split, callback)
    split.restart()
    start = time.perf_counter()
    model.learn(total_timesteps=args.timesteps, callback=callback, progress_bar=not args.no_progress)
    wall = time.perf_counter() - start
    model.save(out / "model.zip")
    record.update({"wall_time_s": wall, "steps_per_s": model.num_timesteps / wall, "num_timesteps": model.num_timesteps,
                   "wall_time_split_s": split.record()})
    return record


def load_native_hyperparams(algo: str, env_id: str) -> dict[str, Any]:
    import yaml

    path = HYPERPARAMS_DIR / "native" / f"{algo}.yml"
    table = yaml.safe_load(path.read_text())
    if not isinstance(table, dict) or env_id not in table:
        raise ValueError(f"{path}: expected an entry for env id {env_id!r}, found {sorted(table or {})}")
    return dict(table[env_id])


def train_native(args: argparse.Namespace, argv: list[str] | None, out: Path) -> dict[str, Any]:
    import gymnasium as gym
    import numpy as np

    import rotor_gym  # noqa: F401  (registers the ids)
    from agents.learners import policy_file
    from agents.learners.common import EpisodeLog, evaluate

    hp = load_native_hyperparams(args.algo, hyperparam_env(args.env))
    hp.update(args.overrides)
    if args.n_envs is not None:
        hp["n_envs"] = args.n_envs
    n_envs = int(hp.get("n_envs", 128))
    if not 1 <= n_envs <= MAX_N_ENVS:
        raise SystemExit(f"n_envs: expected 1..{MAX_N_ENVS} (seed layout), got {n_envs}")
    base = train_seed_base(args.seed)
    train_seeds = range(base, base + n_envs)
    eval_seeds = range(base + 500, base + 500 + args.eval_episodes)
    assert_disjoint(list(train_seeds) + list(eval_seeds), [EVAL_SEED_BASE])
    env_kwargs = {"action_mode": args.action_mode, **args.env_kwargs}
    venv = gym.make_vec(args.env, num_envs=n_envs, **env_kwargs)
    log = EpisodeLog(n_envs, out / "monitor.csv", args.env)
    if args.algo == "ppo":
        from agents.learners.ppo import PPO, PPOConfig

        learner: Any = PPO(venv, PPOConfig.from_dict(hp), seed=base, episode_log=log)
    else:
        from agents.learners.sac import SAC, SACConfig

        learner = SAC(venv, SACConfig.from_dict(hp), seed=base, episode_log=log)
    record = base_record(args, argv, hp, n_envs, train_seeds, eval_seeds, venv.unwrapped.args)
    record["native_config"] = learner.config_record()
    (out / "run.json").write_text(json.dumps(record, indent=2))
    evals: dict[str, list] = {"timesteps": [], "results": [], "ep_lengths": []}
    next_eval = [args.eval_freq]
    progress = None
    if not args.no_progress:
        from tqdm import tqdm

        progress = tqdm(total=args.timesteps, unit="step", smoothing=0.1)

    def on_rollout(lr: Any) -> None:
        if progress is not None:
            progress.update(lr.num_timesteps - progress.n)
        if lr.num_timesteps >= next_eval[0]:
            with lr.split("evaluation"):
                ret, length = evaluate(lr.act_deterministic, args.env, list(eval_seeds), env_kwargs)
            evals["timesteps"].append(lr.num_timesteps)
            evals["results"].append(ret)
            evals["ep_lengths"].append(length)
            np.savez(out / "evaluations.npz", **{k: np.array(v) for k, v in evals.items()})
            while next_eval[0] <= lr.num_timesteps:
                next_eval[0] += args.eval_freq

    learner.split.restart()
    start = time.perf_counter()
    learner.learn(args.timesteps, on_rollout)
    wall = time.perf_counter() - start
    if progress is not None:
        progress.close()
    log.close()
    net, spec = learner.policy_export()
    policy_file.save(out, net, spec)
    record.update({"wall_time_s": wall, "steps_per_s": learner.num_timesteps / wall, "num_timesteps": learner.num_timesteps,
                   "env_steps_with_reset_steps": learner.env_steps, "wall_time_split_s": learner.split.record()})
    return record


def setup_threads(args: argparse.Namespace) -> dict[str, Any]:
    """torch: ``--torch-threads`` intra-op and 1 inter-op thread (BLAS/OpenMP were limited at
    import); warns when the settings oversubscribe the cores; returns the settings in force."""
    from agents.learners.threads import apply_torch_threads, check_oversubscription, thread_record

    apply_torch_threads(args.torch_threads)
    check_oversubscription(args.torch_threads)
    return thread_record()


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    setup_threads(args)
    suffix = "-native" if args.library == "native" else ""
    out = args.out or AGENTS_DIR / "runs" / f"{args.env}-{args.algo}-{args.action_mode}-s{args.seed}{suffix}"
    out.mkdir(parents=True, exist_ok=True)
    record = (train_native if args.library == "native" else train_sb3)(args, argv, out)
    write_curve(out, record)
    (out / "run.json").write_text(json.dumps(record, indent=2))
    n, wall = record["num_timesteps"], record["wall_time_s"]
    split = record["wall_time_split_s"]
    print(f"trained {args.algo} ({args.library}) on {args.env} ({args.action_mode}) for {n} steps in {wall:.0f} s "
          f"({n / wall:.0f} steps/s; env {split['env']:.0f} s, inference {split['inference']:.0f} s, update "
          f"{split['update']:.0f} s, evaluation {split['evaluation']:.0f} s, glue {split['glue']:.0f} s); run folder {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
