"""Gymnasium environments ``RotorDrop-v0`` and ``RotorLevitate-v0`` (single and native vector)."""

from rotor_gym.envs.base import RotorEnv
from rotor_gym.envs.drop import RotorDropEnv, RotorDropVectorEnv
from rotor_gym.envs.levitate import RotorLevitateEnv, RotorLevitateVectorEnv
from rotor_gym.envs.vector import RotorVectorEnv

__all__ = ["RotorEnv", "RotorDropEnv", "RotorDropVectorEnv", "RotorLevitateEnv", "RotorLevitateVectorEnv", "RotorVectorEnv"]
