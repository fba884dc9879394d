"""Domain randomisation (issue 15, item 2): the simulated plant's ranges as constructor
arguments and ``reset(options=...)``, drawn per episode in Rust on a stream of their own,
reported in ``info``; the defaults are bitwise the nominal envs; bad ranges name the argument."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rotor_gym  # noqa: F401  (registers the ids)
from rotor_gym.envs import RotorDropEnv, RotorDropVectorEnv

FAST = {"power_loss_range_s": (0.02, 0.04), "speed_range_hz": (50.0, 80.0)}

#: Every plant range, wide (the issue's examples).
WIDE = {
    "amb_current_stiffness_scale_range": (0.9, 1.1),
    "amb_max_current_scale_range": (0.8, 1.2),
    "sensor_bias_range_m": (-1e-5, 1e-5),
    "sensor_noise_range_m": (0.0, 3e-7),
    "tdb_support_stiffness_scale_range": (0.7, 1.3),
    "tdb_support_damping_scale_range": (0.7, 1.3),
    "tdb_friction_dynamic_range": (0.05, 0.2),
    "amb_negative_stiffness_scale_range": (0.9, 1.1),
}
#: info key -> (constructor argument, entries per env) for the paper rotor (3 AMBs, 3 TDBs).
INFO = {
    "amb_current_stiffness_scale": ("amb_current_stiffness_scale_range", 3),
    "amb_max_current_scale": ("amb_max_current_scale_range", 3),
    "sensor_bias_m": ("sensor_bias_range_m", 6),
    "sensor_noise_m": ("sensor_noise_range_m", 1),
    "tdb_support_stiffness_scale": ("tdb_support_stiffness_scale_range", 3),
    "tdb_support_damping_scale": ("tdb_support_damping_scale_range", 3),
    "tdb_friction_dynamic": ("tdb_friction_dynamic_range", 3),
    "amb_negative_stiffness_scale": ("amb_negative_stiffness_scale_range", 3),
}
#: The same values written explicitly at the nominal plant (paper: mu_d = 0.1, noise 0.1 um).
EXPLICIT_NOMINAL = {
    "amb_current_stiffness_scale_range": 1.0,
    "amb_max_current_scale_range": (1.0, 1.0),
    "sensor_bias_range_m": 0.0,
    "sensor_noise_range_m": 1e-7,
    "tdb_support_stiffness_scale_range": 1.0,
    "tdb_support_damping_scale_range": 1.0,
    "tdb_friction_dynamic_range": 0.1,
    "amb_negative_stiffness_scale_range": 1.0,
}


def trace(env, seed: int, n_steps: int, options=None):
    """Observation, reward and info bytes of a reset and n steps under fixed actions."""
    actions = np.random.default_rng(1).uniform(-0.3, 0.3, (n_steps, 6)).astype(np.float32)
    obs, info = env.reset(seed=seed, options=options)
    out = [obs.tobytes(), np.asarray(info["tdb_force_n"]).tobytes()]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out += [obs.tobytes(), np.float64(r).tobytes(), np.asarray(info["tdb_force_n"]).tobytes()]
        if term or trunc:
            break
    return out


def test_defaults_report_the_nominal_plant():
    env = RotorDropEnv(**FAST)
    _, info = env.reset(seed=0)
    assert np.array_equal(info["amb_current_stiffness_scale"], np.ones(3))
    assert np.array_equal(info["amb_max_current_scale"], np.ones(3))
    assert np.array_equal(info["amb_negative_stiffness_scale"], np.ones(3))
    assert np.array_equal(info["sensor_bias_m"], np.zeros(6))
    assert info["sensor_noise_m"] == 1e-7
    assert np.array_equal(info["tdb_support_stiffness_scale"], np.ones(3))
    assert np.array_equal(info["tdb_support_damping_scale"], np.ones(3))
    assert np.array_equal(info["tdb_friction_dynamic"], [t["friction_dynamic"] for t in env.rotor.tdbs])


@pytest.mark.parametrize("env_id", ["RotorDrop-v0", "RotorDrop-v1"])
def test_explicitly_nominal_ranges_are_bitwise_the_defaults(env_id):
    a = gym.make(env_id, **FAST).unwrapped
    b = gym.make(env_id, **FAST, **EXPLICIT_NOMINAL).unwrapped
    for seed in (3, 11):
        assert trace(a, seed, 40) == trace(b, seed, 40), f"{env_id} seed {seed}"
    # A fixed nominal value given as a reset option is the same episode too.
    assert trace(a, 5, 20) == trace(a, 5, 20, options={"tdb_support_stiffness_scale": 1.0, "sensor_bias_m": 0.0})


def test_ranges_are_honoured_over_many_resets_and_reported_in_info():
    venv = RotorDropVectorEnv(num_envs=8, **FAST, **WIDE, settle_time_s=0.0, power_loss_in_reset=False)
    seen = {k: [] for k in INFO}
    for seed in (0, 100, 200):
        _, info = venv.reset(seed=seed)
        for key, (arg, width) in INFO.items():
            v = np.asarray(info[key], dtype=float).reshape(8, width)
            lo, hi = WIDE[arg]
            assert ((v >= lo) & (v <= hi)).all(), f"{key}: {v} outside [{lo}, {hi}]"
            seen[key].append(v.ravel())
    for key, (arg, _) in INFO.items():
        lo, hi = WIDE[arg]
        v = np.concatenate(seen[key])
        # 24 draws (72 for the per-bearing keys) spread over the range, not stuck at one value.
        assert v.max() - v.min() > 0.5 * (hi - lo), f"{key}: {v.min()} .. {v.max()} in [{lo}, {hi}]"
        assert len(np.unique(v)) == v.size, f"{key}: independent draws"


def test_a_reset_option_fixes_exactly_that_value():
    env = RotorDropEnv(**FAST, **WIDE)
    _, free = env.reset(seed=4)
    options = {"amb_current_stiffness_scale": 1.07, "amb_max_current_scale": 0.9, "sensor_bias_m": 2e-6,
               "sensor_noise_m": 2.5e-7, "tdb_support_stiffness_scale": 1.25, "tdb_support_damping_scale": 0.75,
               "tdb_friction_dynamic": 0.15, "amb_negative_stiffness_scale": 0.95}
    _, info = env.reset(seed=4, options=options)
    for key, value in options.items():
        assert np.all(np.asarray(info[key]) == value), (key, info[key])
    # One fixed value leaves the other draws of the seed alone.
    _, one = env.reset(seed=4, options={"tdb_friction_dynamic": 0.15})
    assert np.all(one["tdb_friction_dynamic"] == 0.15)
    for key in INFO:
        if key != "tdb_friction_dynamic":
            assert np.array_equal(one[key], free[key]), key
    # A range option draws inside it.
    _, ranged = env.reset(seed=4, options={"amb_current_stiffness_scale_range": (1.0, 1.01)})
    assert ((ranged["amb_current_stiffness_scale"] >= 1.0) & (ranged["amb_current_stiffness_scale"] <= 1.01)).all()


def test_randomisation_does_not_move_the_episode_draws():
    """The plant stream is separate: the same seeds give the same speed, unbalance, phase and
    power loss with and without randomisation, over seeded and continued resets."""
    keys = ("speed_hz", "unbalance_gmm", "phase_deg", "power_loss_s")
    a, b = RotorDropEnv(**FAST), RotorDropEnv(**FAST, **WIDE)
    for seed in (7, None, None, 8):
        _, ia = a.reset(seed=seed)
        _, ib = b.reset(seed=seed)
        assert [ia[k] for k in keys] == [ib[k] for k in keys], seed
        assert not np.array_equal(ia["tdb_friction_dynamic"], ib["tdb_friction_dynamic"])


def test_the_same_seed_draws_the_same_plant_in_single_and_vector_envs():
    single = RotorDropEnv(**FAST, **WIDE)
    venv = RotorDropVectorEnv(num_envs=3, **FAST, **WIDE)
    _, vinfo = venv.reset(seed=20)
    for i in range(3):
        _, info = single.reset(seed=20 + i)
        for key in INFO:
            assert np.array_equal(np.asarray(vinfo[key])[i], info[key]), (i, key)


def peak_force(**options) -> float:
    """Largest TDB force of a fixed drop (seed 3, 50 Hz, 40 ms fault in the episode, zero
    actions)."""
    env = RotorDropEnv(speed_range_hz=50.0, unbalance_range_gmm=0.0, power_loss_range_s=0.04,
                       power_loss_in_reset=False, sensor_noise_m=0.0)
    env.reset(seed=3, options=options or None)
    peak = 0.0
    for _ in range(40):
        *_, info = env.step(np.zeros(6, dtype=np.float32))
        peak = max(peak, float(np.max(info["tdb_force_n"])))
    return peak


def test_a_randomised_plant_changes_the_dynamics():
    nominal = peak_force()
    assert peak_force(tdb_support_stiffness_scale=1.0, tdb_friction_dynamic=0.1) == nominal
    # Measured 25.0 kN nominal, 25.2 kN with k_t x 1.3 and with mu_d = 0.2 (Rust test
    # a_randomised_plant_changes_the_drop has the per-TDB numbers).
    assert peak_force(tdb_support_stiffness_scale=1.3) > 1.003 * nominal
    assert peak_force(tdb_friction_dynamic=0.2) > 1.003 * nominal
    assert peak_force(tdb_support_stiffness_scale=0.7) < nominal


def test_the_current_gain_and_bias_change_the_levitated_state():
    """k_i scale: the baseline (nominal k_i) holds the rotor with other currents; sensor bias:
    the sensors read it at the start (the static levitation holds them at zero, so the rotor
    sits at -bias)."""
    kw = {"speed_range_hz": 0.0, "unbalance_range_gmm": 0.0, "power_loss_range_s": 0.0, "sensor_noise_m": 0.0,
          "settle_time_s": 0.0, "power_loss_in_reset": False}
    env = RotorDropEnv(**kw)
    _, nominal = env.reset(seed=0)
    _, weak = env.reset(seed=0, options={"amb_current_stiffness_scale": 0.9})
    # The static currents carry the weight: with 0.9 k_i they are 1/0.9 of the nominal ones.
    np.testing.assert_allclose(weak["currents_a"], nominal["currents_a"] / 0.9, rtol=1e-9, atol=1e-12)
    _, biased = env.reset(seed=0, options={"sensor_bias_m": 1e-5})
    assert not np.allclose(biased["tdb_y_m"], nominal["tdb_y_m"], rtol=0, atol=1e-7)


def test_the_negative_stiffness_scale_pulls_the_rotor_off_centre_faster():
    """k_s scale: with the currents cut (direct mode, action 0) from the static levitation, gravity
    and the negative stiffness γ k_s pull the rotor towards the TDBs; with a larger γ it has
    fallen further after the same time (the open-loop instability grows as sqrt(γ k_s / m)).
    Both envs report γ in info."""
    kw = {"speed_range_hz": 50.0, "unbalance_range_gmm": 0.0, "power_loss_range_s": 0.0, "sensor_noise_m": 0.0,
          "settle_time_s": 0.0, "power_loss_in_reset": False, "action_mode": "direct"}

    def fall_m(gamma: float) -> float:
        env = RotorDropEnv(**kw)
        _, info = env.reset(seed=0, options={"amb_negative_stiffness_scale": gamma})
        assert np.all(info["amb_negative_stiffness_scale"] == gamma)
        y0 = np.asarray(info["tdb_y_m"])
        for _ in range(3):   # 3 ms: still clear of the TDBs (first contact after ~5 ms)
            *_, info = env.step(np.zeros(6, dtype=np.float32))
            assert np.max(info["tdb_force_n"]) == 0.0
        return float(np.mean(y0 - np.asarray(info["tdb_y_m"])))

    weak, nominal, strong = (fall_m(g) for g in (0.8, 1.0, 1.25))
    assert 0.0 < weak < nominal < strong, (weak, nominal, strong)


@pytest.mark.parametrize("kwargs, name, expected", [
    ({"amb_current_stiffness_scale_range": (1.1, 0.9)}, "amb_current_stiffness_scale_range", "lo <= hi"),
    ({"amb_max_current_scale_range": (-0.5, 1.0)}, "amb_max_current_scale_range", "0 < lo"),
    ({"tdb_support_stiffness_scale_range": float("nan")}, "tdb_support_stiffness_scale_range", ""),
    ({"tdb_support_damping_scale_range": 0.0}, "tdb_support_damping_scale_range", "0 < lo"),
    ({"amb_negative_stiffness_scale_range": (0.9, 11.0)}, "amb_negative_stiffness_scale_range", "<= 10"),
    ({"sensor_bias_range_m": (-1.0, 1.0)}, "sensor_bias_range_m", "(m)"),
    ({"sensor_noise_range_m": (-1e-7, 1e-7)}, "sensor_noise_range_m", "0 <= lo"),
    ({"tdb_friction_dynamic_range": (0.05, 0.5)}, "tdb_friction_dynamic_range", "mu_s"),
    ({"tdb_friction_dynamic_range": "high"}, "tdb_friction_dynamic_range", "a number"),
])
def test_bad_ranges_name_the_argument(kwargs, name, expected):
    with pytest.raises(ValueError, match=f"'{name}'") as e:
        RotorDropEnv(**FAST, **kwargs)
    assert expected in str(e.value)


@pytest.mark.parametrize("options, name", [
    ({"amb_current_stiffness_scale": -1.0}, "amb_current_stiffness_scale"),
    ({"tdb_friction_dynamic": float("nan")}, "tdb_friction_dynamic"),
    ({"tdb_support_damping_scale_range": (2.0, 1.0)}, "tdb_support_damping_scale_range"),
    ({"sensor_noise_m": "loud"}, "sensor_noise_m"),
])
def test_bad_reset_options_name_the_key_and_leave_the_env_usable(options, name):
    env = RotorDropEnv(**FAST)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=name):
        env.reset(options=options)
    env.reset(seed=0)
    env.step(np.zeros(6, dtype=np.float32))


def test_randomised_envs_pickle_mid_episode_bitwise():
    import pickle

    env = RotorDropEnv(**FAST, **WIDE)
    env.reset(seed=9)
    for _ in range(3):
        env.step(np.full(6, 0.1, dtype=np.float32))
    twin = pickle.loads(pickle.dumps(env))
    for k in range(5):
        a = np.full(6, 0.05 * k, dtype=np.float32)
        oa, ra, *_, ia = env.step(a)
        ob, rb, *_, ib = twin.step(a)
        assert oa.tobytes() == ob.tobytes() and ra == rb
        assert np.array_equal(ia["tdb_friction_dynamic"], ib["tdb_friction_dynamic"])


def test_the_reset_bank_keeps_each_entrys_plant():
    env = RotorDropEnv(**FAST, **WIDE, reset_bank=2)
    plants = {}
    for seed in range(6):
        _, info = env.reset(seed=seed)
        entry = int(info["reset_bank_entry"])
        plant = np.concatenate([np.ravel(info[k]) for k in INFO])
        if entry in plants:
            assert np.array_equal(plants[entry], plant), entry
        plants[entry] = plant
    assert len(plants) >= 1
