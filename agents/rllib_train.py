#!/usr/bin/env python3
"""PPO with RLlib (new API stack) on the native Rust vector env; run it with the RLlib venv.

    python -m rotor_gym.rllib --make-venv .venv-rllib                   # once, from the main venv
    .venv-rllib/bin/python agents/rllib_train.py --iterations 20 --num-env-runners 1 --envs-per-runner 16
    .venv-rllib/bin/python agents/rllib_train.py --address auto ...     # on a running Ray cluster

Env runners (``--num-env-runners``; 0 samples in the driver) each step ``--envs-per-runner`` envs
as one Rust batch (``gym_env_vectorize_mode="vector_entry_point"``, rotor_gym/rllib.py), with
``--cpus-per-runner`` CPUs and as many Rust threads (``RAYON_NUM_THREADS`` through the job's
runtime_env); torch and BLAS are pinned to one thread in the driver (learner) and in every
runner. The run folder (``--out``, default ``agents/runs/<env>-rllib-ppo-s<seed>``) receives
``run.json`` (arguments, versions, thread settings, per-iteration env steps, episode return
mean, throughput) and the final checkpoint (``checkpoint/``, ``Algorithm.save_to_path``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # before NumPy/torch start their pools


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", choices=["RotorDrop-v0", "RotorLevitate-v0"], default="RotorDrop-v0")
    p.add_argument("--action-mode", choices=["residual", "direct"], default="residual")
    p.add_argument("--iterations", type=int, default=10, help="PPO iterations (each one train batch), >= 1")
    p.add_argument("--num-env-runners", type=int, default=1, help="remote env runners, >= 0 (0: sample in the driver)")
    p.add_argument("--envs-per-runner", type=int, default=16, help="envs per runner (one Rust batch), >= 1")
    p.add_argument("--cpus-per-runner", type=int, default=1, help="CPUs and Rust threads per runner, >= 1")
    p.add_argument("--train-batch", type=int, default=2048, help="env steps per iteration")
    p.add_argument("--minibatch", type=int, default=512)
    p.add_argument("--epochs", type=int, default=10)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--max-episode-steps", type=int, default=None, help="episode cap (default: the env's)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--address", default=None, help="Ray cluster (auto, HOST:PORT); default a new local Ray")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the new local Ray (default: all)")
    p.add_argument("--out", type=Path, default=None, help="run folder")
    p.add_argument("--no-checkpoint", action="store_true", help="do not save the final checkpoint")
    p.add_argument("--json", action="store_true", help="print run.json's content on stdout")
    args = p.parse_args(argv)
    for option, value, low in (("--iterations", args.iterations, 1), ("--num-env-runners", args.num_env_runners, 0),
                               ("--envs-per-runner", args.envs_per_runner, 1), ("--cpus-per-runner", args.cpus_per_runner, 1),
                               ("--train-batch", args.train_batch, 1), ("--minibatch", args.minibatch, 1),
                               ("--epochs", args.epochs, 1)):
        if value < low:
            p.error(f"{option}: expected an integer >= {low}, got {value}")
    if args.max_episode_steps is not None and args.max_episode_steps < 1:
        p.error(f"--max-episode-steps: expected an integer >= 1, got {args.max_episode_steps}")
    if not (args.lr > 0 and math.isfinite(args.lr)):
        p.error(f"--lr: expected a positive learning rate, got {args.lr}")
    if args.minibatch > args.train_batch:
        p.error(f"--minibatch: expected <= --train-batch ({args.train_batch}), got {args.minibatch}")
    return args


def _get(result: dict[str, Any], *keys: str, default: Any = None) -> Any:
    for key in keys:
        if not isinstance(result, dict) or key not in result:
            return default
        result = result[key]
    return result


def _runner_info(runner: Any) -> dict[str, Any]:
    """What an env runner steps, and its thread settings (runs in the runner)."""
    import os

    env = runner.env.unwrapped if runner.env is not None else None
    try:
        import torch

        torch_threads = torch.get_num_threads()
    except ImportError:
        torch_threads = None
    return {"env": type(env).__name__, "num_envs": getattr(env, "num_envs", None), "pid": os.getpid(),
            "RAYON_NUM_THREADS": os.environ.get("RAYON_NUM_THREADS"), "torch_threads": torch_threads}


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        import ray
        from rotor_gym import rllib
    except ImportError as e:
        raise SystemExit(f"agents/rllib_train.py: {e}") from None
    try:
        import ray.rllib  # noqa: F401
        import gymnasium
    except ImportError as e:
        raise SystemExit(f"agents/rllib_train.py: {e}; {rllib.RLLIB_HINT}") from None
    if gymnasium.__version__ != "1.2.2":
        print(f"agents/rllib_train.py: warning: gymnasium {gymnasium.__version__} here; RLlib "
              f"{ray.__version__} supports 1.2.2 only. {rllib.RLLIB_HINT}", file=sys.stderr)
    threads = rllib.pin_threads(rayon_threads=args.cpus_per_runner)
    out = args.out or ROOT / "agents" / "runs" / f"{args.env}-rllib-ppo-s{args.seed}"
    out.mkdir(parents=True, exist_ok=True)
    env_config: dict[str, Any] = {"action_mode": args.action_mode}
    if args.max_episode_steps is not None:
        env_config["max_episode_steps"] = args.max_episode_steps
    rllib.init_ray(args.address, num_cpus=args.num_cpus, cpus_per_env_runner=args.cpus_per_runner,
                   log_to_driver=False)
    record: dict[str, Any] = {
        "algo": "ppo", "library": "rllib", "env_id": args.env, "env_config": env_config, "args": {
            k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()},
        "command": " ".join([Path(sys.argv[0]).name] + (argv if argv is not None else sys.argv[1:])),
        "versions": {"ray": ray.__version__, "gymnasium": gymnasium.__version__, "python": platform.python_version()},
        "threads": threads, "cluster_cpus": ray.cluster_resources().get("CPU"), "iterations": [],
    }
    try:
        import torch

        import rotor_gym

        record["versions"].update(torch=torch.__version__, rotor_gym=rotor_gym.__version__)
        config = rllib.ppo_config(args.env, num_env_runners=args.num_env_runners,
                                  num_envs_per_env_runner=args.envs_per_runner,
                                  cpus_per_env_runner=args.cpus_per_runner, env_config=env_config,
                                  train_batch_size=args.train_batch, minibatch_size=args.minibatch,
                                  num_epochs=args.epochs, lr=args.lr, seed=args.seed)
        algo = config.build_algo()
        record["env_runners"] = algo.env_runner_group.foreach_env_runner(
            _runner_info, local_env_runner=args.num_env_runners == 0)
        start = time.perf_counter()
        for i in range(args.iterations):
            t0 = time.perf_counter()
            result = algo.train()
            wall = time.perf_counter() - t0
            steps = _get(result, "env_runners", "num_env_steps_sampled", default=0)
            it = {"iteration": i + 1, "env_steps": int(steps or 0),
                  "env_steps_lifetime": int(_get(result, "num_env_steps_sampled_lifetime", default=0) or 0),
                  "episodes": int(_get(result, "env_runners", "num_episodes", default=0) or 0),
                  "episode_return_mean": _get(result, "env_runners", "episode_return_mean"),
                  "episode_len_mean": _get(result, "env_runners", "episode_len_mean"),
                  "wall_time_s": wall, "env_steps_per_s": (steps or 0) / wall}
            record["iterations"].append(it)
            print(f"iteration {i + 1}: {it['env_steps']} env steps ({it['env_steps_per_s']:.0f}/s), "
                  f"{it['episodes']} episodes, return mean {it['episode_return_mean']}", file=sys.stderr)
        record["wall_time_s"] = time.perf_counter() - start
        total = sum(it["env_steps"] for it in record["iterations"])
        record["env_steps"] = total
        record["env_steps_per_s"] = total / record["wall_time_s"]
        if not args.no_checkpoint:
            record["checkpoint"] = str(algo.save_to_path(str((out / "checkpoint").resolve())))
        algo.stop()
    finally:
        ray.shutdown()
    (out / "run.json").write_text(json.dumps(record, indent=2))
    if args.json:
        print(json.dumps(record, indent=2))
    print(f"trained PPO (RLlib) on {args.env} for {record['env_steps']} env steps in {record['wall_time_s']:.1f} s "
          f"({record['env_steps_per_s']:.0f} env-steps/s); run folder {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
