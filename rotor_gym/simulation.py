"""Time-domain simulation and the rotor-drop scenario (Python face of the Rust core)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Literal

import numpy as np

from rotor_gym import _core
from rotor_gym.rotor import Rotor

Model = Literal["reduced", "full"]
Fault = Literal["none", "power_loss", "controller_trip"]


#: Most control periods one ``run`` records (10**7 periods = 1000 s at 0.1 ms, ~2.4 GB of
#: recording for the paper rotor); longer runs are a mistake or belong in several calls.
MAX_RUN_PERIODS = 10**7
#: Most control periods one ``step`` call advances (nothing is recorded).
MAX_STEP_PERIODS = 10**9


@lru_cache(maxsize=None)
def simulation_schema() -> dict[str, Any]:
    """JSON schema of the simulation arguments: the Rust core's one schema,
    ``rotor_core::sim::SimSpec`` (rust/rotor-core/src/sim/spec.rs), with types, descriptions
    and units."""
    return json.loads(_core.simulation_schema())


def simulation_defaults(drop: bool = False) -> dict[str, Any]:
    """Every simulation argument's default (of :func:`drop` and the dropdown with ``drop=True``)."""
    return _core.simulation_defaults(drop)


def _effect_keys() -> tuple[str, ...]:
    props = simulation_schema()["properties"]
    return tuple(k for k, p in props.items() if p.get("group") == "effect")


#: Physics beyond the paper's assumptions (docs/fidelity.md), keyword arguments of
#: :class:`Simulation`, :func:`drop` and :func:`rotor_gym.dropdown.dropdown`: the schema's
#: arguments of group "effect" (spin_down, spin_drive, drive_torque, windage, speed_quantum,
#: rolling_tdb, amplifier, bus_voltage, coil_inductance, coil_resistance,
#: current_bandwidth_hz; descriptions in :func:`arguments_table`). Every one is off by default
#: (None / False), which keeps the rotor file's settings — for the presets the paper's constant
#: speed, sleeve TDBs and ideal currents.
EFFECT_KEYS = _effect_keys()


#: Simulation arguments that the dropdown and the sweep pass through besides the effects: the
#: contact-period integrator ("hht" or "modal", docs/performance.md).
PASS_THROUGH_KEYS = ("integrator",)


def effects_kwargs(effects: dict[str, Any]) -> dict[str, Any]:
    """The effect keyword arguments (and :data:`PASS_THROUGH_KEYS`) that are set (not None),
    checked by name."""
    unknown = sorted(set(effects) - set(EFFECT_KEYS) - set(PASS_THROUGH_KEYS))
    if unknown:
        raise TypeError(f"unexpected keyword argument(s) {', '.join(unknown)}; physics effects: {', '.join(EFFECT_KEYS)}; "
                        f"also: {', '.join(PASS_THROUGH_KEYS)}")
    return {k: v for k, v in effects.items() if v is not None}


def arguments_table(drop: bool = False) -> str:
    """The simulation arguments (name, default, meaning) as an rst-style table, generated from
    the core's schema (``drop=True``: the defaults of :func:`drop`)."""
    props = simulation_schema()["properties"]
    defaults = _core.simulation_defaults(drop)
    rows = [(k, repr(v), " ".join(props[k].get("description", "").split())) for k, v in defaults.items()]
    w0, w1 = max(len(r[0]) for r in rows), max(len(r[1]) for r in rows)
    rule = "=" * w0 + " " + "=" * w1 + " " + "=" * 40
    lines = [rule] + [f"{a:<{w0}} {d:<{w1}} {m}" for a, d, m in rows] + [rule]
    return "\n".join("    " + line for line in lines)


def _call(what: str, f: Any, *args: Any, **kwargs: Any) -> Any:
    """Calls the core; an unknown argument's TypeError names the function."""
    try:
        return f(*args, **kwargs)
    except TypeError as e:
        if "unexpected keyword argument" in str(e):
            raise TypeError(f"{what}() {e}") from None
        raise


def _periods(name: str, value: object, top: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 <= value <= top:
        raise ValueError(f"{name}: expected an integer number of control periods from 0 to {top}, got {value!r}")
    return int(value)


class Simulation:
    """A rotor-AMB-TDB simulation; one :meth:`step` is one control period.

    ``Simulation(rotor, speed_hz=0.0, model="reduced", **kwargs)``: ``rotor`` a
    :class:`~rotor_gym.Rotor`; every other argument (speeds in Hz, unbalance in g mm, phases in
    degrees, otherwise SI) is the Rust core's schema of simulation arguments
    (rust/rotor-core/src/sim/spec.rs; :func:`simulation_schema`):

{table}

    A diverging integration raises :class:`rotor_gym.SimulationDiverged` and the simulation
    stays stopped.
    """

    def __init__(self, rotor: Rotor, speed_hz: float | None = None, model: Model | None = None, **kwargs: Any):
        self.rotor = rotor
        given = {k: v for k, v in (("speed_hz", speed_hz), ("model", model)) if v is not None}
        self._sim = _call("Simulation", _core.Simulation, rotor._core, **given, **kwargs)

    def levitate_static(self) -> np.ndarray:
        """Levitated at the centre on static currents (sensors read zero); returns the currents (A)."""
        return self._sim.levitate_static()

    def rest_on_tdbs(self) -> None:
        """At rest on the TDBs with the AMBs unpowered (static equilibrium)."""
        self._sim.rest_on_tdbs()

    def set_currents(self, currents: Any) -> None:
        """Control currents ``[AMB0 x, AMB0 y, AMB1 x, ...]`` (A); saturated at +-max_current and
        held until the next call."""
        self._sim.set_currents([float(c) for c in np.asarray(currents, dtype=float).ravel()])

    @property
    def fault(self) -> Fault:
        """AMB fault mode: 'none', 'power_loss' (no AMB force) or 'controller_trip' (bias on,
        control currents zero)."""
        return self._sim.fault

    @fault.setter
    def fault(self, value: Fault) -> None:
        self._sim.fault = value

    def step(self, periods: int = 1) -> None:
        """Advances ``periods`` control periods (GIL released; Ctrl-C stops it between periods)."""
        self._sim.step(_periods("periods", periods, MAX_STEP_PERIODS))

    def run(self, periods: int) -> dict[str, np.ndarray]:
        """Runs ``periods`` control periods with the currents held and returns the recording:
        ``time_s`` (N,), ``sensors_m`` and ``currents_a`` (N, 2 n_amb), ``tdb_x_m``, ``tdb_y_m``,
        ``tdb_fx_n``, ``tdb_fy_n``, ``tdb_penetration_m``, ``race_rad_s`` (N, n_tdb), ``coil_currents_a``
        (N, 2 n_amb), ``spin_rad_s`` (N,); N = periods + 1.
        At most :data:`MAX_RUN_PERIODS` periods per call (the recording is kept in memory)."""
        return self._sim.run(_periods("periods", periods, MAX_RUN_PERIODS))

    @property
    def time(self) -> float:
        return self._sim.time

    @property
    def steps(self) -> int:
        """Integration steps taken so far."""
        return self._sim.steps

    @property
    def free_periods(self) -> int:
        """Control periods integrated by the exact free-flight map (the rest used HHT substeps)."""
        return self._sim.free_periods

    @property
    def currents(self) -> np.ndarray:
        """Held (commanded, saturated) currents (A)."""
        return self._sim.currents

    @property
    def coil_currents(self) -> np.ndarray:
        """Coil currents (A): the amplifier outputs with ``amplifier=``, else the held currents."""
        return self._sim.coil_currents

    @property
    def spin(self) -> float:
        """Spin speed now (rad/s): constant, or the spin state with ``spin_down=True``."""
        return self._sim.spin

    @property
    def spin_inertia(self) -> float | None:
        """Polar inertia I_p of the spin dynamics (kg m^2); None at constant speed."""
        return self._sim.spin_inertia

    @property
    def race_speeds(self) -> np.ndarray:
        """Race speed of each TDB (rad/s; 0 for sleeve TDBs)."""
        return self._sim.race_speeds

    def energy_log(self) -> dict[str, float]:
        """Energy dissipated since the statistics were reset (J): friction_j, race_drag_j,
        spin_drive_j; integrated only with spin dynamics or rolling TDBs."""
        return self._sim.energy_log()

    def sensors(self) -> np.ndarray:
        """Sensor signals ``[S0 x, S0 y, ...]`` (m)."""
        return self._sim.sensors()

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Physical displacements and velocities of every DoF ([x, y, theta_x, theta_y] per node)."""
        return self._sim.state()

    def linear_model(self) -> dict[str, np.ndarray]:
        """The linearised plant about the centred rotor with the AMBs on, in the simulation's
        generalised coordinates: M, K (with the AMB negative stiffness), D (C + Omega G), B
        (currents -> forces, n x 2 n_amb), C (coordinates -> sensors); for controller design."""
        return self._sim.linear_model()

    def model_data(self) -> dict[str, Any]:
        """The model the simulation integrates, for independent re-implementations
        (``rotor_gym.crosscheck``): M, K, D, gravity load, P (local DoFs from generalised), the
        local-DoF layout (tdb, amb, sensor, unbalance offsets), unbalance, state q and v,
        nonlinear_rows, spin, time, hht_alpha, control_period, substeps."""
        return self._sim.model_data()

    def set_controller(self, a: np.ndarray, b_y: np.ndarray, b_u: np.ndarray, c: np.ndarray, d: np.ndarray,
                       u0: np.ndarray, x0: np.ndarray | None = None) -> None:
        """Installs a discrete controller, run by :meth:`step` every control period (y sensors,
        u currents): u = C x + D y + u0, x+ = A x + B_y y + B_u (sat(u) - u0)."""
        f = lambda m: np.ascontiguousarray(m, dtype=float)  # noqa: E731
        self._sim.set_controller(f(a), f(b_y), f(b_u), f(c), f(d), f(u0), None if x0 is None else f(x0))

    def clear_controller(self) -> None:
        """Removes the controller (the currents stay as last commanded)."""
        self._sim.clear_controller()

    def tdb_forces(self) -> list[dict[str, Any]]:
        """Force of each TDB on the rotor now (N), penetration (m), sliding velocity (m/s)."""
        return self._sim.tdb_forces()


@dataclass(frozen=True)
class DropResult:
    """Outcome of :func:`drop`. ``to_dict()`` is the ``rotor-gym drop --json`` schema."""

    tdb: dict[str, dict[str, float]]
    simulated_time_s: float
    wall_time_s: float
    model: str
    steps: int
    static_currents_a: list[float]
    diverged: str | None
    trace: dict[str, Any] = field(repr=False)
    """Recording from the power loss on, once per control period (see :meth:`Simulation.run`)."""
    spin: dict[str, float] | None = None
    """With ``spin_down``: initial_speed_hz, final_speed_hz, speed_lost_hz, mean_deceleration_hz_s,
    polar_inertia_kg_m2, friction_energy_j, race_drag_energy_j; None at constant speed."""

    def to_dict(self) -> dict[str, Any]:
        d = {"tdb": self.tdb, "simulated_time_s": self.simulated_time_s, "wall_time_s": self.wall_time_s,
             "model": self.model, "steps": self.steps, "static_currents_a": self.static_currents_a,
             "diverged": self.diverged}
        if self.spin is not None:
            d["spin"] = self.spin
        return d


def drop(rotor: Rotor, speed_hz: float | None = None, unbalance_gmm: float | None = None, phase_deg: float | None = None,
         duration: float = 0.5, model: Model | None = None, **kwargs: Any) -> DropResult:
    """Rotor drop: levitated on static AMB currents at ``speed_hz`` (default 50 Hz), AMB power cut
    at t = 0, then ``duration`` seconds of falling and bouncing on the TDBs. The unbalance
    (g mm, default 0) sits at the rotor file's [unbalance] node. ``kwargs``: any other
    argument of :class:`Simulation` (physics effects :data:`EFFECT_KEYS`, all off by default);
    an effect given as None is left at its default."""
    given = {k: v for k, v in (("speed_hz", speed_hz), ("unbalance_gmm", unbalance_gmm), ("phase_deg", phase_deg),
                               ("model", model)) if v is not None}
    kwargs = {k: v for k, v in kwargs.items() if not (k in EFFECT_KEYS and v is None)}
    d = _call("drop", _core.drop, rotor._core, float(duration), **given, **kwargs)
    tdb = {t.pop("name"): t for t in d["tdb"]}
    return DropResult(tdb, d["simulated_time_s"], d["wall_time_s"], d["model"], d["steps"],
                      d["static_currents_a"], d["diverged"], d["trace"], d.get("spin"))


Simulation.__doc__ = (Simulation.__doc__ or "").replace("{table}", arguments_table())
