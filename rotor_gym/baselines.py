"""Classical baselines beyond the single LQR, run through the same observation/action path as
learned policies (``action_mode="direct"`` envs).

:class:`ScheduledLqrPolicy` — gain scheduling over spin speed. AMB practice answers the
speed dependence of a rotor's dynamics (gyroscopic splitting of the forward and backward modes)
with controllers designed at several speeds. Here: one :func:`rotor_gym.lqr.design_lqr` design
(same weights, period and design model as the env's baseline) per grid speed, and each episode
runs the design nearest to its spin speed (observation entry 3p, Ω / (2π·150 rad/s)). The speed
is constant within an episode, so the selection is made once per episode and never switches
mid-episode (no bumpless-transfer issue). Default grid: 50, 75, 100, 120, 130, 140, 150 Hz —
denser where the closed loop's least-damped mode (≈ 135 Hz) meets the running speed.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from rotor_gym import observation
from rotor_gym.lqr import LqrDesign, LqrPolicy, design_lqr
from rotor_gym.observation import SPIN_REFERENCE_HZ

#: Grid speeds of the scheduled LQR (Hz).
DEFAULT_GRID_HZ = (50.0, 75.0, 100.0, 120.0, 130.0, 140.0, 150.0)


class ScheduledLqrPolicy:
    """LQR designs on a speed grid; each episode uses the one nearest to its speed. SB3-style
    ``predict(obs, state, episode_start)``; the state is the chosen design's controller state
    with the design index appended (pass it back each call)."""

    def __init__(self, designs: Sequence[LqrDesign], max_current: np.ndarray | float, sensor_scale: float):
        if not designs:
            raise ValueError("designs: expected at least one LQR design")
        sizes = {d.n_states for d in designs}
        if len(sizes) != 1:
            raise ValueError(f"designs: expected designs of one state size, got {sorted(sizes)}")
        self.grid_hz = np.array([d.speed_hz for d in designs])
        self.policies = [LqrPolicy(d, max_current, sensor_scale=sensor_scale) for d in designs]
        self.p = self.policies[0]._m["b_y"].shape[1]
        self._spin = observation.index(self.p, "spin")

    @classmethod
    def for_env(cls, env: Any, grid_hz: Sequence[float] = DEFAULT_GRID_HZ) -> "ScheduledLqrPolicy":
        """Designs for a rotor_gym env (``action_mode="direct"``) at its period and LQR weights."""
        base = getattr(env, "unwrapped", env)
        if base.args.action_mode != "direct":
            raise ValueError(f"env: expected action_mode='direct' for a baseline policy, got {base.args.action_mode!r}")
        designs = [design_lqr(base.rotor, speed_hz=float(s), sample_time=float(base.control_period),
                              weights=base.args.lqr_weights) for s in grid_hz]
        return cls(designs, base.max_current, sensor_scale=base.clearance)

    def select(self, obs: np.ndarray) -> np.ndarray:
        """Index of the grid design nearest to each env's speed."""
        speed_hz = np.atleast_2d(obs)[:, self._spin] * SPIN_REFERENCE_HZ
        return np.abs(speed_hz[:, None] - self.grid_hz[None, :]).argmin(axis=1)

    def predict(self, obs: Any, state: np.ndarray | None = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, np.ndarray]:
        o = np.asarray(obs, dtype=float)
        single = o.ndim == 1
        o = np.atleast_2d(o)
        n = o.shape[0]
        n_x = self.policies[0].n_states
        if state is None:
            x, idx = np.zeros((n, n_x)), self.select(o)
        else:
            s = np.array(state, dtype=float).reshape(n, n_x + 1)
            x, idx = s[:, :n_x].copy(), s[:, n_x].astype(int)
        if episode_start is not None:
            start = np.asarray(episode_start, dtype=bool).reshape(-1)
            x[start] = 0.0
            idx[start] = self.select(o[start])
        action = np.zeros((n, self.policies[0].max_current.size))
        x_next = np.zeros_like(x)
        for k in np.unique(idx):
            rows = idx == k
            action[rows], x_next[rows] = self.policies[k].predict(o[rows], x[rows])
        out_state = np.hstack([x_next, idx[:, None].astype(float)])
        return (action[0] if single else action), out_state


class UnbalanceRejectionLqrPolicy:
    """LQR + unbalance force rejection at 1× running speed (synchronous adaptive notch).

    The synchronous part of each sensor signal is estimated by least-mean-squares against the
    references cos θ_k, sin θ_k (θ_k = Ω k T since power returned):
    ŷ_j = a_j cos θ + b_j sin θ, e = y − ŷ, a_j += μ e_j cos θ, b_j += μ e_j sin θ — the
    generalised notch of Herzog et al., "Unbalance compensation using generalized notch filters
    in the multivariable feedback of magnetic bearings", IEEE TCST 4(5), 1996, with the identity
    as its phase matrix, which is stable for small μ where the loop's sensitivity phase at Ω stays
    within ±90°. The LQR is fed e instead of y, so it stops reacting to the unbalance response and
    the rotor turns about its axis of inertia (lower synchronous currents and forces). μ = 0.005
    per 1 ms step (the notch adapts in ≈ 200 steps): with μ = 0.02 (≈ 50 steps) it destabilised
    4 of the 18 standard phase-0 episodes (success 0.78 vs the LQR's 1.00); 0.005 and 0.002 keep
    all 18. The estimates restart whenever the power is off.
    """

    def __init__(self, design: LqrDesign, max_current: np.ndarray | float, sensor_scale: float, step_size: float = 0.005):
        if not (0.0 < step_size < 1.0):
            raise ValueError(f"step_size: expected a value in (0, 1), got {step_size}")
        self.lqr = LqrPolicy(design, max_current, sensor_scale=sensor_scale)
        self.p = self.lqr._m["b_y"].shape[1]
        self._spin, self._power = observation.index(self.p, "spin"), observation.index(self.p, "power_on")
        self.mu = step_size
        self.sample_time = design.sample_time
        self.sensor_scale = sensor_scale

    @classmethod
    def for_env(cls, env: Any, step_size: float = 0.005) -> "UnbalanceRejectionLqrPolicy":
        base = getattr(env, "unwrapped", env)
        if base.args.action_mode != "direct":
            raise ValueError(f"env: expected action_mode='direct' for a baseline policy, got {base.args.action_mode!r}")
        return cls(base.baseline_design, base.max_current, base.clearance, step_size)

    def predict(self, obs: Any, state: np.ndarray | None = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, np.ndarray]:
        o = np.asarray(obs, dtype=float)
        single = o.ndim == 1
        o = np.atleast_2d(o).copy()
        n, p, n_x = o.shape[0], self.p, self.lqr.n_states
        if state is None:
            s = np.zeros((n, n_x + 2 * p + 1))
        else:
            s = np.array(state, dtype=float).reshape(n, n_x + 2 * p + 1).copy()
        if episode_start is not None:
            s[np.asarray(episode_start, dtype=bool).reshape(-1)] = 0.0
        x, ab, k = s[:, :n_x], s[:, n_x:n_x + 2 * p], s[:, -1]
        off = o[:, self._power] < 0.5
        ab[off] = 0.0
        k[off] = 0.0
        omega = o[:, self._spin] * SPIN_REFERENCE_HZ * 2.0 * np.pi
        theta = omega * k * self.sample_time
        c, sn = np.cos(theta)[:, None], np.sin(theta)[:, None]
        y = o[:, :p] * self.sensor_scale
        y_sync = ab[:, :p] * c + ab[:, p:] * sn
        e = y - y_sync
        o[:, :p] = e / self.sensor_scale
        action, x_next = self.lqr.predict(o, x)
        ab_next = ab + self.mu * np.hstack([e * c, e * sn])
        ab_next[off] = 0.0
        k_next = np.where(off, 0.0, k + 1.0)
        out = np.hstack([x_next, ab_next, k_next[:, None]])
        return (action[0] if single else action), out
