"""RLlib in its own venv (issue 18, rotor_gym/rllib.py, docs/scale-out.md).

RLlib pins gymnasium==1.2.2, the main venv has 1.4: the session fixture builds (or completes)
``.venv-rllib`` over the main venv with ``python -m rotor_gym.rllib --make-venv`` and the tests
run there in subprocesses: the envs pass gymnasium 1.2.2's env checker and step as native vector
envs, and one PPO iteration on a local 2-CPU Ray samples through a remote env runner that steps
the native vector env with its Rust pool sized to its one CPU."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / ".venv-rllib"


@pytest.fixture(scope="session")
def rllib_python() -> Path:
    pytest.importorskip("ray")  # the RLlib venv reuses the main venv's Ray (the `test` extra has it)
    subprocess.run([sys.executable, "-m", "rotor_gym.rllib", "--make-venv", str(VENV)], check=True, cwd=ROOT,
                   timeout=600)
    return VENV / "bin" / "python"


def run(python: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return subprocess.run([str(python), *args], capture_output=True, text=True, cwd=ROOT, env=env, timeout=timeout)


def test_envs_work_on_gymnasium_1_2_2(rllib_python):
    proc = run(rllib_python, "-m", "rotor_gym.rllib", "--check")
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = json.loads(proc.stdout)
    assert report["gymnasium"] == "1.2.2"
    assert report["RotorDrop-v0"]["vector_env"] == "RotorDropVectorEnv"
    assert report["RotorLevitate-v0"]["vector_env"] == "RotorLevitateVectorEnv"
    assert len(report["RotorDrop-v0"]["rewards"]) == 4


def test_one_ppo_iteration_on_the_native_vector_env(rllib_python, tmp_path):
    proc = run(rllib_python, "agents/rllib_train.py", "--iterations", "1", "--num-env-runners", "1",
               "--envs-per-runner", "8", "--train-batch", "512", "--minibatch", "128", "--epochs", "1",
               "--max-episode-steps", "40", "--num-cpus", "2", "--out", str(tmp_path / "run"), "--json")
    assert proc.returncode == 0, proc.stderr[-3000:]
    record = json.loads(proc.stdout)
    assert record["versions"]["gymnasium"] == "1.2.2"
    (it,) = record["iterations"]
    assert it["env_steps"] >= 512 and it["episodes"] >= 8
    assert math.isfinite(it["episode_return_mean"]) and it["episode_len_mean"] == 40.0
    (runner,) = record["env_runners"]
    assert runner == {**runner, "env": "RotorDropVectorEnv", "num_envs": 8, "RAYON_NUM_THREADS": "1", "torch_threads": 1}
    assert record["threads"]["torch_threads"] == 1
    assert (tmp_path / "run" / "run.json").is_file() and (tmp_path / "run" / "checkpoint").is_dir()
