"""Issue 15: the gain-scheduled LQR baseline (rotor_gym/baselines.py)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rotor_gym as rg
from rotor_gym.baselines import DEFAULT_GRID_HZ, ScheduledLqrPolicy
from rotor_gym.lqr import LqrPolicy


@pytest.fixture(scope="module")
def venv():
    return gym.make_vec("RotorDrop-v0", num_envs=3, action_mode="direct", power_loss_range_s=0.02)


@pytest.fixture(scope="module")
def scheduled(venv):
    return ScheduledLqrPolicy.for_env(venv)


def test_every_grid_design_is_stable_on_the_simulation_model_at_its_speed(venv, scheduled):
    rotor = venv.rotor
    for policy in scheduled.policies:
        design = policy.design
        plant = rg.Simulation(rotor, speed_hz=design.speed_hz, control_period=design.sample_time).linear_model()
        largest = np.abs(design.closed_loop_poles(plant)).max()
        assert largest < 1.0, (design.speed_hz, largest)


def test_each_episode_runs_the_design_nearest_its_speed(venv, scheduled):
    obs, _ = venv.reset(seed=[1, 2, 3], options={"speed_hz": 0.0})
    speeds = [50.0, 128.0, 149.0]
    for i, s in enumerate(speeds):
        mask = np.zeros(3, bool)
        mask[i] = True
        obs, _ = venv.reset(seed=[1, 2, 3], options={"reset_mask": mask, "speed_hz": s})
    idx = scheduled.select(obs)
    assert [DEFAULT_GRID_HZ[k] for k in idx] == [50.0, 130.0, 150.0]
    # The chosen design's action equals that design's own LqrPolicy on the same observations.
    action, state = scheduled.predict(obs, None, episode_start=np.ones(3, bool))
    for i, k in enumerate(idx):
        ref = LqrPolicy(scheduled.policies[k].design, venv.max_current, sensor_scale=venv.clearance)
        a_ref, _ = ref.predict(obs[i], None)
        np.testing.assert_array_equal(action[i], a_ref)
    # The design index travels in the state: later calls keep it.
    action2, state2 = scheduled.predict(obs, state)
    assert np.array_equal(state2[:, -1], idx.astype(float))


def test_the_scheduled_baseline_catches_the_rotor(venv, scheduled):
    obs, _ = venv.reset(seed=[7, 8, 9], options={"speed_hz": 140.0, "unbalance_gmm": 300.0, "power_loss_s": 0.05})
    state, start = None, np.ones(3, bool)
    for _ in range(300):
        action, state = scheduled.predict(obs, state, episode_start=start)
        start[:] = False
        obs, reward, terminated, truncated, info = venv.step(action.astype(np.float32))
        assert not terminated.any()
    assert info["levitated"].all()


def test_the_synchronous_notch_learns_a_pure_1x_signal(venv):
    """Open loop, sensors reading a pure 1x sinusoid (amplitude 10 um, phase 0.7 rad, 120 Hz):
    the LMS estimate converges to it (e -> 0), analytically the error decays as (1 - mu/2)^k."""
    from rotor_gym.baselines import UnbalanceRejectionLqrPolicy

    policy = UnbalanceRejectionLqrPolicy.for_env(venv)
    p, T, omega = policy.p, policy.sample_time, 2 * np.pi * 120.0
    obs = np.zeros((1, venv.single_observation_space.shape[0]), np.float32)
    obs[0, 3 * p] = 120.0 / 150.0
    obs[0, 3 * p + 1] = 1.0
    state = None
    for k in range(3000):
        y = 10e-6 * np.cos(omega * k * T + 0.7) * np.ones(p)
        obs[0, :p] = y / venv.clearance
        _, state = policy.predict(obs, state)
    n_x = policy.lqr.n_states
    a, b = state[0, n_x:n_x + p], state[0, n_x + p:n_x + 2 * p]
    # y = A cos(wt + phi) = A cos(phi) cos(wt) - A sin(phi) sin(wt)
    np.testing.assert_allclose(a, 10e-6 * np.cos(0.7), rtol=1e-3)
    np.testing.assert_allclose(b, -10e-6 * np.sin(0.7), rtol=1e-3)
