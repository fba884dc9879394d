"""compare.py evaluates a learned policy with the controller interface it was trained with: the
run record's ``residual_scale`` (train.py ``--env-kwarg residual_scale=...``) reaches the
comparison env; nothing of the training distribution (ranges, reset_bank, reward weights) does."""

from __future__ import annotations

import json
import os
import shutil
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")
torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")
torch.set_num_threads(1)

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from agents import compare  # noqa: E402
from agents.common import UntrustedPolicyWarning  # noqa: E402
from agents.scenarios import scenario_suite  # noqa: E402

POLICIES = ROOT / "agents" / "policies"
#: A training distribution of the kind issue 15's hard-band runs use: none of it may reach the comparison env.
TRAINING_DISTRIBUTION = {"speed_range_hz": [120, 150], "unbalance_range_gmm": [500, 1500], "power_loss_range_s": [0.1, 0.5],
                         "reset_bank": 512, "amb_current_stiffness_scale_range": [0.9, 1.1],
                         "sensor_noise_range_m": [0, 2e-6], "tdb_friction_dynamic_range": [0.05, 0.2],
                         "reward_weights": {"force": 3.0}}


def policy_with_record(tmp_path: Path, folder: str, edit) -> compare.Policy:
    """A copy of a shipped policy folder whose run.json is changed by ``edit(record)``, loaded by compare.py."""
    dst = tmp_path / folder
    shutil.copytree(POLICIES / folder, dst)
    record = json.loads((dst / "run.json").read_text())
    edit(record)
    (dst / "run.json").write_text(json.dumps(record))
    model = dst / ("model.pt" if (dst / "model.pt").exists() else "model.zip")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UntrustedPolicyWarning)   # a copy outside agents/policies/
        return compare.learned_policy(model)


def env_config_of(policy: compare.Policy) -> dict:
    """The configuration of the env ``compare.run_policy`` builds for the policy (one hard-tier
    scenario; stopped before its first step)."""
    seen = {}

    class Built(Exception):
        pass

    def make(venv):
        seen.update(venv.config())
        raise Built

    probe = compare.Policy(policy.name, policy.action_mode, make, policy.env_kwargs)
    with pytest.raises(Built):
        compare.run_policy(probe, scenario_suite("hard")[:1])
    return seen


def set_residual_scale(value: float):
    def edit(record: dict) -> None:
        record["env_kwargs"] = {**TRAINING_DISTRIBUTION, "residual_scale": value}
        record["env_config"] = {**record["env_config"], **TRAINING_DISTRIBUTION, "residual_scale": value}
    return edit


def without_residual_scale(record: dict) -> None:
    record["env_kwargs"] = dict(TRAINING_DISTRIBUTION)
    record["env_config"].pop("residual_scale")


@pytest.mark.parametrize("folder", ["ppo-drop-residual", "ppo-drop-residual-native"])
def test_a_policy_trained_at_residual_scale_0p5_is_evaluated_at_0p5(tmp_path, folder):
    policy = policy_with_record(tmp_path, folder, set_residual_scale(0.5))
    assert policy.action_mode == "residual"
    assert policy.env_kwargs == {"residual_scale": 0.5}       # the interface only, no training distribution
    config = env_config_of(policy)
    assert config["residual_scale"] == 0.5 and config["action_mode"] == "residual"
    # The suite's env, not the training one: defaults everywhere else.
    assert config["reset_bank"] == 0 and tuple(config["speed_range_hz"]) == (50.0, 150.0)
    assert tuple(config["tdb_friction_dynamic_range"] or ()) != (0.05, 0.2)


def test_a_record_without_residual_scale_keeps_the_default(tmp_path):
    policy = policy_with_record(tmp_path, "ppo-drop-residual", without_residual_scale)
    assert policy.env_kwargs == {}
    from rotor_gym.envs import RotorDropVectorEnv

    assert env_config_of(policy)["residual_scale"] == RotorDropVectorEnv(num_envs=1).config()["residual_scale"] == 0.2


def test_old_records_read_residual_scale_from_env_config(tmp_path):
    """Records from before ``env_kwargs`` existed: the env's recorded configuration is used."""
    def edit(record: dict) -> None:
        record.pop("env_kwargs", None)
        record["env_config"]["residual_scale"] = 0.5

    assert policy_with_record(tmp_path, "ppo-drop-residual", edit).env_kwargs == {"residual_scale": 0.5}
    shipped = compare.learned_policy(POLICIES / "ppo-drop-residual" / "model.zip")
    assert shipped.env_kwargs == {"residual_scale": 0.2}


@pytest.mark.parametrize("value", [-0.5, 0, "0.5", True, None, float("nan")])
def test_a_bad_residual_scale_in_the_record_is_refused_before_any_episode(tmp_path, value):
    with pytest.raises(ValueError, match="residual_scale"):
        policy_with_record(tmp_path, "ppo-drop-residual", set_residual_scale(value))


def test_baselines_build_the_default_env():
    assert compare.lqr_policy().env_kwargs == {}
    assert np.isclose(env_config_of(compare.lqr_policy())["residual_scale"], 0.2)
