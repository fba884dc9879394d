"""``RotorDrop-v0``: catch a dropped, spinning rotor and re-levitate it."""

from __future__ import annotations

from rotor_gym.envs import _docs
from rotor_gym.envs.base import RotorEnv
from rotor_gym.envs.vector import RotorVectorEnv

MAX_EPISODE_STEPS = 300


DOC = """Catch a dropped, spinning rotor on its touchdown bearings and re-levitate it.

    ## Description

    A 627 kg flexible compressor rotor (76-node Timoshenko FE model reduced to 50 Craig-Bampton
    coordinates; ``rotor="paper"``) runs at 50-150 Hz on three active magnetic bearings, levitated
    by the baseline LQR, with a random unbalance at the exciter end. The AMB power is lost for a
    random 20-200 ms: the rotor drops onto its touchdown bearings (TDBs; 0.2 mm clearance, the
    paper's Hertz contact with Hunt-Crossley damping and Coulomb-Stribeck friction) and bounces or
    whirls. When the power returns the agent commands the six AMB currents and must catch the
    rotor and lift it back to the bearing axis without large TDB forces, within the current limits.
""" + _docs.ACTION + _docs.OBSERVATION + _docs.REWARDS + """
    ## Starting State

    Each reset draws (uniformly, from a per-env random stream): speed in ``speed_range_hz``,
    unbalance in ``unbalance_range_gmm`` at the rotor file's [unbalance] node with phase in
    ``phase_range_deg``, power-loss duration in ``power_loss_range_s``. The rotor starts levitated
    on the static currents and is held by the baseline for ``settle_time_s`` (10 ms); then the
    fault (``fault_mode``: ``"power_loss"``, all AMB forces zero, or ``"controller_trip"``, bias on
    and control currents zero) lasts the sampled duration. With ``power_loss_in_reset=True``
    (default) all this happens inside ``reset``: the first observation is the moment the power
    returns (rotor on or bouncing in the TDBs) and every step is controlled. With ``False`` the
    episode starts at the power loss; actions have no effect until power returns (observation
    index 19 = 0).

    ``reset(options=...)`` overrides any range for one episode: ``speed_range_hz``,
    ``unbalance_range_gmm``, ``phase_range_deg``, ``power_loss_range_s`` (a number fixes the
    value) or the aliases ``speed_hz``, ``unbalance_gmm``, ``phase_deg``, ``power_loss_s``, and
    ``fault_mode``; and any plant range (domain randomisation, below) by its argument name or
    the name without ``_range`` (``amb_current_stiffness_scale``, ``amb_negative_stiffness_scale``,
    ``amb_max_current_scale``,
    ``sensor_bias_m``, ``sensor_noise_m``, ``tdb_support_stiffness_scale``,
    ``tdb_support_damping_scale``, ``tdb_friction_dynamic``).

    Domain randomisation: the ``amb_*``, ``sensor_*_range_m`` and ``tdb_*`` range arguments draw
    the simulated plant per episode (per AMB, sensor channel or TDB, uniform; from a stream of
    the seed separate from the episode's own draws) and report it in ``info``. The controllers
    see the nominal model only (baseline LQR, action scaling, observation normalisation).
    Defaults: the nominal plant, bitwise the episodes without these arguments.

    ``reset_bank=N`` (N > 0) makes resets cheap: a reset without options restores one of N starts
    shared by every env of the same configuration in the process (drawn uniformly, with
    replacement, from the env's stream; the sensor noise is reseeded), each built once as exactly
    the direct reset of a fixed seed. One episode's start is distributed as a direct reset's;
    episodes share N starts. ``reset(options=...)`` bypasses the bank. ``info["reset_bank_entry"]``
    is the entry (-1: a direct reset); ``reset_bank_dir`` caches entries on disk
    (docs/performance.md).
""" + _docs.EPISODE_END.format(steps=MAX_EPISODE_STEPS, seconds=MAX_EPISODE_STEPS / 1000) + """
    ## Arguments

    ``gymnasium.make("RotorDrop-v0", **kwargs)``; ``gymnasium.make_vec("RotorDrop-v0", num_envs=N,
    **kwargs)`` gives the native :class:`RotorDropVectorEnv`.

""" + _docs.arguments_table("drop") + """
    ## Version History

    * v0: initial version (rotor_gym 0.1).
"""


class RotorDropEnv(RotorEnv):
    __doc__ = DOC
    _task = "drop"


class RotorDropVectorEnv(RotorVectorEnv):
    __doc__ = "Native vector version of ``RotorDrop-v0`` (see :class:`RotorDropEnv` and :class:`RotorVectorEnv`).\n\n    " + DOC
    _task = "drop"
