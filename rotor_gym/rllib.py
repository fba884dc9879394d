"""RLlib (Ray's RL library, new API stack) on the native Rust vector env.

RLlib 2.60/2.61 pins ``gymnasium==1.2.2``; this package's main venv (SB3, torchrl) has gymnasium
1.4. RLlib therefore runs in a venv of its own that holds only ``ray[rllib]``, gymnasium 1.2.2
and their few extra dependencies, and reuses the main venv's torch, NumPy, Ray and rotor_gym
through a ``.pth`` file read *after* its own site-packages (so its gymnasium 1.2.2 shadows
1.4)::

    python -m rotor_gym.rllib --make-venv .venv-rllib       # from the main venv, ~10 s
    .venv-rllib/bin/python -m rotor_gym.rllib --check        # env checker + steps on gymnasium 1.2.2
    .venv-rllib/bin/python agents/rllib_train.py --iterations 10

In Python::

    from rotor_gym.rllib import ppo_config, register_envs, init_ray
    init_ray(num_cpus=2, cpus_per_env_runner=1)   # runtime_env: Rust pool sized per runner
    algo = ppo_config("RotorDrop-v0", num_env_runners=1, num_envs_per_env_runner=16).build_algo()
    print(algo.train()["env_runners"]["episode_return_mean"])

:func:`register_envs` registers ``rotor_gym/RotorDrop-v0`` and ``rotor_gym/RotorLevitate-v0``
with Ray (``ray.tune.register_env``, stored in the cluster, so remote env runners find them;
the plain id ``"rotor_gym:RotorDrop-v0"`` also works, it makes gymnasium import rotor_gym in each
runner). The creator returns the native vector env when RLlib asks for ``num_envs`` envs — with
``gym_env_vectorize_mode="vector_entry_point"`` (set by :func:`ppo_config`) the env runner steps
all its envs in one Rust batch call instead of a Python loop over single envs.

Threads: the Rust pool of each env runner has ``RAYON_NUM_THREADS`` threads, set by
:func:`init_ray`'s ``runtime_env`` to the runner's CPUs (rayon ignores OMP_NUM_THREADS); the
creator also sizes it from the CPUs Ray assigned when it is unset, and pins torch (inference in
the runner) and BLAS to 1 thread — with torch's default threads RLlib ran at 53 instead of 430
env-steps/s on two cores. The driver (which holds the learner when ``num_learners=0``) should
call :func:`pin_threads` before training, as agents/rllib_train.py does.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import sysconfig
from pathlib import Path
from typing import Any

#: The registered RLlib env names of the gymnasium ids.
ENV_NAMES = {"RotorDrop-v0": "rotor_gym/RotorDrop-v0", "RotorLevitate-v0": "rotor_gym/RotorLevitate-v0"}
#: What the RLlib venv installs (rllib needs gymnasium==1.2.2; Ray as in the main venv).
RLLIB_REQUIREMENTS = ("ray[rllib]>=2.60,<2.62", "gymnasium==1.2.2")
RLLIB_HINT = ("RLlib needs its own venv (it pins gymnasium==1.2.2): python -m rotor_gym.rllib --make-venv .venv-rllib, "
              "then run with .venv-rllib/bin/python (docs/scale-out.md)")
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def pin_threads(rayon_threads: int | None = None, torch_threads: int = 1) -> dict[str, Any]:
    """Sizes this process's pools: ``RAYON_NUM_THREADS`` (unless set) to ``rayon_threads`` —
    default the CPUs Ray assigned to this worker, else this process's cores — BLAS/OpenMP to 1
    (unless set), torch to ``torch_threads``. The Rust pool reads its variable once, at the
    first batch step: call before the first env is created."""
    if rayon_threads is None:
        rayon_threads = _assigned_cpus()
    os.environ.setdefault("RAYON_NUM_THREADS", str(max(1, int(rayon_threads))))
    for var in THREAD_VARS:
        os.environ.setdefault(var, "1")
    out: dict[str, Any] = {v: os.environ[v] for v in ("RAYON_NUM_THREADS",) + THREAD_VARS}
    try:
        import torch
    except ImportError:
        return out
    torch.set_num_threads(int(torch_threads))
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:  # already fixed in this process
        pass
    out["torch_threads"] = torch.get_num_threads()
    return out


def _assigned_cpus() -> int:
    try:
        import ray

        if ray.is_initialized():
            cpus = ray.get_runtime_context().get_assigned_resources().get("CPU")
            if cpus:
                return max(1, int(cpus))
    except Exception:  # noqa: BLE001  (not in a Ray worker)
        pass
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def env_creator(env_id: str):
    """RLlib env creator for ``env_id``: ``config["num_envs"]`` given (RLlib's vector entry point)
    -> the native vector env of that many envs; else one env. Other keys of ``config`` are the
    env's constructor arguments (``action_mode``, ``reward_weights``, ``max_episode_steps``, ...)."""
    if env_id not in ENV_NAMES:
        raise ValueError(f"env_id: expected one of {sorted(ENV_NAMES)}, got {env_id!r}")

    def create(config: Any) -> Any:
        pin_threads()
        import gymnasium as gym

        import rotor_gym  # noqa: F401  (registers the ids)

        kwargs = dict(config or {})
        num_envs = kwargs.pop("num_envs", None)
        if num_envs is None:
            return gym.make(env_id, **kwargs)
        return gym.make_vec(env_id, num_envs=int(num_envs), vectorization_mode="vector_entry_point", **kwargs)

    return create


def register_envs() -> dict[str, str]:
    """Registers ``rotor_gym/<id>`` for both ids with Ray (remote workers see them)."""
    from ray.tune.registry import register_env

    for env_id, name in ENV_NAMES.items():
        register_env(name, env_creator(env_id))
    return dict(ENV_NAMES)


def runtime_env(cpus_per_env_runner: int = 1) -> dict[str, Any]:
    """Ray ``runtime_env`` whose workers (env runners) size the Rust pool to their CPUs."""
    if int(cpus_per_env_runner) < 1:
        raise ValueError(f"cpus_per_env_runner: expected an integer >= 1, got {cpus_per_env_runner!r}")
    env = {"RAYON_NUM_THREADS": str(int(cpus_per_env_runner))}
    env.update({v: "1" for v in THREAD_VARS})
    return {"env_vars": env}


def init_ray(address: str | None = None, num_cpus: int | None = None, cpus_per_env_runner: int = 1,
             **kwargs: Any) -> Any:
    """``ray.init`` with :func:`runtime_env` (a new local Ray: no dashboard) and the envs registered."""
    import ray

    kw: dict[str, Any] = {"runtime_env": runtime_env(cpus_per_env_runner), **kwargs}
    if address is None and not os.environ.get("RAY_ADDRESS"):
        address = "local"  # a new Ray: a bare ray.init() would join a cluster already running here
        kw.setdefault("include_dashboard", False)
        kw["num_cpus"] = num_cpus
    ray.init(address=address, **kw)
    register_envs()
    return ray


def ppo_config(env_id: str = "RotorDrop-v0", *, num_env_runners: int = 1, num_envs_per_env_runner: int = 16,
               cpus_per_env_runner: int = 1, env_config: dict[str, Any] | None = None,
               train_batch_size: int = 2048, minibatch_size: int = 512, num_epochs: int = 10, lr: float = 3e-4,
               gamma: float = 0.99, seed: int | None = 0, hidden: tuple[int, ...] = (64, 64)) -> Any:
    """PPO (new API stack) on the native vector env: ``num_env_runners`` runners (0: sample in
    the driver) of ``num_envs_per_env_runner`` envs each, one Rust batch per runner."""
    try:
        from ray.rllib.algorithms.ppo import PPOConfig
        from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    except ImportError as e:
        raise ImportError(f"{e}; {RLLIB_HINT}") from None
    if env_id not in ENV_NAMES:
        raise ValueError(f"env_id: expected one of {sorted(ENV_NAMES)}, got {env_id!r}")
    register_envs()
    fragment = max(1, train_batch_size // (max(1, num_env_runners) * num_envs_per_env_runner))
    config = (
        PPOConfig()
        .environment(ENV_NAMES[env_id], env_config=dict(env_config or {}))
        .env_runners(num_env_runners=num_env_runners, num_envs_per_env_runner=num_envs_per_env_runner,
                     num_cpus_per_env_runner=cpus_per_env_runner, rollout_fragment_length=fragment,
                     gym_env_vectorize_mode="vector_entry_point")
        .training(train_batch_size_per_learner=train_batch_size, minibatch_size=minibatch_size,
                  num_epochs=num_epochs, lr=lr, gamma=gamma)
        .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=list(hidden), fcnet_activation="tanh"))
        .framework("torch")
    )
    if seed is not None:
        config = config.debugging(seed=seed)
    return config


# ------------------------------------------------------------------------------ the RLlib venv


def site_packages(python: str | os.PathLike[str] | None = None) -> Path:
    """The purelib folder of ``python`` (default: this interpreter)."""
    if python is None:
        return Path(sysconfig.get_paths()["purelib"])
    out = subprocess.run([os.fspath(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                         check=True, capture_output=True, text=True)
    return Path(out.stdout.strip())


def make_venv(path: str | os.PathLike[str], *, base_python: str | None = None, quiet: bool = True) -> Path:
    """Creates (or completes) the RLlib venv at ``path`` layered over this interpreter's venv:
    ``<path>/.../site-packages/zz_rotor_gym_main_venv.pth`` adds the main venv's site-packages
    (and, through its .pth files, the editable rotor_gym) *after* the venv's own, then pip
    installs :data:`RLLIB_REQUIREMENTS` — only what the main venv lacks or has at another version
    (gymnasium 1.2.2, lz4, ormsgpack; the main venv is never modified). Returns its python."""
    path = Path(path).resolve()
    python = path / "bin" / "python"
    if not python.exists():
        base = base_python or getattr(sys, "_base_executable", None) or sys.executable
        subprocess.run([base, "-m", "venv", str(path)], check=True)
    own = site_packages(python)
    main = site_packages()
    if own == main:
        raise ValueError(f"--make-venv {path}: that is the running venv; give a new folder")
    (own / "zz_rotor_gym_main_venv.pth").write_text(f"import site; site.addsitedir({str(main)!r})\n")
    requirements = list(RLLIB_REQUIREMENTS)
    try:
        import ray

        requirements[0] = f"ray[rllib]=={ray.__version__}"  # the main venv's Ray, so pip adds only the extras
    except ImportError:
        pass
    cmd = [str(python), "-m", "pip", "install", "--disable-pip-version-check", *(["-q"] if quiet else []), *requirements]
    subprocess.run(cmd, check=True)
    return python


def check(num_envs: int = 4, steps: int = 5) -> dict[str, Any]:
    """This interpreter's gymnasium runs the envs: the env checker on both single envs, a few
    steps of each, and the native vector env through ``vectorization_mode="vector_entry_point"``."""
    import gymnasium as gym
    import numpy as np
    from gymnasium.utils.env_checker import check_env

    import rotor_gym  # noqa: F401

    report: dict[str, Any] = {"gymnasium": gym.__version__}
    for env_id in ENV_NAMES:
        env = gym.make(env_id)
        check_env(env.unwrapped, skip_render_check=True)
        env.reset(seed=0)
        for _ in range(steps):
            _, reward, *_ = env.step(env.action_space.sample())
        env.close()
        venv = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point")
        venv.reset(seed=0)
        for _ in range(steps):
            _, rewards, *_ = venv.step(venv.action_space.sample())
        if not (np.all(np.isfinite(rewards)) and np.isfinite(reward)):
            raise RuntimeError(f"{env_id}: non-finite rewards on gymnasium {gym.__version__}")
        report[env_id] = {"vector_env": type(venv).__name__, "rewards": [float(r) for r in rewards]}
        venv.close()
    return report


def main(argv: list[str] | None = None) -> int:
    import json

    p = argparse.ArgumentParser(prog="python -m rotor_gym.rllib", description="The RLlib venv and its check.")
    p.add_argument("--make-venv", metavar="PATH", type=Path, default=None,
                   help="create/complete the RLlib venv at PATH over this venv (docs/scale-out.md)")
    p.add_argument("--check", action="store_true", help="run the envs on this interpreter's gymnasium (JSON report)")
    args = p.parse_args(argv)
    if args.make_venv is None and not args.check:
        p.error("give --make-venv PATH and/or --check")
    if args.make_venv is not None:
        python = make_venv(args.make_venv)
        print(f"RLlib venv ready: {python}", file=sys.stderr)
    if args.check:
        print(json.dumps(check(), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
