"""Stable-baselines3 adapter: :class:`RotorVecEnv`, an SB3 ``VecEnv`` over the native Rust batch.

SB3 semantics (same-step reset): when an episode ends, ``step_wait`` already returns the next
episode's first observation; the last one is in ``infos[i]["terminal_observation"]`` and
``infos[i]["TimeLimit.truncated"]`` says whether the end was a truncation (time limit) rather
than a termination. Works under ``VecMonitor`` and ``VecNormalize``.

>>> from rotor_gym.sb3 import RotorVecEnv
>>> from stable_baselines3 import PPO
>>> venv = RotorVecEnv("RotorDrop-v0", num_envs=8, seed=0, action_mode="residual")
>>> model = PPO("MlpPolicy", venv)   # doctest: +SKIP

Requires ``stable-baselines3`` (``pip install rotor_gym[train]``).
"""

from __future__ import annotations

from typing import Any, Iterable, Sequence

import gymnasium
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from rotor_gym.envs.base import action_space, info_row, observation_space
from rotor_gym.envs.config import attach_batch, check_actions, env_args, env_seeds, reset_options
from rotor_gym.registration import ENV_IDS

_TASKS = {"RotorDrop-v0": ("drop", "rotor_gym.envs.drop"), "RotorLevitate-v0": ("levitate", "rotor_gym.envs.levitate")}
#: Info keys copied into every step's per-env dicts (the rest only at episode ends).
_STEP_KEYS = ("is_success", "levitated", "power_on", "diverged")


class RotorVecEnv(VecEnv):
    """``num_envs`` environments of ``env_id`` (``"RotorDrop-v0"`` or ``"RotorLevitate-v0"``)
    with the env's keyword arguments; ``max_episode_steps`` defaults to the registered limit;
    ``seed`` seeds env i with seed + i at the first reset."""

    def __init__(self, env_id: str = "RotorDrop-v0", num_envs: int = 8, *, seed: int | None = None,
                 max_episode_steps: int | None = None, **kwargs: Any):
        env_id = env_id.split(":")[-1]
        if env_id not in _TASKS:
            raise ValueError(f"env_id: expected one of {list(ENV_IDS)}, got {env_id!r}")
        if not (isinstance(num_envs, (int, np.integer)) and num_envs >= 1):
            raise ValueError(f"num_envs: expected an integer >= 1, got {num_envs!r}")
        task, module = _TASKS[env_id]
        defaults = __import__(module, fromlist=["_DEFAULTS"])._DEFAULTS
        if max_episode_steps is None:
            max_episode_steps = gymnasium.spec(env_id).max_episode_steps
        self.env_id, self.max_episode_steps, self._kwargs = env_id, max_episode_steps, dict(kwargs)
        attach_batch(self, env_args(task, defaults, kwargs, "RotorVecEnv"), int(num_envs), "same_step", max_episode_steps)
        self.render_mode = None
        super().__init__(int(num_envs), observation_space(self._batch.obs_dim), action_space(self._batch.n_actions))
        self._actions: np.ndarray | None = None
        self._first_seed = seed
        self._started = False

    # --- VecEnv API ----------------------------------------------------------------------

    def reset(self) -> np.ndarray:
        seeds: list[int] | None
        if any(s is not None for s in self._seeds):
            seeds = [int(s) if s is not None else i for i, s in enumerate(self._seeds)]
        elif not self._started:
            rng = None if self._first_seed is not None else np.random.default_rng()
            seeds = env_seeds(self._first_seed, self.num_envs, rng)
        else:
            seeds = None
        options = self._options[0] if self._options and self._options[0] else None
        obs, info = self._batch.reset(seeds=seeds, options=reset_options(options))
        self._started = True
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{k: info[k][i].item() for k in _STEP_KEYS} for i in range(self.num_envs)]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = check_actions(actions, self.num_envs, self._batch.n_actions, vector=True)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait called without step_async")
        obs, reward, terminated, truncated, info = self._batch.step(self._actions)
        self._actions = None
        dones = terminated | truncated
        columns = {k: info[k].tolist() for k in _STEP_KEYS}
        infos: list[dict[str, Any]] = [{k: columns[k][i] for k in _STEP_KEYS} for i in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            row = info_row(info, int(i))
            row.pop("final_obs", None)
            row.pop("has_final", None)
            infos[i].update(row)
            infos[i]["terminal_observation"] = info["final_obs"][i].copy()
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        pass

    def _indices(self, indices: VecEnvIndices) -> Iterable[int]:
        return self._get_indices(indices)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(f"RotorVecEnv: environments share one configuration; cannot set {attr_name!r} per env")

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        raise AttributeError(f"RotorVecEnv: no per-env method {method_name!r} (the envs live in Rust)")

    def env_is_wrapped(self, wrapper_class: type[gymnasium.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]

    def __getstate__(self) -> dict[str, Any]:
        return {"env_id": self.env_id, "num_envs": self.num_envs, "max_episode_steps": self.max_episode_steps,
                "seed": self._first_seed, "kwargs": self._kwargs, "snapshot": self._batch.snapshot(), "started": self._started}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["env_id"], state["num_envs"], seed=state["seed"], max_episode_steps=state["max_episode_steps"],
                      **state["kwargs"])
        self._batch.restore(state["snapshot"])
        self._started = state["started"]
