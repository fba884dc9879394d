r"""Independent NumPy/SciPy re-implementation of the reduced-model rotor drop (issue 7).

A cross-check of the Rust core and the baseline of ``rotor-gym bench``. It integrates the same
equations with the same integrator and contact law as the core, written for reading, not speed.
The *linear* model (Craig–Bampton matrices in generalised coordinates q) and the initial state
come from the core through ``Simulation.model_data()``. Everything that happens after t = 0
is re-implemented here: time stepping, Newton iteration, contact law, unbalance, statistics.

Sources (the Rust code this mirrors):

* ``rust/rotor-core/src/sim/hht.rs``: HHT-α step with the contact Newton on the local DoFs;
* ``rust/rotor-core/src/sim/modal_step.rs``: the modal contact integrator (``integrator="modal"``,
  RotorDrop-v1), re-implemented in :class:`_Modal` with a different factorisation (complex
  diagonalisation by SciPy) and a full Newton iteration;
* ``rust/rotor-core/src/forces/tdb.rs``: the TDB force law;
* ``rust/rotor-core/src/sim/simulation/stepping.rs``: external forces, fixed substeps, TDB statistics;
* ``rust/rotor-core/src/scenario/drop.rs``: the drop scenario;
* ``rust/rotor-core/src/sim/recording.rs``: one sample per control period.

Equation of motion (SI units; q generalised coordinates, u = P q the local physical DoFs in m)
-----------------------------------------------------------------------------------------------

    M q̈ + D q̇ + K q = g + Pᵀ f_loc(t) + Pₙᵀ F(Pₙ q, Pₙ q̇),   D = C + Ω G,

with g the gravity load, f_loc the unbalance force m e Ω² [cos(Ωt + φ), sin(Ωt + φ)] (N) at the
unbalance node (the AMB current forces are zero after the power loss, and K holds no AMB negative
stiffness then), Pₙ the rows of P of the TDB x, y DoFs and F the TDB contact forces (N).

HHT-α (Hilber, Hughes & Taylor 1977), fixed step h = T_c / substeps
----------------------------------------------------------------------

α = −0.05, β = (1 − α)²/4, γ = (1 − 2α)/2, c = 1 + α. With the memory term m = D v + K q − f,

    M a₁ + c m₁ − α m₀ = 0,
    q₁ = q̃ + β h² a₁,  v₁ = ṽ + γ h a₁,  q̃ = q₀ + h v₀ + (½ − β) h² a₀,  ṽ = v₀ + (1 − γ) h a₀.

The external forces f₁ are taken at the end of the step, t₁ = t_period_start + k h. Eliminating a₁
and v₁ gives the linear system

    S q₁ = r + c Pₙᵀ F,   S = M/(βh²) + c γ/(βh) D + c K,
    r = M q̃/(βh²) + c D (γ/(βh) q̃ − ṽ) + c (g + Pᵀ f_loc(t₁)) + α m₀,

with S factorised once (LU). Static condensation onto the 2 n_tdb contact DoFs: with
q_lin = S⁻¹ r, Z = S⁻¹ Pₙᵀ and W = Pₙ Z, q₁ = q_lin + c Z F, and the contact DoFs
u = Pₙ q₁ solve

    G(u) = u − Pₙ q_lin − c W F(u, w(u)) = 0,   w(u) = Pₙ ṽ + γ/(βh) (u − Pₙ q̃),

by Newton, δ = −J⁻¹ G with J = I − c W (∂F/∂u + γ/(βh) ∂F/∂w), until max |δ| < 1e-13 m (at most
40 iterations; the Jacobian here by central differences on the 2 × 2 blocks of each TDB). Out of
contact F(Pₙ q_lin) = 0 solves G exactly. The initial acceleration is consistent:
a₀ = M⁻¹ (g + Pᵀ f_loc(t₀) + Pₙᵀ F(q₀, v₀) − D v₀ − K q₀).

TDB contact law (per TDB; rotor centre x, y in m relative to the bearing centre, velocity in m/s)
--------------------------------------------------------------------------------------------------

    r = |(x, y)|, n = (x, y)/r, t = (−n_y, n_x),
    r_e = r − c_l (penetration, m),  ṙ_e = n·(ẋ, ẏ) (m/s),
    v_r = (x ẏ − y ẋ)/r + Ω R (sliding velocity, m/s),
    s = arctan(π γ_k r_e)/π + ½ (switch; γ_k in 1/m),
    F_s = max(0, s (k_t r_e + c_t ṙ_e))                         (support, N),
    F_c = max(0, s r_e^p (k_c + b sign(ṙ_e)|ṙ_e|^q)), b = 1.5 λ k_c   (Hertz + Hunt–Crossley, N),
    μ(v) = [μ_d + (μ_s − μ_d) exp(−(v/v_s)²)] tanh(v/v_t), v_t = v_g/4, v_s = 4 v_g,
    f = −(F_s + F_c) n − μ(v_r) F_c t   for r_e > 0, else 0   (force on the rotor, N).

This is the paper's §2.3 (Eqs. 9–16) as the core reads it: the Hunt–Crossley damping scaled by
r_e^p, each of F_s and F_c clamped at ≥ 0 (no adhesion), and the bounded regularised Stribeck law
of Andersson, Söderberg & Björklund (2007) in place of the printed Eq. 15 (see tdb.rs).
Parameters (``Rotor.tdbs``): clearance c_l (m), radius R (m), support_stiffness k_t (N/m),
support_damping c_t (N s/m), contact_stiffness k_c (N/m^p), contact_exponent p,
damping_exponent q, contact_parameter λ (s/m), switch_sharpness γ_k (1/m), friction_dynamic μ_d,
friction_static μ_s, friction_velocity v_g (m/s).

Statistics per integration step (forces recomputed from the state (Pₙ q, Pₙ v) after the step):
peak |f|, peak |f_x|, |f_y|, and impacts = rising crossings of 10 kN, re-armed below 5 kN.

Agreement with the core (``tests/test_crosscheck.py``): the force law to ≈ 2 ulp, the TDB
trajectories of the paper drop to 2e-11 m over 60 ms (50 Hz), round-off of the linear algebra
amplified by the dynamics. Cost: ~0.3–0.5 ms per step, ~50–80x the Rust core.

Usage::

    from rotor_gym import Rotor
    from rotor_gym.crosscheck import drop_scenario
    out = drop_scenario(Rotor.preset("paper"), 50.0, 0.0, 0.0, duration=0.03)
    out["tdb_y_m"], out["peak_force_n"], out["wall_time_s"]
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import block_diag, eig, lu_factor, lu_solve

__all__ = ["CrosscheckError", "TdbParams", "ReducedModel", "tdb_force", "friction_coefficient", "from_simulation",
           "simulate", "drop_scenario", "compare_timing"]


class CrosscheckError(RuntimeError):
    """The NumPy integration failed (contact Newton did not converge, or runaway penetration)."""


# --------------------------------------------------------------------------------------------
# Contact law
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class TdbParams:
    """Parameters of the TDBs, one array entry per TDB (SI units, see the module docstring)."""

    names: tuple[str, ...]
    clearance: np.ndarray
    radius: np.ndarray
    support_stiffness: np.ndarray
    support_damping: np.ndarray
    contact_stiffness: np.ndarray
    contact_exponent: np.ndarray
    damping_exponent: np.ndarray
    contact_parameter: np.ndarray
    switch_sharpness: np.ndarray
    friction_dynamic: np.ndarray
    friction_static: np.ndarray
    friction_velocity: np.ndarray

    @classmethod
    def from_dicts(cls, tdbs: list[dict[str, Any]]) -> "TdbParams":
        """From ``Rotor.tdbs`` (or ``model_json()['tdbs']``), in the core's TDB order."""
        fields = [f for f in cls.__dataclass_fields__ if f != "names"]
        return cls(names=tuple(t["name"] for t in tdbs),
                   **{f: np.array([float(t[f]) for t in tdbs]) for f in fields})

    def __len__(self) -> int:
        return len(self.names)


def friction_coefficient(p: TdbParams, v: np.ndarray) -> np.ndarray:
    """Regularised Stribeck friction coefficient μ(v) (odd, |μ| < max(μ_s, μ_d)); v in m/s."""
    v = np.asarray(v, dtype=float)
    v_g = np.abs(p.friction_velocity)
    with np.errstate(divide="ignore", invalid="ignore"):
        v_t = v_g / 4.0
        v_s = 4.0 * v_g
        stribeck = p.friction_dynamic + (p.friction_static - p.friction_dynamic) * np.exp(-(v / v_s) ** 2)
        mu = stribeck * np.tanh(v / v_t)  # v_g = 0: tanh(±inf) = ±1, Coulomb friction
    return np.where(v == 0.0, 0.0, mu)


def tdb_force(p: TdbParams, x: Any, y: Any, vx: Any, vy: Any, spin: float) -> dict[str, np.ndarray]:
    """Force of every TDB on the rotor at once: x, y (m), vx, vy (m/s), arrays of one entry per
    TDB (the rotor centre at the TDB node relative to the bearing centre); spin in rad/s.

    Returns arrays ``fx``, ``fy`` (N, on the rotor), ``normal`` (F_s + F_c), ``contact_normal``
    (F_c), ``friction`` (N, signed along t), ``penetration`` r_e (m), ``sliding_velocity`` v_r (m/s).
    """
    x, y, vx, vy = (np.asarray(a, dtype=float) for a in (x, y, vx, vy))
    r = np.hypot(x, y)
    centred = r == 0.0  # normal undefined: no force, v_r = Ω R
    r_safe = np.where(centred, 1.0, r)
    nx = np.where(centred, 0.0, x / r_safe)
    ny = np.where(centred, 0.0, y / r_safe)
    r_e = r - p.clearance
    r_dot = nx * vx + ny * vy
    v_r = nx * vy - ny * vx + spin * p.radius
    touching = r_e > 0.0  # False for NaN too
    r_e_in = np.where(touching, r_e, 0.0)
    s = np.arctan(np.pi * p.switch_sharpness * r_e_in) / np.pi + 0.5
    support = np.maximum(s * (p.support_stiffness * r_e_in + p.support_damping * r_dot), 0.0)
    rate_q = np.copysign(np.abs(r_dot) ** p.damping_exponent, r_dot)
    b = 1.5 * p.contact_parameter * p.contact_stiffness
    contact = np.maximum(s * r_e_in ** p.contact_exponent * (p.contact_stiffness + b * rate_q), 0.0)
    support = np.where(touching, support, 0.0)
    contact = np.where(touching, contact, 0.0)
    friction = -friction_coefficient(p, v_r) * contact
    normal = support + contact
    return {
        "fx": -normal * nx - friction * ny,
        "fy": -normal * ny + friction * nx,
        "normal": normal,
        "contact_normal": contact,
        "friction": friction,
        "penetration": r_e,
        "sliding_velocity": v_r,
    }


# --------------------------------------------------------------------------------------------
# Model
# --------------------------------------------------------------------------------------------

@dataclass
class ReducedModel:
    """The reduced model after the power loss, as NumPy arrays (generalised coordinates q)."""

    M: np.ndarray
    K: np.ndarray  # stiffness of the current fault mode (no AMB negative stiffness after power loss)
    D: np.ndarray  # C + Ω G
    gravity: np.ndarray  # generalised gravity load g
    P: np.ndarray  # local DoFs × generalised: u_local = P q
    tdb_rows: np.ndarray  # rows of P of [TDB₀ x, TDB₀ y, TDB₁ x, ...]
    unbalance_row: int | None  # row of P of the unbalance x DoF (y is the next one)
    unbalance_magnitude: float  # m e (kg m)
    unbalance_phase: float  # φ (rad)
    spin: float  # Ω (rad/s)
    tdb: TdbParams
    q0: np.ndarray
    v0: np.ndarray
    t0: float
    control_period: float  # s (model_data)
    substeps: int
    alpha: float = -0.05
    newton_tolerance: float = 1e-13  # m
    max_newton_iterations: int = 40
    impact_threshold: float = 10e3  # N
    divergence_penetration: float = 50.0  # × clearance
    #: "hht" or "modal" (the integrator the Rust simulation was built with).
    integrator: str = "hht"
    #: Shift stiffness s at the contact DoFs of the modal integrator (N/m): the Rust
    #: modal_step.rs rule, total mass × (2π · 20 Hz)² / n_tdb while the AMBs are unpowered.
    shift: float = 0.0

    def local_forces(self, t: float) -> np.ndarray:
        """State-independent local forces at time t (N): the unbalance m e Ω² [cos, sin](Ωt + φ)."""
        f = np.zeros(self.P.shape[0])
        if self.unbalance_row is not None and self.unbalance_magnitude != 0.0:
            amplitude = self.unbalance_magnitude * self.spin ** 2
            angle = self.spin * t + self.unbalance_phase
            f[self.unbalance_row] += amplitude * np.cos(angle)
            f[self.unbalance_row + 1] += amplitude * np.sin(angle)
        return f

    def contact_forces(self, u: np.ndarray, w: np.ndarray) -> dict[str, np.ndarray]:
        """TDB forces at contact-DoF displacements u and velocities w ([x₀, y₀, x₁, ...])."""
        return tdb_force(self.tdb, u[0::2], u[1::2], w[0::2], w[1::2], self.spin)

    def contact_vector(self, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        """F(u, w) interleaved as [fx₀, fy₀, fx₁, ...] (N)."""
        f = self.contact_forces(u, w)
        out = np.empty_like(u)
        out[0::2], out[1::2] = f["fx"], f["fy"]
        return out


def from_simulation(sim: Any) -> ReducedModel:
    """The model and current state of a :class:`rotor_gym.Simulation` (reduced model, linear
    AMBs), typically after ``levitate_static()`` and ``fault = 'power_loss'``."""
    d = sim.model_data()
    tdb = TdbParams.from_dicts(sim.rotor.tdbs)
    rows = np.asarray(d["nonlinear_rows"], dtype=int)
    expected = d["tdb"] + np.arange(2 * len(tdb))
    if d["substeps"] == 0:
        raise ValueError("crosscheck: only the reduced model (fixed substeps) is re-implemented")
    if not np.array_equal(rows, expected):
        raise ValueError("crosscheck: only TDB contact forces are nonlinear here (amb_model='linear')")
    integrator = str(d.get("integrator", "hht"))
    shift = sim.rotor.total_mass * (2 * np.pi * 20.0) ** 2 / len(tdb) if integrator == "modal" else 0.0
    return ReducedModel(
        integrator=integrator, shift=shift,
        M=np.asarray(d["M"]), K=np.asarray(d["K"]), D=np.asarray(d["D"]), gravity=np.asarray(d["gravity"]),
        P=np.asarray(d["P"]), tdb_rows=rows, unbalance_row=d["unbalance"],
        unbalance_magnitude=float(d["unbalance_magnitude"]), unbalance_phase=float(d["unbalance_phase"]),
        spin=float(d["spin"]), tdb=tdb, q0=np.array(d["q"], dtype=float), v0=np.array(d["v"], dtype=float),
        t0=float(d["time"]), alpha=float(d["hht_alpha"]), control_period=float(d["control_period"]),
        substeps=int(d["substeps"]))


# --------------------------------------------------------------------------------------------
# HHT-α integrator
# --------------------------------------------------------------------------------------------

class _Hht:
    """HHT-α with fixed step h and Newton on the contact DoFs (see the module docstring)."""

    def __init__(self, model: ReducedModel, h: float):
        self.model, self.h = model, h
        a = model.alpha
        self.alpha, self.beta, self.gamma, self.c = a, (1 - a) ** 2 / 4, (1 - 2 * a) / 2, 1 + a
        self.kw = self.gamma / (self.beta * h)  # ∂w/∂u
        self.Pn = model.P[model.tdb_rows]
        S = model.M / (self.beta * h * h) + self.c * self.kw * model.D + self.c * model.K
        self.S_lu = lu_factor(S)
        self.Z = lu_solve(self.S_lu, self.Pn.T)
        self.W = self.Pn @ self.Z
        self.newton_iterations = 0

    def initial(self, q: np.ndarray, v: np.ndarray, t: float) -> tuple[np.ndarray, ...]:
        """(q, v, a, memory) with the consistent a₀ = M⁻¹ (f − D v − K q)."""
        m = self.model
        F = m.contact_vector(self.Pn @ q, self.Pn @ v)
        f = m.gravity + m.P.T @ m.local_forces(t) + self.Pn.T @ F
        memory = m.D @ v + m.K @ q - f
        return q, v, np.linalg.solve(m.M, -memory), memory

    def _jacobian(self, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        """dF/du along the Newton path (∂F/∂u + kw ∂F/∂w) by central differences. F of one TDB
        depends on its own x, y only, so perturbing all x (then all y) at once gives every 2 × 2
        block in four evaluations."""
        n = len(u)
        jac = np.zeros((n, n))
        for parity in (0, 1):
            du = np.zeros(n)
            du[parity::2] = 1e-10 * (1.0 + 1e3 * np.abs(u[parity::2]))
            f_plus = self.model.contact_vector(u + du, w + self.kw * du)
            f_minus = self.model.contact_vector(u - du, w - self.kw * du)
            slope = (f_plus - f_minus) / (2.0 * du[parity::2].repeat(2))
            for k in range(0, n, 2):  # column j = k + parity, rows k, k + 1 of TDB k/2
                jac[k:k + 2, k + parity] = slope[k:k + 2]
        return jac

    def _solve_contact(self, u_lin: np.ndarray, u_pred: np.ndarray, w_pred: np.ndarray, t_end: float) -> np.ndarray:
        """Newton on G(u) = u − u_lin − c W F(u, w(u)) = 0; returns F at the solution."""
        m, c, W = self.model, self.c, self.W
        velocity = lambda u: w_pred + self.kw * (u - u_pred)  # noqa: E731
        u = u_lin.copy()
        F = m.contact_vector(u, velocity(u))
        if not F.any():
            return F  # no contact at the linear prediction: exact solution
        eye = np.eye(len(u))
        for iteration in range(1, m.max_newton_iterations + 1):
            G = u - u_lin - c * W @ F
            J = eye - c * W @ self._jacobian(u, velocity(u))
            delta = np.linalg.solve(J, -G)
            u = u + delta
            F = m.contact_vector(u, velocity(u))
            self.newton_iterations += 1
            if not (np.all(np.isfinite(u)) and np.all(np.isfinite(F))):
                break
            if np.abs(delta).max() < m.newton_tolerance:
                return F
        raise CrosscheckError(f"contact Newton iteration did not converge in {iteration} iterations "
                              f"at t = {t_end:.9f} s (h = {self.h:e} s); the Rust core would bisect the step here")

    def step(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, memory: np.ndarray,
             t_end: float) -> tuple[np.ndarray, ...]:
        """One step to t_end: (q, v, a, memory) at the end of the step."""
        m, h, alpha, beta, gamma, c = self.model, self.h, self.alpha, self.beta, self.gamma, self.c
        q_pred = q + h * v + (0.5 - beta) * h * h * a
        v_pred = v + (1.0 - gamma) * h * a
        f_ext = m.gravity + m.P.T @ m.local_forces(t_end)
        rhs = m.M @ q_pred / (beta * h * h) + c * m.D @ (self.kw * q_pred - v_pred) + c * f_ext + alpha * memory
        q_lin = lu_solve(self.S_lu, rhs)
        F = self._solve_contact(self.Pn @ q_lin, self.Pn @ q_pred, self.Pn @ v_pred, t_end)
        q1 = q_lin + c * self.Z @ F
        a1 = (q1 - q_pred) / (beta * h * h)
        v1 = v_pred + gamma * h * a1
        memory1 = m.D @ v1 + m.K @ q1 - (f_ext + self.Pn.T @ F)
        if not (np.all(np.isfinite(q1)) and np.all(np.isfinite(v1))):
            raise CrosscheckError(f"non-finite state at t = {t_end:.9f} s")
        return q1, v1, a1, memory1


# --------------------------------------------------------------------------------------------
# Modal (exponential) integrator
# --------------------------------------------------------------------------------------------

def _phi12(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """φ₁(z) = (eᶻ − 1)/z, φ₂(z) = (eᶻ − 1 − z)/z², by their series where |z| < 0.5."""
    z = np.asarray(z, dtype=complex)
    small = np.abs(z) < 0.5
    zs = np.where(small, z, 0.0)
    p1, p2, term = np.zeros_like(z), np.zeros_like(z), np.ones_like(z)
    for j in range(20):
        p1, p2 = p1 + term, p2 + term / (j + 2)
        term = term * zs / (j + 2)
    zb = np.where(small, 1.0, z)
    e = np.exp(zb)
    return np.where(small, p1, (e - 1) / zb), np.where(small, p2, (e - 1 - zb) / zb ** 2)


class _Modal:
    """The modal contact integrator of ``rust/rotor-core/src/sim/modal_step.rs``, written
    independently: the state matrix diagonalised in complex arithmetic (SciPy's ``eig``) where
    Rust uses real 2 × 2 blocks, the unbalance's steady response solved in physical coordinates,
    and a full Newton iteration with central differences at every iterate where Rust keeps a
    chord matrix. Same equations:

        x = [q; q̇],  ẋ = A x + b_g + B_u f_u(t) + B_c F̃(y),  K̃ = K + s Pₙᵀ Pₙ,  F̃ = F + s u,
        ξ = V⁻¹ (x − x_u(t)),  x_u = Re(Y e^{iθ(t)}),  (iΩ − A) Y = B_u [1; −i] m e Ω²,
        ξ₁ = e^{Λh} ξ₀ + h φ₁(Λh) V⁻¹ b_g + h [φ₁ − φ₂](Λh) V⁻¹ B_c F̃₀ + h φ₂(Λh) V⁻¹ B_c F̃₁,

    F̃₁ implicit through y₁ = [Pₙ q₁; Pₙ q̇₁]."""

    def __init__(self, model: ReducedModel, h: float):
        m, self.model, self.h = model, model, h
        n = m.M.shape[0]
        self.n = n
        self.Pn = Pn = m.P[m.tdb_rows]
        nc = Pn.shape[0]
        m_inv = np.linalg.inv(m.M)
        k_shift = m.K + m.shift * Pn.T @ Pn
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-m_inv @ k_shift, -m_inv @ m.D]])
        lam, V = eig(A)
        # Invert the basis of the scaled state [q; q̇/ω_s] (cond ≈ 1e3 instead of 2e6).
        omega_s = np.sqrt(np.abs(lam).max() * np.abs(lam[lam != 0]).min())
        scale = np.concatenate([np.ones(n), np.full(n, 1.0 / omega_s)])
        v_hat = scale[:, None] * V
        v_hat /= np.linalg.norm(v_hat, axis=0)
        self.V = v_hat / scale[:, None]
        v_inv = np.linalg.inv(v_hat) * scale[None, :]
        self.E = np.exp(lam * h)
        p1, p2 = _phi12(lam * h)
        beta = v_inv @ np.vstack([np.zeros((n, nc)), m_inv @ Pn.T])
        self.G_start = (h * (p1 - p2))[:, None] * beta
        self.G_end = (h * p2)[:, None] * beta
        self.g_const = h * p1 * (v_inv @ np.concatenate([np.zeros(n), m_inv @ m.gravity]))
        self.C = block_diag(Pn, Pn)
        self.H = self.C @ self.V
        self.W = np.real(self.H @ self.G_end)
        self.v_inv = v_inv
        self.Y = np.zeros(2 * n, complex)
        if m.unbalance_row is not None and m.unbalance_magnitude != 0.0:
            rows = m.P[m.unbalance_row:m.unbalance_row + 2]
            b_u = np.vstack([np.zeros((n, 2)), m_inv @ rows.T]) @ np.array([1.0, -1.0j])
            self.Y = np.linalg.solve(1j * m.spin * np.eye(2 * n) - A, b_u) * m.unbalance_magnitude * m.spin ** 2
        self.newton_iterations = 0

    def _phasor(self, t: float) -> complex:
        return np.exp(1j * (self.model.spin * t + self.model.unbalance_phase))

    def _law(self, y: np.ndarray) -> np.ndarray:
        nc = len(y) // 2
        return self.model.contact_vector(y[:nc], y[nc:]) + self.model.shift * y[:nc]

    def _jacobian(self, y: np.ndarray) -> np.ndarray:
        """∂F̃/∂y (n_c × 2 n_c) by central differences, x and y DoFs of u, then of w, at once."""
        nc = len(y) // 2
        jac = np.zeros((nc, 2 * nc))
        for kind in (0, 1):
            for parity in (0, 1):
                d = np.zeros(2 * nc)
                idx = kind * nc + np.arange(parity, nc, 2)
                d[idx] = (1e-10 * (1.0 + 1e3 * np.abs(y[idx]))) if kind == 0 else 1e-8 * (1.0 + np.abs(y[idx]))
                slope = (self._law(y + d) - self._law(y - d))
                for k in range(parity, nc, 2):
                    block = k - k % 2
                    jac[block:block + 2, kind * nc + k] = slope[block:block + 2] / (2 * d[kind * nc + k])
        return jac

    def initial(self, q: np.ndarray, v: np.ndarray, t: float) -> tuple[Any, ...]:
        x = np.concatenate([q, v])
        xi = self.v_inv @ (x - np.real(self.Y * self._phasor(t)))
        f = self._law(self.C @ x)
        return q, v, xi, f, bool(np.any(self.model.contact_vector(self.Pn @ q, self.Pn @ v)))

    def step(self, state: tuple[Any, ...], t_end: float) -> tuple[Any, ...]:
        m, n = self.model, self.n
        _, _, xi, f0, touching = state
        nc = len(f0)
        xi_pred = self.E * xi + self.g_const + self.G_start @ f0
        y_pred = np.real(self.H @ xi_pred) + np.real(self.C @ self.Y * self._phasor(t_end))
        if touching:
            f = f0.copy()
        else:
            f = np.linalg.solve(np.eye(nc) - m.shift * self.W[:nc], m.shift * y_pred[:nc])
        y = y_pred + self.W @ f
        contact = m.contact_vector(y[:nc], y[nc:])
        if touching or contact.any():
            for iteration in range(1, m.max_newton_iterations + 1):
                r = f - contact - m.shift * y[:nc]
                delta = np.linalg.solve(np.eye(nc) - self._jacobian(y) @ self.W, -r)
                f = f + delta
                y = y_pred + self.W @ f
                contact = m.contact_vector(y[:nc], y[nc:])
                self.newton_iterations += 1
                if np.abs(self.W[:nc] @ delta).max() < m.newton_tolerance:
                    break
            else:
                raise CrosscheckError(f"modal contact iteration did not converge at t = {t_end:.9f} s")
            f = contact + m.shift * y[:nc]
        xi = xi_pred + self.G_end @ f
        x = np.real(self.V @ xi) + np.real(self.Y * self._phasor(t_end))
        if not np.all(np.isfinite(x)):
            raise CrosscheckError(f"non-finite state at t = {t_end:.9f} s")
        return x[:n], x[n:], xi, f, bool(contact.any())


class _HhtStepper:
    """_Hht with the state-tuple interface of _Modal."""

    def __init__(self, model: ReducedModel, h: float):
        self.hht = _Hht(model, h)
        self.Pn = self.hht.Pn

    @property
    def newton_iterations(self) -> int:
        return self.hht.newton_iterations

    def initial(self, q: np.ndarray, v: np.ndarray, t: float) -> tuple[Any, ...]:
        return self.hht.initial(q, v, t)

    def step(self, state: tuple[Any, ...], t_end: float) -> tuple[Any, ...]:
        return self.hht.step(*state, t_end)


# --------------------------------------------------------------------------------------------
# Simulation with recording and statistics
# --------------------------------------------------------------------------------------------

def simulate(model: ReducedModel, periods: int) -> dict[str, Any]:
    """Integrates ``periods`` control periods from the model's initial state.

    Returns the Rust recording keys ``time_s`` (N,), ``tdb_x_m``, ``tdb_y_m``, ``tdb_fx_n``,
    ``tdb_fy_n``, ``tdb_penetration_m`` (N, n_tdb), N = periods + 1 (the initial state, then one
    sample per period), plus the per-step statistics ``peak_force_n``, ``peak_fx_n``,
    ``peak_fy_n``, ``impacts`` (n_tdb,), and ``steps``, ``newton_iterations``, ``wall_time_s``.
    """
    started = _time.perf_counter()
    n_sub = model.substeps
    h = model.control_period / n_sub
    stepper = _Modal(model, h) if model.integrator == "modal" else _HhtStepper(model, h)
    Pn = stepper.Pn
    n_tdb = len(model.tdb)
    t = model.t0
    state = stepper.initial(model.q0.copy(), model.v0.copy(), t)
    q, v = state[0], state[1]

    rec: dict[str, list[Any]] = {k: [] for k in ("time_s", "tdb_x_m", "tdb_y_m", "tdb_fx_n", "tdb_fy_n",
                                                   "tdb_penetration_m")}

    def forces_now() -> dict[str, np.ndarray]:
        return model.contact_forces(Pn @ q, Pn @ v)

    def sample(f: dict[str, np.ndarray]) -> None:
        u = Pn @ q
        rec["time_s"].append(t)
        rec["tdb_x_m"].append(u[0::2])
        rec["tdb_y_m"].append(u[1::2])
        rec["tdb_fx_n"].append(f["fx"])
        rec["tdb_fy_n"].append(f["fy"])
        rec["tdb_penetration_m"].append(f["penetration"])

    peak, peak_fx, peak_fy = np.zeros(n_tdb), np.zeros(n_tdb), np.zeros(n_tdb)
    impacts = np.zeros(n_tdb, dtype=int)
    armed = np.ones(n_tdb, dtype=bool)
    limit = model.divergence_penetration * model.tdb.clearance
    sample(forces_now())
    for _ in range(periods):
        t_start = t
        for k in range(1, n_sub + 1):
            t_end = t_start + k * h
            state = stepper.step(state, t_end)
            q, v = state[0], state[1]
            t = t_end
            f = forces_now()
            magnitude = np.hypot(f["fx"], f["fy"])
            peak = np.maximum(peak, magnitude)
            peak_fx = np.maximum(peak_fx, np.abs(f["fx"]))
            peak_fy = np.maximum(peak_fy, np.abs(f["fy"]))
            hit = armed & (magnitude > model.impact_threshold)
            impacts += hit
            armed = np.where(hit, False, armed | (magnitude < 0.5 * model.impact_threshold))
            if not np.all(f["penetration"] < limit):
                raise CrosscheckError(f"runaway penetration {f['penetration'].max():e} m at t = {t:.9f} s")
        sample(f)
    out: dict[str, Any] = {k: np.array(val) for k, val in rec.items()}
    out.update(peak_force_n=peak, peak_fx_n=peak_fx, peak_fy_n=peak_fy, impacts=impacts, tdb_names=model.tdb.names,
               steps=periods * n_sub, newton_iterations=stepper.newton_iterations,
               wall_time_s=_time.perf_counter() - started)
    return out


# --------------------------------------------------------------------------------------------
# Scenario and timing
# --------------------------------------------------------------------------------------------

def _drop_simulation(rotor: Any, speed_hz: float, unbalance_gmm: float, phase_deg: float,
                     substeps: int | None, modes: int | None, integrator: str = "hht") -> Any:
    """The Rust simulation of the drop at t = 0: levitated on static currents, power cut."""
    from rotor_gym.simulation import Simulation

    sim = Simulation(rotor, float(speed_hz), "reduced", modes=modes, substeps=substeps,
                     unbalance_gmm=float(unbalance_gmm), phase_deg=float(phase_deg), integrator=integrator)
    sim.levitate_static()
    sim.fault = "power_loss"
    return sim


def drop_scenario(rotor: Any, speed_hz: float, unbalance_gmm: float, phase_deg: float, duration: float,
                  substeps: int | None = None, modes: int | None = None, integrator: str = "hht") -> dict[str, Any]:
    """The drop of :func:`rotor_gym.drop` (reduced model, ``integrator`` "hht" or "modal")
    integrated by :func:`simulate` with the same method.

    The Rust core only supplies the linear model and the levitated initial state (``setup_time_s``);
    ``wall_time_s`` is the NumPy integration alone. Same keys as :func:`simulate`.
    """
    started = _time.perf_counter()
    sim = _drop_simulation(rotor, speed_hz, unbalance_gmm, phase_deg, substeps, modes, integrator)
    model = from_simulation(sim)
    setup = _time.perf_counter() - started
    periods = max(1, round(duration / model.control_period))
    out = simulate(model, periods)
    out["setup_time_s"] = setup
    return out


def compare_timing(rotor: Any, speed_hz: float = 50.0, unbalance_gmm: float = 0.0, phase_deg: float = 0.0,
                   duration: float = 0.03, substeps: int | None = None, modes: int | None = None) -> dict[str, Any]:
    """Rust and NumPy on the same drop in the same process: wall times of the integration alone
    (Rust: ``Simulation.run`` on a fresh levitated sim; NumPy: :func:`simulate`), the ratio, and
    the largest TDB displacement difference between the two recordings (m)."""
    numpy_out = drop_scenario(rotor, speed_hz, unbalance_gmm, phase_deg, duration, substeps, modes)
    sim = _drop_simulation(rotor, speed_hz, unbalance_gmm, phase_deg, substeps, modes)
    periods = len(numpy_out["time_s"]) - 1
    t0 = _time.perf_counter()
    rust = sim.run(periods)
    rust_time = _time.perf_counter() - t0
    diff = max(np.abs(numpy_out[k] - rust[k]).max() for k in ("tdb_x_m", "tdb_y_m"))
    steps = numpy_out["steps"]
    return {"periods": periods, "steps": steps, "numpy_s": numpy_out["wall_time_s"], "rust_s": rust_time,
            "ratio": numpy_out["wall_time_s"] / rust_time, "numpy_us_per_step": 1e6 * numpy_out["wall_time_s"] / steps,
            "rust_us_per_step": 1e6 * rust_time / steps, "max_tdb_displacement_difference_m": float(diff)}
