"""LQR + integral + Kalman baseline: gains against an independent Riccati solution, closed-loop
stability on the simulation's own (larger) model at the paper's speeds, levitation from rest."""

from __future__ import annotations

import numpy as np
import pytest

import rotor_gym as rg
from rotor_gym.lqr import design_lqr

G = 9.80665



@pytest.fixture(scope="module")
def design(paper):
    return design_lqr(paper, speed_hz=0.0)


def riccati_by_iteration(a, b, q, r, iterations=200000, tol=1e-13):
    """Value iteration of the discrete Riccati difference equation — an algorithm independent of
    scipy's Schur-based solve_discrete_are."""
    p = q.copy()
    for _ in range(iterations):
        k = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
        p_next = q + a.T @ p @ (a - b @ k)
        p_next = 0.5 * (p_next + p_next.T)
        if np.max(np.abs(p_next - p)) <= tol * np.max(np.abs(p_next)):
            return p_next
        p = p_next
    raise AssertionError("Riccati iteration did not converge")


def test_gains_equal_an_independent_riccati_solution(design):
    a, b, c, t = design.a_d, design.b_d, design.c_d, design.sample_time
    n, p = a.shape[0], c.shape[0]
    w = design.weights
    a_aug = np.block([[a, np.zeros((n, p))], [t * c, np.eye(p)]])
    b_aug = np.vstack([b, np.zeros((p, b.shape[1]))])
    q = np.zeros((n + p, n + p))
    q[:n, :n] = c.T @ c / w.displacement_m**2
    q[n:, n:] = np.eye(p) / w.integral_m_s**2
    q += 1e-9 * np.trace(q) / (n + p) * np.eye(n + p)
    r = np.eye(b.shape[1]) / w.current_a**2
    p_it = riccati_by_iteration(a_aug, b_aug, q, r)
    k_it = np.linalg.solve(r + b_aug.T @ p_it @ b_aug, b_aug.T @ p_it @ a_aug)
    np.testing.assert_allclose(design.gain, k_it, rtol=1e-6, atol=1e-6 * np.abs(k_it).max())

    wq = w.current_noise_a**2 * (b @ b.T) + 1e-12 * np.trace(b @ b.T) / n * np.eye(n)
    v = w.sensor_noise_m**2 * np.eye(p)
    p_kf = riccati_by_iteration(a.T, c.T, wq, v)
    m_it = p_kf @ c.T @ np.linalg.inv(c @ p_kf @ c.T + v)
    np.testing.assert_allclose(design.observer_gain, m_it, rtol=1e-6, atol=1e-6 * np.abs(m_it).max())


@pytest.mark.parametrize("speed_hz", [0.0, 50.0, 100.0, 150.0])
def test_closed_loop_stable_on_the_simulation_model(paper, speed_hz):
    design = design_lqr(paper, speed_hz=speed_hz)
    plant = rg.Simulation(paper, speed_hz=speed_hz).linear_model()   # default reduced model (32 modes)
    poles = design.closed_loop_poles(plant)
    assert np.abs(poles).max() < 1.0, f"max |z| = {np.abs(poles).max()}"
    # The open loop is unstable (AMB negative stiffness): the check is not vacuous.
    from rotor_gym.lqr import discretise, state_space
    a_open, _, _ = discretise(*state_space(plant), design.sample_time)
    assert np.abs(np.linalg.eigvals(a_open)).max() > 1.0


def test_levitation_from_rest_settles_within_100_ms(paper, design):
    sim = rg.Simulation(paper, speed_hz=0.0, unbalance_gmm=0.0)
    sim.rest_on_tdbs()  # leaves the AMBs unpowered
    sim.fault = "none"
    design.install(sim)
    rec = sim.run(5000)  # 0.5 s
    y = rec["sensors_m"]
    assert y[0].min() < -1.5e-4, "starts resting on the TDBs"
    final = y[-1]
    band = 0.05 * 2e-4  # 5 % of the clearance
    outside = np.nonzero(np.abs(y - final).max(axis=1) > band)[0]
    settling = rec["time_s"][outside[-1] + 1]
    assert settling < 0.1, settling
    assert np.abs(final).max() < 2e-6, "levitated at the centre"
    # The currents carry the weight: sum k_i i_y + k_s y_act = m g. At 0.5 s the least-damped
    # closed-loop mode (first bending, 130.7 Hz, zeta 0.93 %: 1/e in 0.13 s) still vibrates and
    # its inertia is in the balance: measured 5.1e-4 relative at 0.5 s.
    ki = np.array([a["current_stiffness"] for a in paper.ambs])
    ks = np.array([a["displacement_stiffness"] for a in paper.ambs])

    def lift(currents):
        q, _ = sim.state()
        y_act = np.array([q[4 * a["node"] + 1] for a in paper.ambs])
        return (ki * currents[1::2] + ks * y_act).sum()

    weight = paper.total_mass * G
    assert lift(rec["currents_a"][-1]) == pytest.approx(weight, rel=2e-3)
    assert all(f["normal"] == 0.0 for f in sim.tdb_forces()), "off the TDBs"
    # At rest (4 s: the 130.7 Hz mode decayed by e^-27) the balance holds to round-off:
    # measured 1.1e-13 relative.
    rec = sim.run(35000)
    assert lift(rec["currents_a"][-1]) == pytest.approx(weight, rel=1e-12)


def test_policy_predict_reproduces_the_controller_inside_the_simulation(paper, design):
    """The same LQR run through predict() step by step (numpy) and inside Rust (nalgebra)."""
    from rotor_gym.lqr import LqrPolicy

    i_max = np.array([a["max_current"] for a in paper.ambs for _ in "xy"])
    policy = LqrPolicy(design, i_max)
    inside = rg.Simulation(paper, speed_hz=0.0, unbalance_gmm=0.0)
    outside = rg.Simulation(paper, speed_hz=0.0, unbalance_gmm=0.0)
    for sim in (inside, outside):
        sim.rest_on_tdbs()
        sim.fault = "none"
    design.install(inside)
    rec = inside.run(600)  # 60 ms of the lift-off, saturating currents included
    state = None
    currents = []
    for _ in range(600):
        action, state = policy.predict(outside.sensors(), state)
        assert np.all(np.abs(action) <= 1.0)
        outside.set_currents(action * i_max)
        currents.append(outside.currents.copy())
        outside.step()
    np.testing.assert_allclose(np.array(currents), rec["currents_a"][1:], rtol=0, atol=1e-6)
    np.testing.assert_allclose(outside.sensors(), inside.sensors(), rtol=0, atol=1e-9)
    # Batched and reset semantics.
    a2, s2 = policy.predict(np.zeros((2, 6)), None, episode_start=[True, True])
    assert a2.shape == (2, 6) and s2.shape == (2, policy.n_states)
    with pytest.raises(ValueError, match="obs"):
        policy.predict(np.full(6, np.nan))


class _PdController:
    """A stand-in design for ``sensitivity_peaks``: per axis the discrete PD controller
    u = -kp y - kd (y - y_prev) / T (state: y_prev), K(z) = -(kp + kd (1 - 1/z) / T)."""

    def __init__(self, kp: np.ndarray, kd: np.ndarray, sample_time: float):
        self.kp, self.kd, self.sample_time = kp, kd, sample_time

    def controller_matrices(self) -> dict[str, np.ndarray]:
        n, t = len(self.kp), self.sample_time
        return {"a": np.zeros((n, n)), "b_y": np.eye(n), "b_u": np.zeros((n, n)), "c": np.diag(self.kd / t),
                "d": np.diag(-(self.kp + self.kd / t)), "u0": np.zeros(n)}


def test_sensitivity_peaks_of_a_loop_with_a_known_sensitivity():
    """Two decoupled double integrators m q'' = b u under discrete PD control: with the ZOH
    plant P(z) = b T^2 / (2 m) (z + 1) / (z - 1)^2 (closed form, no matrix exponential) the
    sensitivity is S = 1 / (1 - K P) per axis, evaluated here with scalar complex arithmetic."""
    from rotor_gym.lqr import sensitivity_peaks

    t = 1e-4
    m, b = np.array([1.0, 2.0]), np.array([1.0, 3.0])
    wn, zeta = 2 * np.pi * np.array([200.0, 150.0]), np.array([0.3, 0.5])
    kp, kd = m * wn**2 / b, 2 * zeta * wn * m / b
    plant = {"M": np.diag(m), "D": np.zeros((2, 2)), "K": np.zeros((2, 2)), "B": np.diag(b), "C": np.eye(2)}
    design = _PdController(kp, kd, t)

    def s_abs(f: np.ndarray, j: int) -> np.ndarray:
        z = np.exp(2j * np.pi * f * t)
        p = b[j] * t**2 / (2 * m[j]) * (z + 1) / (z - 1) ** 2
        k = -(kp[j] + kd[j] / t * (1 - 1 / z))
        return np.abs(1 / (1 - k * p))

    peaks = sensitivity_peaks(design, plant)
    grid = np.geomspace(1.0, 0.999 * 0.5 / t, 400)          # the function's frequency grid
    dense = np.geomspace(1.0, 0.999 * 0.5 / t, 2_000_000)
    for j in range(2):
        # Same frequencies: measured 1.3e-15 relative.
        assert peaks[j] == pytest.approx(s_abs(grid, j).max(), rel=1e-14)
        # The 400-point grid against the true peak (2.03678 at 226 Hz, 1.28212 at 223 Hz):
        # measured -5.0e-6 and -1.9e-5 relative; the grid never overshoots.
        true_peak = s_abs(dense, j).max()
        assert true_peak * (1 - 1e-4) <= peaks[j] <= true_peak * (1 + 1e-14)
    assert peaks[0] == pytest.approx(2.03678, rel=1e-4) and peaks[1] == pytest.approx(1.28212, rel=1e-4)


def test_design_does_not_depend_on_the_blas_thread_count(paper):
    """The gains are bit for bit the same whatever number of BLAS threads the process allows
    (with 2 OpenBLAS threads they used to differ at round-off level, which moved chaotic drops
    between machines with other core counts)."""
    from threadpoolctl import threadpool_limits

    designs = []
    for threads in (1, 2, 4):
        with threadpool_limits(limits=threads):
            designs.append(design_lqr(paper, speed_hz=100.0))
    for other in designs[1:]:
        for name in ("gain", "observer_gain", "a_d", "b_d", "c_d", "static_currents"):
            assert np.array_equal(getattr(designs[0], name), getattr(other, name)), name
