"""rotor_gym: a flexible high-speed rotor on three active magnetic bearings with touchdown bearings.

The physics lives in a Rust core (``rotor_gym._core``); this package adds the Python API:

>>> from rotor_gym import Rotor
>>> rotor = Rotor.preset("ross-example")
>>> rotor.modal(speed_hz=50.0).modes[0].whirl
'backward'

Environments (Gymnasium): ``gymnasium.make("rotor_gym:RotorDrop-v0")``, ``"RotorLevitate-v0"``,
``gymnasium.make_vec(..., num_envs=N)`` (native Rust batch), ``rotor_gym.sb3.RotorVecEnv`` (SB3).

Units are SI (m, kg, s, N, rad); spin speeds are given in Hz at this interface.
DoF order per node: ``[x, y, theta_x, theta_y]`` with dx/dz = +theta_y, dy/dz = -theta_x
(ROSS's convention; y vertical, gravity along -y, spin about +z).
"""

from rotor_gym._core import InternalError, NumericalError, RotorFileError, RotorGymError, SimulationDiverged, __version__
from rotor_gym.rotor import CampbellResult, ModalResult, Mode, Rotor, UndampedResult
from rotor_gym.simulation import DropResult, Simulation, drop
from rotor_gym.registration import ENV_IDS, register as _register_envs

_register_envs()

__all__ = [
    "CampbellResult",
    "DropResult",
    "ENV_IDS",
    "ModalResult",
    "Mode",
    "InternalError",
    "NumericalError",
    "Rotor",
    "RotorFileError",
    "RotorGymError",
    "Simulation",
    "SimulationDiverged",
    "UndampedResult",
    "__version__",
    "drop",
]
