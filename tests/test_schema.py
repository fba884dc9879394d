"""The one schema of the arguments (issue 19): Rust's EnvConfig / ResetOptions / SimSpec own every
argument, default and check; the Python constructors, docstrings and docs/environments.md follow
it. These tests fail when a copy appears or drifts."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import rotor_gym
from rotor_gym import _core
from rotor_gym.envs import RotorDropEnv, RotorLevitateEnv
from rotor_gym.envs import write_docs
from rotor_gym.envs.config import PYTHON_ARGS, env_schema, reset_option_keys, task_defaults
from rotor_gym.simulation import EFFECT_KEYS, Simulation, simulation_schema

ROOT = Path(__file__).resolve().parents[1]


def test_docs_argument_tables_are_generated_from_the_schema():
    text = (ROOT / "docs" / "environments.md").read_text(encoding="utf-8")
    assert write_docs.rewritten(text) == text, "run: python -m rotor_gym.envs.write_docs docs/environments.md"


@pytest.mark.parametrize("cls, task", [(RotorDropEnv, "drop"), (RotorLevitateEnv, "levitate")])
def test_every_schema_argument_is_an_env_argument_with_its_default_documented(cls, task):
    props = env_schema()["properties"]
    defaults = task_defaults(task)
    assert list(defaults) and set(defaults) == set(props)
    env = gym.make({"drop": "RotorDrop-v0", "levitate": "RotorLevitate-v0"}[task]).unwrapped
    assert set(env.args) == set(props) | set(PYTHON_ARGS) | {"task"}
    for name, value in defaults.items():
        assert env.args[name] == value
        assert f"``{name}``" in cls.__doc__, name
    # The docstring's table is the schema's: each argument's description appears in it.
    for name, prop in props.items():
        first_words = " ".join(prop.get("description", "").split()[:4])
        if first_words:
            assert first_words in " ".join(cls.__doc__.split()), (name, first_words)


def test_levitate_defaults_differ_from_drop_only_in_the_scenario():
    drop, lev = task_defaults("drop"), task_defaults("levitate")
    differ = {k for k in drop if drop[k] != lev[k]}
    assert differ == {"speed_range_hz", "unbalance_range_gmm", "power_loss_range_s"}
    assert lev["speed_range_hz"] == [0.0, 0.0] and drop["power_loss_range_s"] == [0.02, 0.2]


def test_arguments_pass_through_unchanged_and_units_are_converted_once_in_rust():
    env = RotorDropEnv(speed_range_hz=120, unbalance_range_gmm=(100, 100), phase_range_deg=np.float64(90.0),
                       power_loss_range_s=np.array([0.03, 0.03]), modes=np.int64(32))
    assert env.args.speed_range_hz == [120.0, 120.0]
    _, info = env.reset(seed=0)
    # info reports SI values converted back: speed rad/s / 2 pi, unbalance kg m * 1e6, phase rad.
    assert info["speed_hz"] == pytest.approx(120.0, rel=1e-15)
    assert info["unbalance_gmm"] == pytest.approx(100.0, rel=1e-12)
    assert info["phase_deg"] == pytest.approx(90.0, rel=1e-12)
    assert info["power_loss_s"] == 0.03


@pytest.mark.parametrize("kwargs, error, match", [
    ({"speed_range": (1, 2)}, TypeError, r"RotorDropEnv.__init__\(\) got an unexpected keyword argument 'speed_range'"),
    ({"reward_weights": {"forse": 1.0}}, ValueError, r"'reward_weights.forse': unknown field `forse`"),
    ({"reward_weights": {"force": "1"}}, ValueError, r"'reward_weights.force': invalid type: string"),
    ({"speed_range_hz": (1, 2, 3)}, ValueError, r"'speed_range_hz': invalid length 3"),
    ({"speed_range_hz": "fast"}, ValueError, r"'speed_range_hz': invalid type: string"),
    ({"speed_range_hz": 2000}, ValueError, r"'speed_range_hz': expected a number or a pair \(lo, hi\) with 0 <= lo <= hi <= 1000 \(Hz\)"),
    ({"fault_mode": "none"}, ValueError, r"'fault_mode'"),
    ({"action_mode": "torque"}, ValueError, r"'action_mode': unknown variant `torque`, expected `direct` or `residual`"),
    ({"exact_free_flight": 1}, ValueError, r"'exact_free_flight': invalid type: integer `1`, expected a boolean"),
    ({"control_period_s": float("inf")}, ValueError, r"'control_period_s': expected a finite number"),
])
def test_errors_name_the_argument_as_the_user_wrote_it(kwargs, error, match):
    with pytest.raises(error, match=match):
        RotorDropEnv(**kwargs)


def test_reset_options_and_their_aliases_come_from_the_schema():
    keys = set(reset_option_keys())
    schema = json.loads(_core.reset_options_schema())
    ranges = {k for k in schema["properties"] if k != "fault_mode"}
    plant = {"amb_current_stiffness_scale", "amb_max_current_scale", "amb_negative_stiffness_scale", "sensor_bias_m", "sensor_noise_m",
             "tdb_support_stiffness_scale", "tdb_support_damping_scale", "tdb_friction_dynamic"}
    plant_ranges = {"sensor_bias_range_m", "sensor_noise_range_m"} | {k + "_range" for k in plant if not k.endswith("_m")}
    assert ranges == {"speed_range_hz", "unbalance_range_gmm", "phase_range_deg", "power_loss_range_s"} | plant_ranges
    assert keys == ranges | {"fault_mode", "speed_hz", "unbalance_gmm", "phase_deg", "power_loss_s"} | plant
    env = RotorDropEnv()
    for alias, value, info_key in [("speed_hz", 70.0, "speed_hz"), ("power_loss_s", 0.04, "power_loss_s")]:
        _, info = env.reset(seed=1, options={alias: value})
        assert info[info_key] == pytest.approx(value, rel=1e-12)


def test_simulation_arguments_are_the_simulation_schema():
    props = simulation_schema()["properties"]
    defaults = _core.simulation_defaults()
    assert set(defaults) == set(props)
    for name in props:
        assert name in Simulation.__doc__, name
    assert set(EFFECT_KEYS) == {"spin_down", "spin_drive", "drive_torque", "windage", "speed_quantum", "rolling_tdb",
                                "amplifier", "bus_voltage", "coil_inductance", "coil_resistance", "current_bandwidth_hz"}
    # drop's defaults are Simulation's but for the speed and the unbalance.
    d = _core.simulation_defaults(True)
    assert {k for k in d if d[k] != defaults[k]} == {"speed_hz", "unbalance_gmm"}
    assert (d["speed_hz"], d["unbalance_gmm"]) == (50.0, 0.0)


def test_simulation_errors_name_the_argument():
    rotor = rotor_gym.Rotor.preset("paper")
    with pytest.raises(TypeError, match=r"Simulation\(\) got an unexpected keyword argument 'spin_dwn'"):
        Simulation(rotor, spin_dwn=True)
    with pytest.raises(ValueError, match=r"'model': unknown variant `fast`, expected `reduced` or `full`"):
        Simulation(rotor, model="fast")
    with pytest.raises(ValueError, match=r"'seed': invalid value: integer `-1`"):
        Simulation(rotor, seed=-1)
    with pytest.raises(ValueError, match=r"'speed_hz': expected a finite number"):
        Simulation(rotor, speed_hz=float("nan"))
    with pytest.raises(ValueError, match=r"'windage': expected a windage coefficient"):
        Simulation(rotor, windage=-1.0)
    with pytest.raises(TypeError, match=r"drop\(\) got an unexpected keyword argument 'durration'"):
        rotor_gym.drop(rotor, durration=0.1)


def test_the_observation_layout_is_the_cores():
    env = RotorDropEnv(privileged_obs=True)
    blocks = env._batch.obs_layout
    assert [b["name"] for b in blocks][:6] == ["sensors", "sensor_rates", "currents", "spin", "power_on", "time_since_power"]
    assert blocks[-1]["start"] + blocks[-1]["len"] == env.observation_space.shape[0]
    obs, _ = env.reset(seed=0, options={"speed_hz": 75.0})
    spin = next(b for b in blocks if b["name"] == "spin")["start"]
    assert obs[spin] == pytest.approx(75.0 / _core.SPIN_REFERENCE_HZ, rel=1e-6)
    power = next(b for b in blocks if b["name"] == "power_on")["start"]
    assert obs[power] == 1.0


def test_env_args_are_read_only_and_survive_copy_and_pickle():
    import copy
    import pickle

    args = RotorDropEnv(modes=20).args
    for clone in (copy.deepcopy(args), pickle.loads(pickle.dumps(args))):
        assert dict(clone) == dict(args) and clone.modes == 20
    with pytest.raises(AttributeError, match="read-only"):
        args.modes = 3
    with pytest.raises(AttributeError, match="no argument 'mode'"):
        _ = args.mode
