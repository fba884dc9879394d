"""Constructor arguments of the environments -> the Rust configuration, the LQR baseline for
the control period, and the checks of seeds and actions.

Every env argument (name, unit, default, bounds, type) is the Rust core's one schema,
``rotor_core::env::EnvConfig`` (rust/rotor-core/src/env/config.rs); ``_core.env_config`` reads
the keyword arguments against it and returns the validated configuration, so nothing here
repeats a default or a check. This module adds only what is Python's: the rotor object, the
LQR weights and the baseline design.
"""

from __future__ import annotations

import json
import os
from functools import lru_cache
from typing import Any, Iterator, Literal, Mapping

import numpy as np

from rotor_gym.lqr import LqrDesign, LqrWeights, design_lqr
from rotor_gym.rotor import Rotor

Task = Literal["levitate", "drop"]

#: Constructor arguments that are Python objects, not core options.
PYTHON_ARGS: dict[str, Any] = {"rotor": "paper", "lqr_weights": None}


class EnvArgs(Mapping[str, Any]):
    """Every constructor argument of an env, read-only: the validated core configuration (user
    units: Hz, g mm, deg, s, m, N; ranges as [lo, hi]) plus ``rotor`` and ``lqr_weights``.
    Attribute access (``args.control_period_s``) and mapping access (``args["modes"]``)."""

    def __init__(self, task: Task, config: Mapping[str, Any], rotor: Any, lqr_weights: LqrWeights | None):
        values = {"task": task, **config, "rotor": rotor, "lqr_weights": lqr_weights}
        object.__setattr__(self, "_values", values)

    def __getattr__(self, name: str) -> Any:
        values = self.__dict__.get("_values")  # absent while copy/pickle rebuild the object
        if values is None or name not in values:
            raise AttributeError(f"EnvArgs has no argument {name!r}")
        return values[name]

    def __reduce__(self) -> tuple[Any, ...]:
        v = dict(self._values)
        task, rotor, lqr = v.pop("task"), v.pop("rotor"), v.pop("lqr_weights")
        return (EnvArgs, (task, v, rotor, lqr))

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("EnvArgs is read-only")

    def __getitem__(self, key: str) -> Any:
        return self._values[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def core(self) -> dict[str, Any]:
        """The core options alone (what ``_core.EnvBatch`` takes)."""
        return {k: v for k, v in self._values.items() if k not in PYTHON_ARGS and k != "task"}

    def __repr__(self) -> str:
        return f"EnvArgs({', '.join(f'{k}={v!r}' for k, v in self._values.items())})"


@lru_cache(maxsize=None)
def env_schema() -> dict[str, Any]:
    """JSON schema of the core env arguments (types, descriptions with units, RotorDrop
    defaults)."""
    from rotor_gym import _core

    return json.loads(_core.env_config_schema())


def task_defaults(task: Task) -> dict[str, Any]:
    """The core arguments' defaults of a task."""
    from rotor_gym import _core

    return _core.env_config(task)


@lru_cache(maxsize=None)
def reset_option_keys() -> tuple[str, ...]:
    """Keys ``reset(options=...)`` accepts: the range arguments, their fixed-value aliases and
    ``fault_mode`` (from the core's schema of the reset options)."""
    from rotor_gym import _core

    props = json.loads(_core.reset_options_schema())["properties"]
    return tuple(sorted(set(props) | {a for p in props.values() for a in p.get("aliases", ())}))


def load_rotor(rotor: Any) -> Rotor:
    if isinstance(rotor, Rotor):
        return rotor
    if isinstance(rotor, (str, os.PathLike)):
        return Rotor.load(rotor)
    raise ValueError(f"rotor: expected a preset name, a rotor file path or a rotor_gym.Rotor, got {type(rotor).__name__}")


def integer(name: str, value: Any, lo: int, hi: int) -> int:
    """An integer (Python or NumPy, not bool, not 2.5) in [lo, hi]."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
        raise ValueError(f"{name}: expected an integer from {lo} to {hi}, got {value!r}")
    return int(value)


def baseline_design(rotor: Rotor, args: EnvArgs) -> LqrDesign:
    """The LQR baseline for the env's control period, designed at the middle of the speed
    range. Cached on the rotor object (so the cache lives exactly as long as the rotor: envs
    built from one rotor share designs, and a rotor that is dropped takes its designs with it).
    One design covers the range: at T = 1 ms the closed loop of a 0 Hz or a 100 Hz design is
    stable on the simulation model at 0, 50, 100 and 150 Hz (largest pole magnitude 0.9934;
    docs/environments.md)."""
    lo, hi = args.speed_range_hz
    speed = 0.5 * (lo + hi)
    cache: dict[tuple[Any, ...], LqrDesign] = rotor.__dict__.setdefault("_lqr_designs", {})
    key = (speed, float(args.control_period_s), args.lqr_weights)
    if key not in cache:
        cache[key] = design_lqr(rotor, speed_hz=speed, sample_time=float(args.control_period_s), weights=args.lqr_weights)
    return cache[key]


_ROTORS: dict[str, Rotor] = {}


def resolve_rotor(rotor: Any) -> Rotor:
    """Rotor objects for preset names and paths are shared within a process (so the baseline
    design cache hits)."""
    if isinstance(rotor, (str, os.PathLike)):
        key = os.fspath(rotor)
        if key not in _ROTORS:
            _ROTORS[key] = load_rotor(rotor)
        return _ROTORS[key]
    return load_rotor(rotor)


def env_args(task: Task, kwargs: Mapping[str, Any], owner: str) -> EnvArgs:
    """Keyword arguments of an env constructor -> :class:`EnvArgs`, checked by the core against
    its schema (unknown names: TypeError, worded as Python's own, which wrappers such as
    torchrl's GymEnv match on; bad values: ValueError naming the argument)."""
    from rotor_gym import _core

    kwargs = dict(kwargs)
    python = {k: kwargs.pop(k, v) for k, v in PYTHON_ARGS.items()}
    if python["lqr_weights"] is not None and not isinstance(python["lqr_weights"], LqrWeights):
        raise ValueError(f"lqr_weights: expected None or a rotor_gym.lqr.LqrWeights, got {type(python['lqr_weights']).__name__}")
    try:
        config = _core.env_config(task, kwargs)
    except TypeError as e:
        message = str(e).removesuffix(")") + "".join(f", {k}" for k in PYTHON_ARGS) + ")"
        raise TypeError(f"{owner}.__init__() {message}") from None
    return EnvArgs(task, config, python["rotor"], python["lqr_weights"])


def attach_batch(owner: Any, args: EnvArgs, num_envs: int, autoreset: str, max_episode_steps: int | None) -> None:
    """Builds the Rust batch for ``args`` and sets on ``owner`` (single env, vector env, SB3
    adapter): ``args``, ``_batch``, ``rotor``, ``baseline_design`` (the LQR), ``clearance`` (m,
    the observation's length scale), ``max_current`` (A per axis), ``control_period`` (s)."""
    from rotor_gym import _core

    rotor = resolve_rotor(args.rotor)
    design = baseline_design(rotor, args)
    owner.args = args
    owner._batch = _core.EnvBatch(rotor._core, args.task, args.core(), design.controller_matrices(), int(num_envs), autoreset,
                                  None if max_episode_steps is None else int(max_episode_steps))
    owner.rotor, owner.baseline_design = rotor, design
    owner.clearance = owner._batch.clearance
    owner.max_current = np.array(owner._batch.max_current)
    owner.control_period = args.control_period_s


def reset_options(options: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """``reset(options=...)`` as the core takes it (the core checks the keys and values)."""
    if not options:
        return None
    if not isinstance(options, Mapping):
        raise ValueError(f"options: expected a dict, got {type(options).__name__}")
    return dict(options)


def env_seeds(seed: int | list[int] | None, num_envs: int, rng: np.random.Generator | None) -> list[int] | None:
    """Per-env seeds: an int s gives s, s+1, ... (Gymnasium's vector convention); a list is
    taken as is; None keeps the streams (or, before any seeding, draws from ``rng``)."""
    if seed is None:
        if rng is None:
            return None
        return [int(x) for x in rng.integers(0, 2**63 - 1, size=num_envs)]
    top = 2**64 - 1
    if isinstance(seed, (list, tuple, np.ndarray)):
        seeds = [integer("seed", s, 0, top) for s in seed]
        if len(seeds) != num_envs:
            raise ValueError(f"seed: expected {num_envs} seeds, got {len(seeds)}")
    else:
        first = integer("seed", seed, 0, top - (num_envs - 1))
        seeds = [first + i for i in range(num_envs)]
    return seeds


def check_actions(actions: Any, n_envs: int, n_actions: int, vector: bool) -> np.ndarray:
    """Actions -> float64 (n_envs, n_actions); ValueError on wrong shape/dtype or non-finite
    values (naming the env index and component). Values outside [-1, 1] are clipped later."""
    a = np.asarray(actions)
    if a.dtype.kind not in "fiu":
        raise ValueError(f"action: expected a float array, got dtype {a.dtype}")
    expected = (n_envs, n_actions) if vector else (n_actions,)
    if a.shape != expected:
        raise ValueError(f"action: expected shape {expected}, got {a.shape}")
    a = a.astype(np.float64).reshape(n_envs, n_actions)
    bad = ~np.isfinite(a)
    if bad.any():
        env, comp = map(int, np.argwhere(bad)[0])
        where = f"env {env}, component {comp}" if vector else f"component {comp}"
        raise ValueError(f"action: expected finite values, got {a[env, comp]} at {where}")
    return a
