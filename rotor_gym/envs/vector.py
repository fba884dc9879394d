"""Native vector environment: a ``gymnasium.vector.VectorEnv`` over the Rust batch (rayon
threads, GIL released), with Gymnasium's three autoreset modes and
``reset(options={"reset_mask": ...})``.

Registered as the ``vector_entry_point`` of both ids, so ``gymnasium.make_vec("RotorDrop-v0",
num_envs=N)`` returns this class (``make_vec(..., autoreset_mode=AutoresetMode.SAME_STEP)``
chooses the mode: Gymnasium refuses ``vector_kwargs`` for a vector entry point). Env i's
trajectory equals that of a single env reset with the same seed (an int seed s gives env i the
seed s + i) and driven by the same actions — for any ``num_envs``, any ``RAYON_NUM_THREADS`` and
any autoreset mode.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from rotor_gym.envs.base import action_space, observation_space, step_batch
from rotor_gym.envs.config import attach_batch, check_actions, env_args, env_seeds, reset_options
from rotor_gym.envs.render import HumanWindow, OrbitRenderer, render_fps, render_modes_here

#: The Rust batch's autoreset for each mode. SAME_STEP runs the batch without autoreset and
#: resets the ended envs right after the step (a masked reset), so that the step returns, as
#: Gymnasium's SyncVectorEnv does, the reset observation *and the reset info* of those envs.
_CORE_AUTORESET = {AutoresetMode.NEXT_STEP: "next_step", AutoresetMode.SAME_STEP: "disabled",
                   AutoresetMode.DISABLED: "disabled"}

#: Attributes every sub-environment (a single env) has, served by ``get_attr``/``call``: the
#: configuration is shared by the batch.
_SHARED_ATTRS = ("args", "rotor", "baseline_design", "clearance", "max_current", "control_period", "render_mode",
                 "config")


def autoreset_mode_from(value: Any) -> AutoresetMode:
    """An ``AutoresetMode`` or its string value ("NextStep", "SameStep", "Disabled")."""
    if isinstance(value, AutoresetMode):
        return value
    try:
        return AutoresetMode(value)
    except ValueError:
        raise ValueError(f"autoreset_mode: expected a gymnasium.vector.AutoresetMode or one of "
                         f"{[m.value for m in AutoresetMode]}, got {value!r}") from None


class RotorVectorEnv(VectorEnv):
    """N environments of one id stepped together in Rust. Arguments: those of the single env,
    plus ``num_envs``, ``max_episode_steps`` (truncation, counted in steps; None: never) and
    ``autoreset_mode`` (a ``gymnasium.vector.AutoresetMode`` or its string value; default
    NEXT_STEP), as in Gymnasium's ``SyncVectorEnv``:

    - NEXT_STEP: after a done, that env's next step is its reset (action ignored; reset
      observation, reward 0, ``terminated = truncated = False``, ``info["autoreset"]`` set).
      Training loops must mask that step out of the rollout (docs/frameworks.md).
    - SAME_STEP: the done step already returns the reset observation and the reset's info;
      the last observation is ``info["final_obs"][i]`` and the terminal step's info
      ``info["final_info"]`` (a dict of arrays; ``info["_final_obs"]`` / ``info["_final_info"]``
      and the ``_key`` masks inside ``final_info`` mark the envs that ended).
    - DISABLED: no autoreset; ended envs must be reset (``reset(options={"reset_mask": m})``)
      before the next step, which raises ``gymnasium.error.ResetNeeded`` otherwise.

    ``step`` returns info as a dict of arrays, each with a ``_key`` boolean mask (every env
    reports every key); a masked reset marks only the reset envs in the masks.
    ``call``/``get_attr``/``set_attr`` work as in ``SyncVectorEnv`` (see :meth:`call`)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array", "human"],
                "render_fps": render_fps(1e-3)}
    _task: str = ""
    _defaults: dict[str, Any] = {}

    def __init__(self, num_envs: int = 1, max_episode_steps: int | None = None, render_mode: str | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, **kwargs: Any):
        if not (isinstance(num_envs, (int, np.integer)) and num_envs >= 1):
            raise ValueError(f"num_envs: expected an integer >= 1, got {num_envs!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: expected None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.autoreset_mode = autoreset_mode_from(autoreset_mode)
        self._kwargs = dict(kwargs)
        self.num_envs = int(num_envs)
        self.max_episode_steps = max_episode_steps
        args = env_args(self._task, kwargs, type(self).__name__)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode,
                         "render_fps": render_fps(args.control_period_s), "render_modes": render_modes_here()}
        self._window = HumanWindow(type(self).__name__, self.metadata["render_fps"]) if render_mode == "human" else None
        attach_batch(self, args, self.num_envs, _CORE_AUTORESET[self.autoreset_mode], max_episode_steps)
        self.single_observation_space = observation_space(self._batch.obs_dim)
        self.single_action_space = action_space(self._batch.n_actions)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = render_mode
        self._renderer = OrbitRenderer(len(self.rotor.tdbs), self.clearance) if render_mode is not None else None
        self._seeded = False
        #: DISABLED: envs that ended and have not been reset since.
        self._ended = np.zeros(self.num_envs, dtype=bool)
        #: ``set_attr`` values, per env.
        self._env_attrs: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]

    @staticmethod
    def _masked(info: dict[str, np.ndarray], mask: np.ndarray | None = None) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, value in info.items():
            out[key] = value
            out["_" + key] = np.ones(len(value), dtype=bool) if mask is None else mask.copy()
        return out

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        if isinstance(seed, (bool, np.bool_)) or not (seed is None or isinstance(seed, (int, np.integer, list, tuple, np.ndarray))):
            raise ValueError(f"seed: expected None, an integer or a list of {self.num_envs} integers, got {seed!r}")
        if isinstance(seed, (int, np.integer)):
            super().reset(seed=int(seed))
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is not None:
            mask = np.asarray(mask)
            if mask.shape != (self.num_envs,) or mask.dtype != np.bool_:
                raise ValueError(f"options['reset_mask']: expected a bool array of shape ({self.num_envs},), got {mask.dtype} {mask.shape}")
        seeds = env_seeds(seed, self.num_envs, None if self._seeded or seed is not None else self.np_random)
        obs, info = self._batch.reset(seeds=seeds, mask=None if mask is None else mask.tolist(), options=reset_options(options))
        self._seeded = True
        if mask is None:
            self._ended[:] = False
        else:
            self._ended[mask] = False
        if self._renderer is not None and (mask is None or mask[0]):
            self._renderer.clear()
            self._record(info)
        return obs, self._masked(info, mask)

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        a = check_actions(actions, self.num_envs, self._batch.n_actions, vector=True)
        if self.autoreset_mode == AutoresetMode.DISABLED and self._ended.any():
            raise ResetNeeded(f"{type(self).__name__}.step(): envs {np.flatnonzero(self._ended).tolist()} ended in an earlier step "
                              "and autoreset_mode is DISABLED: reset them first, "
                              "e.g. reset(options={'reset_mask': terminated | truncated})")
        obs, reward, terminated, truncated, info = step_batch(self._batch, a, type(self).__name__)
        info.pop("has_final", None)
        info.pop("final_obs", None)
        done = terminated | truncated
        if self.autoreset_mode == AutoresetMode.DISABLED:
            self._ended |= done
        out: dict[str, Any]
        if self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            final_info = {}
            for key, value in info.items():
                column = np.zeros_like(value)
                column[done] = value[done]
                final_info[key] = column
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(done):
                final_obs[i] = obs[i].copy()
            if self._renderer is not None:
                self._record(info)   # env 0's terminal step, before its reset clears the trail
            obs, info = self._batch.reset(seeds=None, mask=done.tolist(), options=None)
            out = self._masked(info)
            out["final_obs"], out["_final_obs"] = final_obs, done.copy()
            out["final_info"], out["_final_info"] = self._masked(final_info, done), done.copy()
            if self._renderer is not None and done[0]:
                self._renderer.clear()
        else:
            out = self._masked(info)
        if self._renderer is not None:
            if info["autoreset"][0]:
                self._renderer.clear()
            self._record(info)
        return obs, reward, terminated, truncated, out

    def _record(self, info: dict[str, np.ndarray]) -> None:
        self._renderer.record(info["tdb_x_m"][0], info["tdb_y_m"][0], info["tdb_force_n"][0], info["power_on"][0])
        if self._window is not None:
            self.render()

    def render(self) -> np.ndarray | None:
        """Env 0's orbit frame (``rgb_array``), or drawn in the window (``human``; ``reset`` and
        ``step`` do so by themselves) and None."""
        if self._renderer is None:
            return None
        frame = self._renderer.frame()
        if self._window is not None:
            self._window.show(frame)
            return None
        return frame

    def close_extras(self, **kwargs: Any) -> None:
        if getattr(self, "_window", None) is not None:
            self._window.close()

    # --- sub-environment attributes, as SyncVectorEnv's call / get_attr / set_attr ------------

    def _sub_attr(self, i: int, name: str) -> Any:
        if name in self._env_attrs[i]:
            return self._env_attrs[i][name]
        if name == "observation_space":
            return self.single_observation_space
        if name == "action_space":
            return self.single_action_space
        if name == "metadata":
            return {k: v for k, v in self.metadata.items() if k != "autoreset_mode"}
        if name == "config":
            return self.config
        if name in _SHARED_ATTRS:
            return getattr(self, name)
        raise AttributeError(
            f"{type(self).__name__}: the sub-environments have no attribute {name!r} (they live in the Rust batch; "
            f"available: {sorted(set(_SHARED_ATTRS) | {'observation_space', 'action_space', 'metadata'})} and "
            "the names given to set_attr)")

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """For each env, the attribute ``name`` — called with ``args``/``kwargs`` if callable —
        as a tuple, like ``SyncVectorEnv.call``. The envs are one Rust batch, not Python
        objects: the attributes are those of the single env's configuration (``args``,
        ``rotor``, ``baseline_design``, ``clearance``, ``max_current``, ``control_period``,
        ``render_mode``, ``observation_space``, ``action_space``, ``metadata``, the ``config()``
        method) plus any names given to :meth:`set_attr`; others raise ``AttributeError``."""
        results = []
        for i in range(self.num_envs):
            value = self._sub_attr(i, name)
            results.append(value(*args, **kwargs) if callable(value) else value)
        return tuple(results)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """``call(name)``: the attribute of each env, as a tuple."""
        return self.call(name)

    def set_attr(self, name: str, values: list[Any] | tuple[Any, ...] | Any) -> None:
        """Sets ``name`` per env (a list or tuple: one value per env; anything else: the same value
        for all), read back by :meth:`get_attr`/:meth:`call`. The shared configuration (the
        attributes listed in :meth:`call`) cannot differ per env and raises ``AttributeError``:
        make a new env, or vary episodes with ``reset(options=...)``."""
        if name in _SHARED_ATTRS or name in ("observation_space", "action_space", "metadata"):
            raise AttributeError(f"{type(self).__name__}.set_attr: {name!r} is the batch's shared configuration and cannot "
                                 "be set per env; make a new env (or vary episodes with reset(options=...))")
        if not isinstance(values, (list, tuple)):
            values = [values for _ in range(self.num_envs)]
        if len(values) != self.num_envs:
            raise ValueError("Values must be a list or tuple with length equal to the number of environments. "
                             f"Got `{len(values)}` values for {self.num_envs} environments.")
        for attrs, value in zip(self._env_attrs, values):
            attrs[name] = value

    def config(self) -> dict[str, Any]:
        """The full argument set of each env (user units), as the single env's ``config()``."""
        d = dict(self.args)
        d["rotor"] = self.rotor.name
        return d

    # --- pickling ---------------------------------------------------------------------------

    def __getstate__(self) -> dict[str, Any]:
        return {"num_envs": self.num_envs, "max_episode_steps": self.max_episode_steps, "render_mode": self.render_mode,
                "autoreset_mode": self.autoreset_mode.value, "kwargs": self._kwargs, "snapshot": self._batch.snapshot(),
                "seeded": self._seeded, "np_random": self._np_random, "ended": self._ended.copy(),
                "env_attrs": self._env_attrs}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(num_envs=state["num_envs"], max_episode_steps=state["max_episode_steps"],
                      render_mode=state["render_mode"], autoreset_mode=state.get("autoreset_mode", AutoresetMode.NEXT_STEP),
                      **state["kwargs"])
        self._batch.restore(state["snapshot"])
        self._seeded = state["seeded"]
        self._np_random = state["np_random"]
        self._ended = state.get("ended", self._ended)
        self._env_attrs = state.get("env_attrs", self._env_attrs)
