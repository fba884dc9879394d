"""``RotorLevitate-v0``: lift the rotor from its touchdown bearings to the bearing axis."""

from __future__ import annotations

from rotor_gym.envs import _docs
from rotor_gym.envs.base import RotorEnv
from rotor_gym.envs.vector import RotorVectorEnv

MAX_EPISODE_STEPS = 200


DOC = """Lift the rotor from rest on its touchdown bearings to the bearing axis and hold it there.

    ## Description

    The 627 kg flexible compressor rotor of the paper (``rotor="paper"``) rests on its three
    touchdown bearings (0.2 mm radial clearance), optionally spinning. The AMBs are powered from
    the first step; the agent commands the six AMB currents and must lift the rotor to the axis
    and hold it, with small currents and without TDB impacts.
""" + _docs.ACTION + _docs.OBSERVATION + _docs.REWARDS + """
    ## Starting State

    Static equilibrium at rest on the TDBs under gravity (contact law without friction; the spin
    is applied from there: a spinning rotor has no static equilibrium on its TDBs). Each reset
    draws a speed in ``speed_range_hz`` (default 0: at rest) and an unbalance in
    ``unbalance_range_gmm`` (default 0) with phase in ``phase_range_deg``. ``reset(options=...)``
    overrides them for one episode (``speed_hz``, ``unbalance_gmm``, ``phase_deg`` or the range
    keys).
""" + _docs.EPISODE_END.format(steps=MAX_EPISODE_STEPS, seconds=MAX_EPISODE_STEPS / 1000) + """
    ## Arguments

    ``gymnasium.make("RotorLevitate-v0", **kwargs)``; ``gymnasium.make_vec("RotorLevitate-v0",
    num_envs=N, **kwargs)`` gives the native :class:`RotorLevitateVectorEnv`.

""" + _docs.arguments_table("levitate") + """
    ## Version History

    * v0: initial version (rotor_gym 0.1).
"""


class RotorLevitateEnv(RotorEnv):
    __doc__ = DOC
    _task = "levitate"


class RotorLevitateVectorEnv(RotorVectorEnv):
    __doc__ = "Native vector version of ``RotorLevitate-v0`` (see :class:`RotorLevitateEnv`).\n\n    " + DOC
    _task = "levitate"
