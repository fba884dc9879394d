"""Shared by train.py and compare.py: seed ranges, hyperparameter files, algorithm registry and
the safe loading of SB3 model files.

Seeds: training uses env seeds below ``TRAIN_SEED_LIMIT`` (run seed s -> envs s*1000 + i, its
evaluation callback s*1000 + 500 + i); the comparison suite uses seeds from ``EVAL_SEED_BASE``
on. The two ranges are disjoint, which both scripts assert.

Security: an SB3 ``.zip`` model contains pickled Python objects; loading one runs code from
it. Load only files you trust (the shipped policies in ``agents/policies/`` are produced by
``train.py`` in this repository). :func:`load_model` passes ``custom_objects`` so that the
pickled schedules and spaces stored in the file are not unpickled, and loads on the CPU.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

AGENTS_DIR = Path(__file__).resolve().parent
HYPERPARAMS_DIR = AGENTS_DIR / "hyperparams"
POLICIES_DIR = AGENTS_DIR / "policies"

TRAIN_SEED_LIMIT = 1_000_000
EVAL_SEED_BASE = 1_000_000_000
MAX_RUN_SEED = 999
ENVS_PER_RUN_SEED = 1000

ALGOS = ("ppo", "sac", "td3")


def train_seed_base(seed: int) -> int:
    if not (0 <= seed <= MAX_RUN_SEED):
        raise ValueError(f"--seed: expected an integer in [0, {MAX_RUN_SEED}], got {seed}")
    return seed * ENVS_PER_RUN_SEED


def assert_disjoint(train_seeds: range | list[int], eval_seeds: range | list[int]) -> None:
    """Training and evaluation seeds must not overlap (so evaluation scenarios are unseen)."""
    if max(train_seeds) >= TRAIN_SEED_LIMIT or min(eval_seeds) < TRAIN_SEED_LIMIT:
        raise AssertionError(f"seed ranges overlap: training {min(train_seeds)}..{max(train_seeds)}, "
                             f"evaluation {min(eval_seeds)}..{max(eval_seeds)} (limit {TRAIN_SEED_LIMIT})")


def load_hyperparams(algo: str, env_id: str) -> dict[str, Any]:
    """``agents/hyperparams/<algo>.yml`` entry for ``env_id`` (yaml.safe_load: plain data only)."""
    path = HYPERPARAMS_DIR / f"{algo}.yml"
    table = yaml.safe_load(path.read_text())
    if not isinstance(table, dict) or env_id not in table:
        raise ValueError(f"{path}: expected an entry for env id {env_id!r}, found {sorted(table or {})}")
    return dict(table[env_id])


def algo_class(algo: str) -> Any:
    import stable_baselines3 as sb3

    if algo not in ALGOS:
        raise ValueError(f"--algo: expected one of {ALGOS}, got {algo!r}")
    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]


def load_model(path: str | Path) -> Any:
    """Loads an SB3 model zip written by train.py (a trusted file; see the module docstring).
    The algorithm is read from the run record next to it (``run.json``) or the file name.
    Shipped policies live in ``agents/policies/<name>/`` (``model.zip`` + ``run.json``)."""
    import json

    path = Path(path)
    record = path.with_name("run.json")
    algo = json.loads(record.read_text())["algo"] if record.exists() else next((a for a in ALGOS if a in path.name.lower()), None)
    if algo is None:
        raise ValueError(f"{path}: cannot tell the algorithm (no run.json next to it, no ppo/sac/td3 in the name)")
    safe = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0, "clip_range": lambda _: 0.0,
            "clip_range_vf": None, "exploration_schedule": lambda _: 0.0}
    return algo_class(algo).load(path, device="cpu", custom_objects=safe, print_system_info=False)
