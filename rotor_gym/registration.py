"""Registers the environment ids with Gymnasium (on ``import rotor_gym``, which
``gymnasium.make("rotor_gym:RotorDrop-v0")`` does by itself)."""

from __future__ import annotations

import gymnasium

from rotor_gym.envs.drop import MAX_EPISODE_STEPS as DROP_STEPS
from rotor_gym.envs.levitate import MAX_EPISODE_STEPS as LEVITATE_STEPS

ENV_IDS = ("RotorDrop-v0", "RotorLevitate-v0")


def register() -> None:
    specs = {
        "RotorDrop-v0": ("rotor_gym.envs.drop:RotorDropEnv", "rotor_gym.envs.drop:RotorDropVectorEnv", DROP_STEPS),
        "RotorLevitate-v0": ("rotor_gym.envs.levitate:RotorLevitateEnv", "rotor_gym.envs.levitate:RotorLevitateVectorEnv", LEVITATE_STEPS),
    }
    for env_id, (entry, vector_entry, steps) in specs.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry, vector_entry_point=vector_entry, max_episode_steps=steps)
