"""Registers the environment ids with Gymnasium (on ``import rotor_gym``, which
``gymnasium.make("rotor_gym:RotorDrop-v0")`` does by itself)."""

from __future__ import annotations

import gymnasium

from rotor_gym.envs.drop import MAX_EPISODE_STEPS as DROP_STEPS
from rotor_gym.envs.levitate import MAX_EPISODE_STEPS as LEVITATE_STEPS

ENV_IDS = ("RotorDrop-v0", "RotorDrop-v1", "RotorLevitate-v0")
#: Keyword arguments that define each version beyond v0 (Gymnasium's versioning: v0 stays
#: reproducible; v1 integrates the contact periods with the modal integrator).
VERSION_KWARGS = {"RotorDrop-v1": {"integrator": "modal"}}


def register() -> None:
    specs = {
        "RotorDrop-v0": ("rotor_gym.envs.drop:RotorDropEnv", "rotor_gym.envs.drop:RotorDropVectorEnv", DROP_STEPS),
        "RotorDrop-v1": ("rotor_gym.envs.drop:RotorDropEnv", "rotor_gym.envs.drop:RotorDropVectorEnv", DROP_STEPS),
        "RotorLevitate-v0": ("rotor_gym.envs.levitate:RotorLevitateEnv", "rotor_gym.envs.levitate:RotorLevitateVectorEnv", LEVITATE_STEPS),
    }
    for env_id, (entry, vector_entry, steps) in specs.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry, vector_entry_point=vector_entry, max_episode_steps=steps,
                               kwargs=dict(VERSION_KWARGS.get(env_id, {})))
