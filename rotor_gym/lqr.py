"""LQR with integral action and a Kalman observer: the paper's AMB controller (paper Eq. 5-8,
DESIGN §4) and the baseline every learned controller is compared with.

Design, all with maintained solvers (scipy.linalg: ``eigh``, ``expm``, ``solve_discrete_are``):

1. Plant: the simulation's linearised model about the centred, levitated rotor with AMBs on
   (``Simulation.linear_model()``: M q'' + D q' + (K - k_s Pa^T Pa) q = B i, y = C q).
2. Design model: its modes below ``cutoff_hz`` (modal truncation; the AMB negative stiffness
   makes the rigid-body modes unstable, so they are always kept), state x = [eta, eta'].
3. Zero-order-hold discretisation at the control period T (exact, matrix exponential).
4. Integral action on the sensor signals, z+ = z + T y; LQR on [x; z] from the discrete
   Riccati equation with Q = C^T Q_y C + Q_z on the integrators, R = r I.
5. Kalman filter (current-estimate form) from the discrete Riccati equation with process noise
   on the currents and white sensor noise.

The controller runs inside the Rust simulation (``Simulation.set_controller``) in the form
u = C_c x_c + D_c y + u0, x_c+ = A_c x_c + B_y y + B_u (sat(u) - u0), with x_c = [x_hat; z] and
u0 the static currents that carry the weight.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla
from threadpoolctl import threadpool_limits

from rotor_gym import _core, observation
from rotor_gym.rotor import Rotor
from rotor_gym.simulation import Simulation


@dataclass(frozen=True)
class LqrWeights:
    """Design weights (Bryson's rule: each weight is 1 / (acceptable value)^2)."""

    displacement_m: float = 5e-6
    """Acceptable sensor displacement (m)."""
    integral_m_s: float = 5e-8
    """Acceptable integral of the sensor displacement (m s)."""
    current_a: float = 2.0
    """Acceptable control current (A)."""
    current_noise_a: float = 0.5
    """Kalman process noise: current disturbance standard deviation (A)."""
    sensor_noise_m: float = 1e-7
    """Kalman measurement noise standard deviation (m)."""


@dataclass(frozen=True)
class LqrDesign:
    """A discrete LQR + integral + Kalman controller and its design data."""

    sample_time: float
    speed_hz: float
    cutoff_hz: float
    weights: LqrWeights
    a_d: np.ndarray = field(repr=False)
    b_d: np.ndarray = field(repr=False)
    c_d: np.ndarray = field(repr=False)
    gain: np.ndarray = field(repr=False)
    """State feedback [K_x, K_z] (m x (n_x + p)): u - u0 = -K_x x_bar - K_z z."""
    observer_gain: np.ndarray = field(repr=False)
    """Kalman current-estimate gain M (n_x x p): x_bar = x_hat + M (y - C x_hat)."""
    static_currents: np.ndarray = field(repr=False)

    @property
    def n_states(self) -> int:
        return self.a_d.shape[0]

    def controller_matrices(self) -> dict[str, np.ndarray]:
        """(a, b_y, b_u, c, d, u0) of the controller state x_c = [x_hat; z]."""
        a, b, c = self.a_d, self.b_d, self.c_d
        n, p = a.shape[0], c.shape[0]
        m_gain = self.observer_gain
        k_x, k_z = self.gain[:, :n], self.gain[:, n:]
        i_mc = np.eye(n) - m_gain @ c
        a_c = np.block([[a @ i_mc, np.zeros((n, p))], [np.zeros((p, n)), np.eye(p)]])
        b_y = np.vstack([a @ m_gain, self.sample_time * np.eye(p)])
        b_u = np.vstack([b, np.zeros((p, b.shape[1]))])
        c_c = np.hstack([-k_x @ i_mc, -k_z])
        d_c = -k_x @ m_gain
        return {"a": a_c, "b_y": b_y, "b_u": b_u, "c": c_c, "d": d_c, "u0": np.array(self.static_currents, float)}

    def install(self, sim: Simulation) -> None:
        """Runs this controller inside ``sim`` from its next step on."""
        m = self.controller_matrices()
        sim.set_controller(m["a"], m["b_y"], m["b_u"], m["c"], m["d"], m["u0"])

    def closed_loop_poles(self, plant: dict[str, np.ndarray]) -> np.ndarray:
        """Discrete closed-loop poles of this controller on a linear plant (``linear_model()``
        of any simulation model, e.g. the default reduced model or the full-order model)."""
        a_p, b_p, c_p = discretise(*state_space(plant), self.sample_time)
        m = self.controller_matrices()
        # u = C_c x_c + D_c y, y = C_p x_p (deviation currents; no saturation).
        top = np.hstack([a_p + b_p @ m["d"] @ c_p, b_p @ m["c"]])
        bottom = np.hstack([m["b_y"] @ c_p + m["b_u"] @ m["d"] @ c_p, m["a"] + m["b_u"] @ m["c"]])
        return np.linalg.eigvals(np.vstack([top, bottom]))

    def to_dict(self) -> dict[str, Any]:
        return {"sample_time_s": self.sample_time, "speed_hz": self.speed_hz, "cutoff_hz": self.cutoff_hz,
                "design_states": self.n_states, "static_currents_a": list(map(float, self.static_currents)),
                "weights": self.weights.__dict__}


def state_space(plant: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """First-order form x = [q, q'] of M q'' + D q' + K q = B u, y = C q."""
    m, d, k, b, c = (plant[key] for key in ("M", "D", "K", "B", "C"))
    n = m.shape[0]
    m_inv_k = np.linalg.solve(m, k)
    m_inv_d = np.linalg.solve(m, d)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-m_inv_k, -m_inv_d]])
    bb = np.vstack([np.zeros((n, b.shape[1])), np.linalg.solve(m, b)])
    cc = np.hstack([c, np.zeros((c.shape[0], n))])
    return a, bb, cc


def modal_design_model(plant: dict[str, np.ndarray], cutoff_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Modal truncation: modes of (K, M) with |omega| below the cutoff (negative omega^2 = the
    unstable modes of the AMB negative stiffness), mass-normalised; state [eta, eta']."""
    m, d, k, b, c = (plant[key] for key in ("M", "D", "K", "B", "C"))
    w2, phi = sla.eigh(k, m)
    keep = np.abs(w2) < (2.0 * np.pi * cutoff_hz) ** 2
    phi = phi[:, keep]
    modal = {"M": np.eye(phi.shape[1]), "K": np.diag(w2[keep]), "D": phi.T @ d @ phi, "B": phi.T @ b, "C": c @ phi}
    return state_space(modal)


def discretise(a: np.ndarray, b: np.ndarray, c: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation: expm([[A, B], [0, 0]] T)."""
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = a, b
    e = sla.expm(big * t)
    return e[:n, :n], e[:n, n:], c


@threadpool_limits.wrap(limits=1)
def design_lqr(rotor: Rotor, speed_hz: float = 0.0, *, sample_time: float | None = None, cutoff_hz: float = 1500.0,
               weights: LqrWeights | None = None, plant: dict[str, np.ndarray] | None = None) -> LqrDesign:
    """Designs the controller for ``rotor`` at ``speed_hz`` (gyroscopic terms at that speed).

    BLAS and LAPACK run on one thread inside the design (``threadpoolctl``), whatever the process
    has set: with more threads OpenBLAS splits its products differently, and the Riccati
    solutions, hence the gains, changed at round-off level with the thread count. That was enough
    to move chaotic drops, so the same seed gave other episodes on machines with other core counts
    or ``OPENBLAS_NUM_THREADS``.
    """
    weights = weights or LqrWeights()
    if not rotor.ambs:
        raise ValueError(f"rotor: expected at least one [[amb]] entry for an AMB controller on '{rotor.name}', got none")
    if sample_time is None:
        sample_time = float(_core.simulation_defaults()["control_period"])
    if not (np.isfinite(sample_time) and sample_time > 0):
        raise ValueError(f"sample_time: expected a positive control period in s, got {sample_time}")
    if not (np.isfinite(cutoff_hz) and cutoff_hz > 0):
        raise ValueError(f"cutoff_hz: expected a positive frequency in Hz, got {cutoff_hz}")
    sim = Simulation(rotor, speed_hz=speed_hz, unbalance_gmm=0.0, control_period=sample_time)
    static = sim.levitate_static()
    plant = plant if plant is not None else sim.linear_model()
    a, b, c = discretise(*modal_design_model(plant, cutoff_hz), sample_time)
    n, m_in, p = a.shape[0], b.shape[1], c.shape[0]

    # Integral action: z+ = z + T y.
    a_aug = np.block([[a, np.zeros((n, p))], [sample_time * c, np.eye(p)]])
    b_aug = np.vstack([b, np.zeros((p, m_in))])
    q_y = np.eye(p) / weights.displacement_m**2
    q = np.zeros((n + p, n + p))
    q[:n, :n] = c.T @ q_y @ c
    q[n:, n:] = np.eye(p) / weights.integral_m_s**2
    q += 1e-9 * np.trace(q) / (n + p) * np.eye(n + p)  # detectability of every state
    r = np.eye(m_in) / weights.current_a**2
    p_lqr = sla.solve_discrete_are(a_aug, b_aug, q, r)
    gain = np.linalg.solve(r + b_aug.T @ p_lqr @ b_aug, b_aug.T @ p_lqr @ a_aug)

    # Kalman filter: x+ = A x + B (u + w), y = C x + v.
    w = weights.current_noise_a**2 * (b @ b.T) + 1e-12 * np.trace(b @ b.T) / n * np.eye(n)
    v = weights.sensor_noise_m**2 * np.eye(p)
    p_kf = sla.solve_discrete_are(a.T, c.T, w, v)
    observer = p_kf @ c.T @ np.linalg.inv(c @ p_kf @ c.T + v)
    return LqrDesign(sample_time, float(speed_hz), float(cutoff_hz), weights, a, b, c, gain, observer, np.asarray(static))


def controller_transfer(design: LqrDesign, z: complex) -> np.ndarray:
    """K(z): sensor signals -> current deviations, including the applied-current feedback of the
    controller state (no saturation): x+ = (A + B_u C) x + (B_y + B_u D) y, u = C x + D y."""
    m = design.controller_matrices()
    a = m["a"] + m["b_u"] @ m["c"]
    b = m["b_y"] + m["b_u"] @ m["d"]
    return m["c"] @ np.linalg.solve(z * np.eye(a.shape[0]) - a, b) + m["d"]


def sensitivity_peaks(design: LqrDesign, plant: dict[str, np.ndarray], n_frequencies: int = 400) -> np.ndarray:
    """Peak over frequency (up to Nyquist) of each loop's input sensitivity |S_jj|, S = (I - K P)^-1
    with the loop broken at the current input j of the AMB axis j (ISO 14839-3 measures the
    sensitivity by injecting at the controller output). Shape (n_loops,), linear (not dB)."""
    a_p, b_p, c_p = discretise(*state_space(plant), design.sample_time)
    nyquist = 0.5 / design.sample_time
    freqs = np.geomspace(1.0, nyquist * 0.999, n_frequencies)
    peaks = np.zeros(b_p.shape[1])
    eye_p = np.eye(a_p.shape[0])
    for f in freqs:
        z = np.exp(2j * np.pi * f * design.sample_time)
        p_z = c_p @ np.linalg.solve(z * eye_p - a_p, b_p)
        s = np.linalg.inv(np.eye(b_p.shape[1]) - controller_transfer(design, z) @ p_z)
        peaks = np.maximum(peaks, np.abs(np.diag(s)))
    return peaks


def pole_table(poles_z: np.ndarray, sample_time: float) -> list[dict[str, float]]:
    """Discrete poles as continuous-equivalent s = ln(z)/T: frequency (Hz), damping ratio, |z|;
    one entry per conjugate pair (Im s >= 0), least damped first."""
    s = np.log(poles_z.astype(complex)) / sample_time
    rows = []
    for z, sv in zip(poles_z, s):
        if sv.imag < 0:
            continue
        wn = abs(sv)
        rows.append({"frequency_hz": float(wn / (2 * np.pi)), "damped_frequency_hz": float(sv.imag / (2 * np.pi)),
                     "damping_ratio": float(-sv.real / wn) if wn > 0 else 1.0, "magnitude": float(abs(z))})
    rows.sort(key=lambda r: r["damping_ratio"])
    return rows


class LqrPolicy:
    """The LQR baseline as a policy with the stable-baselines3 interface
    ``predict(obs, state=None, episode_start=None, deterministic=True) -> (action, state)``.

    Two observation forms:

    * raw (``sensor_scale=None``): ``obs`` are the sensor signals ``[S0 x, S0 y, ...]`` in m,
      shape (p,) or (n_envs, p);
    * environment observations (:meth:`for_env`): the first p entries are the sensor signals
      divided by ``sensor_scale`` (the TDB clearance) and entry 3p + 1 is the AMB power flag;
      while the power is off the controller is held in its initial state (it restarts when
      power returns, as the environments' built-in baseline does).

    ``action``: currents / ``max_current`` in [-1, 1] (clipped), shape (m,) or (n_envs, m) — the
    same controller that :meth:`LqrDesign.install` runs inside the simulation; the state
    returned is the controller state [x_hat; z] per environment (pass it back next call), reset
    where ``episode_start`` is true. The applied current is taken as the clipped command (what
    the amplifier delivers). With ``action_mode="direct"`` envs this is the baseline the
    learned policies are compared with, through the same observations and actions.
    """

    def __init__(self, design: LqrDesign, max_current: np.ndarray | float, sensor_scale: float | None = None):
        self.design = design
        self._m = design.controller_matrices()
        self.max_current = np.broadcast_to(np.asarray(max_current, dtype=float), self._m["u0"].shape).copy()
        self.sensor_scale = sensor_scale
        self._power = observation.index(self._m["b_y"].shape[1], "power_on")

    @classmethod
    def for_env(cls, env: Any) -> "LqrPolicy":
        """The baseline of a rotor_gym env (single, vector or SB3 adapter): its design, current
        limits and observation scale. The env must use ``action_mode="direct"``."""
        base = getattr(env, "unwrapped", env)
        if base.args.action_mode != "direct":
            raise ValueError(f"env: expected action_mode='direct' for the LQR policy (residual mode already adds it), got {base.args.action_mode!r}")
        return cls(base.baseline_design, base.max_current, sensor_scale=base.clearance)

    @property
    def n_states(self) -> int:
        return self._m["a"].shape[0]

    def initial_state(self, n_envs: int = 1) -> np.ndarray:
        return np.zeros((n_envs, self.n_states))

    def predict(self, obs: Any, state: np.ndarray | None = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, np.ndarray]:
        o = np.asarray(obs, dtype=float)
        single = o.ndim == 1
        o = np.atleast_2d(o)
        p = self._m["b_y"].shape[1]
        power = self._power
        need = p if self.sensor_scale is None else power + 1
        if o.ndim != 2 or o.shape[1] < need or (self.sensor_scale is None and o.shape[1] != p) or not np.isfinite(o).all():
            raise ValueError(f"obs: expected finite observations with {need} entries, shape ({need},) or (n_envs, {need}), got {np.shape(obs)}")
        y = o[:, :p] if self.sensor_scale is None else o[:, :p] * self.sensor_scale
        x = self.initial_state(y.shape[0]) if state is None else np.array(state, dtype=float, copy=True).reshape(y.shape[0], -1)
        if episode_start is not None:
            x[np.asarray(episode_start, dtype=bool).reshape(-1)] = 0.0
        off = np.zeros(y.shape[0], bool) if self.sensor_scale is None else o[:, power] < 0.5
        x[off] = 0.0
        m = self._m
        u = x @ m["c"].T + y @ m["d"].T + m["u0"]
        applied = np.clip(u, -self.max_current, self.max_current)
        x_next = x @ m["a"].T + y @ m["b_y"].T + (applied - m["u0"]) @ m["b_u"].T
        x_next[off] = 0.0
        applied[off] = 0.0
        action = applied / self.max_current
        return (action[0] if single else action), x_next
