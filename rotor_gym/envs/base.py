"""The single Gymnasium environment: a view of a one-env Rust batch without autoreset.

All episode logic (reset sampling, fault schedule, observation, reward, termination) lives in
Rust (``rust/rotor-core/src/env``); this class converts arguments, checks actions, and shapes
the results as Gymnasium expects (float32 observation, Python ``float``/``bool``)."""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import logger, spaces
from gymnasium.error import ResetNeeded

from rotor_gym.observation import OBS_LIMIT
from rotor_gym.envs.config import attach_batch, check_actions, env_args, env_seeds, reset_options
from rotor_gym.envs.render import HumanWindow, OrbitRenderer, render_fps, render_modes_here



def observation_space(dim: int) -> spaces.Box:
    return spaces.Box(-OBS_LIMIT, OBS_LIMIT, shape=(dim,), dtype=np.float32)


def action_space(n: int) -> spaces.Box:
    return spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)


def step_batch(batch: Any, actions: np.ndarray, owner: str) -> tuple:
    """``batch.step`` with Gymnasium's error for a step before the first reset (or after an
    interrupted step or reset, when the batch may be half advanced)."""
    try:
        return batch.step(actions)
    except ValueError:
        if batch.needs_reset:
            raise ResetNeeded(f"Cannot call {owner}.step() before calling reset() (and again after a step or reset "
                              "was interrupted)") from None
        raise


def info_row(info: dict[str, np.ndarray], i: int) -> dict[str, Any]:
    """Env i's entries of a batch info dict: scalars as Python numbers, per-TDB rows as arrays."""
    row: dict[str, Any] = {}
    for key, value in info.items():
        v = value[i]
        if np.ndim(v) == 0:
            row[key] = v.item()
        else:
            row[key] = np.array(v, copy=True)
    return row


class RotorEnv(gym.Env[np.ndarray, np.ndarray]):
    """Base class of :class:`RotorDropEnv` and :class:`RotorLevitateEnv` (see their docstrings)."""

    #: ``render_fps``: the control rate slowed down 20 times (50 at the default 1 ms period; set per
    #: instance from ``control_period_s``; rotor_gym/envs/render.py).
    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": render_fps(1e-3)}
    _task: str = ""

    def __init__(self, render_mode: str | None = None, **kwargs: Any):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: expected None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self._kwargs = dict(kwargs)
        args = env_args(self._task, kwargs, type(self).__name__)
        self.metadata = {**type(self).metadata, "render_fps": render_fps(args.control_period_s),
                         "render_modes": render_modes_here()}
        # Before the (slow) batch is built: no display is an immediate error.
        self._window = HumanWindow(type(self).__name__, self.metadata["render_fps"]) if render_mode == "human" else None
        attach_batch(self, args, 1, "disabled", None)
        self.observation_space = observation_space(self._batch.obs_dim)
        self.action_space = action_space(self._batch.n_actions)
        self.render_mode = render_mode
        self._renderer = OrbitRenderer(len(self.rotor.tdbs), self.clearance) if render_mode is not None else None
        self._seeded = False
        self._terminated = False

    # --- Gymnasium API -------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        core_options = reset_options(options)
        if seed is not None:
            seeds = env_seeds(seed, 1, None)
        elif not self._seeded:
            seeds = env_seeds(None, 1, self.np_random)
        else:
            seeds = None
        obs, info = self._batch.reset(seeds=seeds, options=core_options)
        self._seeded = True
        self._terminated = False
        row = info_row(info, 0)
        if self._renderer is not None:
            self._renderer.clear()
            self._renderer.record(row["tdb_x_m"], row["tdb_y_m"], row["tdb_force_n"], row["power_on"])
            if self._window is not None:
                self.render()
        return obs[0], row

    def step(self, action: Any) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        a = check_actions(action, 1, self._batch.n_actions, vector=False)
        if self._terminated:
            # The core returns the terminal state frozen with reward 0 (the penalty was paid once).
            logger.warn("You are calling 'step()' even though this environment has already returned terminated = True. "
                        "The terminal state is returned unchanged with reward 0; call 'reset()'.")
        obs, reward, terminated, truncated, info = step_batch(self._batch, a, type(self).__name__)
        self._terminated = bool(terminated[0])
        row = info_row(info, 0)
        row.pop("has_final", None)
        if self._renderer is not None:
            self._renderer.record(row["tdb_x_m"], row["tdb_y_m"], row["tdb_force_n"], row["power_on"])
            if self._window is not None:
                self.render()
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), row

    def render(self) -> np.ndarray | None:
        """``rgb_array``: the frame (uint8, H x W x 3); ``human``: draws it in the window
        (``reset`` and ``step`` do so by themselves) and returns None."""
        if self._renderer is None:
            return None
        frame = self._renderer.frame()
        if self._window is not None:
            self._window.show(frame)
            return None
        return frame

    def close(self) -> None:
        if getattr(self, "_window", None) is not None:
            self._window.close()
        super().close()

    # --- pickling: configuration plus the running episode (state, random streams) --------

    def __getstate__(self) -> dict[str, Any]:
        return {"render_mode": self.render_mode, "kwargs": self._kwargs, "snapshot": self._batch.snapshot(),
                "seeded": self._seeded, "np_random": self._np_random, "terminated": self._terminated}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(render_mode=state["render_mode"], **state["kwargs"])
        self._batch.restore(state["snapshot"])
        self._seeded = state["seeded"]
        self._np_random = state["np_random"]
        self._terminated = state.get("terminated", False)

    def config(self) -> dict[str, Any]:
        """The full argument set (user units), e.g. for run records."""
        d = dict(self.args)
        d["rotor"] = self.rotor.name
        return d
