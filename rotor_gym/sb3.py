"""Stable-baselines3 adapter: :class:`RotorVecEnv`, an SB3 ``VecEnv`` over the native Rust batch.

SB3 semantics (same-step reset): when an episode ends, ``step_wait`` already returns the next
episode's first observation; the last one is in ``infos[i]["terminal_observation"]`` and
``infos[i]["TimeLimit.truncated"]`` says whether the end was a truncation (time limit) rather
than a termination. Works under ``VecMonitor``, ``VecNormalize`` and (with
``render_mode="rgb_array"``) ``VecVideoRecorder``.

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
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, tile_images

from rotor_gym.envs.base import action_space, info_row, observation_space
from rotor_gym.envs.config import attach_batch, check_actions, env_args, env_seeds, reset_options
from rotor_gym.envs.render import HumanWindow, OrbitRenderer, render_fps, render_modes_here
from rotor_gym.registration import ENV_IDS

_TASKS = {"RotorDrop-v0": ("drop", "rotor_gym.envs.drop"), "RotorDrop-v1": ("drop", "rotor_gym.envs.drop"),
          "RotorLevitate-v0": ("levitate", "rotor_gym.envs.levitate")}
#: Info keys copied into every step's per-env dicts (the rest only at episode ends).
_STEP_KEYS = ("is_success", "levitated", "power_on", "diverged")


class RotorVecEnv(VecEnv):
    """``num_envs`` environments of ``env_id`` (``"RotorDrop-v0"`` or ``"RotorLevitate-v0"``)
    with the env's keyword arguments; ``max_episode_steps`` defaults to the registered limit;
    ``seed`` seeds env i with seed + i at the first reset.

    ``render_mode``: None, ``"rgb_array"`` (``render()`` returns the envs' orbit frames tiled
    as SB3 does, ``get_images()`` one frame per env; what ``VecVideoRecorder`` needs) or
    ``"human"`` (the tiled frames in a live matplotlib window, drawn at every step and reset;
    needs a display). ``metadata["render_fps"]``: the control rate slowed down 20 times (50 at
    1 ms; rotor_gym/envs/render.py). At an episode end the frame shows the terminal step; the
    next frame starts the new episode's trail."""

    def __init__(self, env_id: str = "RotorDrop-v0", num_envs: int = 8, *, seed: int | None = None,
                 max_episode_steps: int | None = None, render_mode: str | None = None, **kwargs: Any):
        env_id = env_id.split(":")[-1]
        if env_id not in _TASKS:
            raise ValueError(f"env_id: expected one of {list(ENV_IDS)}, got {env_id!r}")
        if not (isinstance(num_envs, (int, np.integer)) and num_envs >= 1):
            raise ValueError(f"num_envs: expected an integer >= 1, got {num_envs!r}")
        if render_mode not in (None, "rgb_array", "human"):
            raise ValueError(f"render_mode: expected None, 'rgb_array' or 'human', got {render_mode!r}")
        task, module = _TASKS[env_id]
        if max_episode_steps is None:
            max_episode_steps = gymnasium.spec(env_id).max_episode_steps
        # The registered version's arguments (e.g. RotorDrop-v1's integrator), then the caller's.
        kwargs = {**gymnasium.spec(env_id).kwargs, **kwargs}
        self.env_id, self.max_episode_steps, self._kwargs = env_id, max_episode_steps, dict(kwargs)
        self.spec = gymnasium.spec(env_id)   # (VecMonitor writes its id into monitor files)
        args = env_args(task, kwargs, "RotorVecEnv")
        fps = render_fps(args.control_period_s)
        self._window = HumanWindow("RotorVecEnv", fps) if render_mode == "human" else None
        attach_batch(self, args, int(num_envs), "same_step", max_episode_steps)
        self.render_mode = render_mode
        super().__init__(int(num_envs), observation_space(self._batch.obs_dim), action_space(self._batch.n_actions))
        self.metadata = {"render_modes": render_modes_here(), "render_fps": fps}
        self._renderers = ([OrbitRenderer(len(self.rotor.tdbs), self.clearance) for _ in range(self.num_envs)]
                           if render_mode is not None else None)
        self._clear_next = np.zeros(self.num_envs, dtype=bool)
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
        if self._renderers is not None:
            for r in self._renderers:
                r.clear()
            self._clear_next[:] = False
            self._record(info, np.zeros(self.num_envs, dtype=bool))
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
        if self._renderers is not None:
            self._record(info, dones)
        return obs, reward.astype(np.float32), dones, infos

    # --- rendering -----------------------------------------------------------------------

    def _record(self, info: dict[str, np.ndarray], dones: np.ndarray) -> None:
        """Adds this step (the terminal step for envs in ``dones``) to each env's trail."""
        for i, r in enumerate(self._renderers):
            if self._clear_next[i]:
                r.clear()
            r.record(info["tdb_x_m"][i], info["tdb_y_m"][i], info["tdb_force_n"][i], info["power_on"][i])
        self._clear_next[:] = dones
        if self._window is not None:
            self._window.show(tile_images(self.get_images()))

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self._renderers is None:
            return [None for _ in range(self.num_envs)]
        return [r.frame() for r in self._renderers]

    def render(self, mode: str | None = None) -> np.ndarray | None:
        if self.render_mode == "human" and mode in (None, "human"):
            self._window.show(tile_images(self.get_images()))
            return None
        return super().render(mode)

    def close(self) -> None:
        if self._window is not None:
            self._window.close()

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

    def __getstate__(self) -> dict[str, Any]:
        return {"env_id": self.env_id, "num_envs": self.num_envs, "max_episode_steps": self.max_episode_steps,
                "seed": self._first_seed, "kwargs": self._kwargs, "snapshot": self._batch.snapshot(), "started": self._started,
                "render_mode": self.render_mode}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["env_id"], state["num_envs"], seed=state["seed"], max_episode_steps=state["max_episode_steps"],
                      render_mode=state.get("render_mode"), **state["kwargs"])
        self._batch.restore(state["snapshot"])
        self._started = state["started"]


#: Wrappers that ``gymnasium.make`` and SB3's ``make_vec_env`` put around a single env; the
#: native batch provides each of them itself (TimeLimit: ``max_episode_steps``; Monitor:
#: :func:`native_batch` adds a ``VecMonitor``).
_STANDARD_WRAPPERS = ("TimeLimit", "OrderEnforcing", "PassiveEnvChecker", "Monitor")


def native_batch(venv: VecEnv) -> VecEnv:
    """rl-baselines3-zoo hook: ``vec_env_wrapper: rotor_gym.sb3.native_batch`` in an rl-zoo
    hyperparameter file replaces the ``DummyVecEnv``/``SubprocVecEnv`` of single envs that
    rl-zoo builds by a :class:`RotorVecEnv` — the native Rust batch — of the same id, number of
    envs, keyword arguments (``env_kwargs``), episode limit and render mode, under a
    ``VecMonitor`` that writes where rl-zoo's ``Monitor`` of env 0 wrote (so rl-zoo's plots
    read it; from a ``DummyVecEnv`` only — a ``SubprocVecEnv``'s workers do not expose their
    monitor paths, so the ``VecMonitor`` then writes no file), with the same ``info_keywords``.
    The replaced envs are closed and their episode-less monitor files removed. Raises ``ValueError`` if the envs are not
    ``RotorDrop-v0`` / ``RotorLevitate-v0`` or carry wrappers the batch cannot reproduce
    (rl-zoo's ``env_wrapper``)."""
    import os

    from stable_baselines3.common.vec_env import VecMonitor

    if isinstance(venv, RotorVecEnv):
        return venv
    spec = venv.get_attr("spec", [0])[0]
    env_id = getattr(spec, "id", None)
    if env_id is None or env_id.split(":")[-1] not in _TASKS:
        raise ValueError(f"native_batch: expected envs of {list(ENV_IDS)}, got {env_id!r}")
    kwargs = dict(venv.get_attr("_kwargs", [0])[0])
    render_mode = venv.get_attr("render_mode", [0])[0]
    try:
        info_keywords = tuple(venv.get_attr("info_keywords", [0])[0])
    except AttributeError:
        info_keywords = ()
    wrappers: list[str] = []
    monitor_files: list[str] = []
    for k, env in enumerate(getattr(venv, "envs", [])):   # DummyVecEnv: the wrapper chains are here
        while isinstance(env, gymnasium.Wrapper):
            if k == 0 and not any(c.__name__ in _STANDARD_WRAPPERS for c in type(env).__mro__):
                wrappers.append(type(env).__name__)   # (rl-zoo's PatchedTimeLimit is a TimeLimit)
            writer = getattr(env, "results_writer", None)
            if writer is not None:
                monitor_files.append(writer.file_handler.name)
            env = env.env
    foreign = wrappers
    if foreign:
        raise ValueError(f"native_batch: the envs are wrapped in {foreign}, which the native batch cannot reproduce; "
                         "remove env_wrapper from the hyperparameters (or train without vec_env_wrapper)")
    native = RotorVecEnv(env_id, num_envs=venv.num_envs, max_episode_steps=spec.max_episode_steps, render_mode=render_mode,
                         **kwargs)
    if native.observation_space != venv.observation_space or native.action_space != venv.action_space:
        raise ValueError("native_batch: the envs' spaces differ from the native batch's (wrapped envs?): "
                         f"{venv.observation_space} / {venv.action_space} vs {native.observation_space} / {native.action_space}")
    venv.close()
    for path in monitor_files:   # written by the replaced envs: a header, no episodes
        try:
            with open(path) as f:
                if sum(1 for _ in f) <= 2:
                    os.remove(path)
        except OSError:
            pass
    filename = None
    if monitor_files:
        first = monitor_files[0]
        filename = first[: -len(".monitor.csv")] if first.endswith(".monitor.csv") else first
    return VecMonitor(native, filename=filename, info_keywords=info_keywords)
