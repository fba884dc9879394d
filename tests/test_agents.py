"""agents/: a smoke training run gives a loadable model; compare.py on a two-scenario subset
gives the table and JSON with every metric for LQR and that model; the suite is deterministic;
training and evaluation seeds are disjoint."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from agents import compare  # noqa: E402
from agents.common import EVAL_SEED_BASE, TRAIN_SEED_LIMIT, assert_disjoint, load_model  # noqa: E402

METRICS = ("success_rate", "time_to_relevitate_s", "peak_force_after_power_n", "impacts_after_power", "rms_current_a",
           "peak_current_a")


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run")
    cmd = [sys.executable, str(ROOT / "agents" / "train.py"), "--algo", "ppo", "--timesteps", "2048", "--n-envs", "4",
           "--eval-freq", "1024", "--eval-episodes", "1", "--seed", "3", "--out", str(out), "--no-progress"]
    subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=ROOT)
    return out


def test_smoke_training_writes_a_loadable_model_and_its_record(smoke_run):
    for name in ("model.zip", "run.json", "monitor.csv", "evaluations.npz", "eval_curve.csv"):
        assert (smoke_run / name).exists(), name
    record = json.loads((smoke_run / "run.json").read_text())
    assert record["num_timesteps"] >= 2048 and record["action_mode"] == "residual"
    assert record["train_env_seeds"] == [3000, 3003] and record["steps_per_s"] > 0
    model = load_model(smoke_run / "model.zip")
    import numpy as np

    action, _ = model.predict(np.zeros(21, np.float32), deterministic=True)
    assert action.shape == (6,)


def run_compare(smoke_run: Path, json_path: Path) -> tuple[str, dict]:
    cmd = [sys.executable, str(ROOT / "agents" / "compare.py"), "--policies", f"lqr,{smoke_run / 'model.zip'}",
           "--scenarios", "quick", "--limit", "2", "--json", str(json_path)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=ROOT).stdout
    return out, json.loads(json_path.read_text())


def test_compare_on_two_scenarios_reports_every_metric_and_is_deterministic(smoke_run, tmp_path):
    out1, r1 = run_compare(smoke_run, tmp_path / "a.json")
    out2, r2 = run_compare(smoke_run, tmp_path / "b.json")
    assert r1["scenarios"] == 2
    learned = smoke_run.name            # a policy's name is its run folder's
    assert set(r1["policies"]) == {"lqr", learned}
    for name, metrics in r1["policies"].items():
        for m in METRICS:
            assert m in metrics, (name, m)
        assert 0.0 <= metrics["success_rate"] <= 1.0
        assert metrics["peak_current_a"] <= 10.0 + 1e-9       # i_max of the paper rotor
    assert "| lqr |" in out1 and f"| {learned} |" in out1 and "success rate" in out1
    # The LQR catches the rotor in both (50 Hz, no unbalance) scenarios.
    assert r1["policies"]["lqr"]["success_rate"] == 1.0
    assert r1["policies"] == r2["policies"] and r1["episodes"] == r2["episodes"]


def test_training_and_evaluation_seeds_are_disjoint(smoke_run):
    suite = compare.scenario_suite("full")
    eval_seeds = [s.seed for s in suite]
    assert min(eval_seeds) == EVAL_SEED_BASE and len(set(eval_seeds)) == 72
    record = json.loads((smoke_run / "run.json").read_text())
    used = record["train_env_seeds"] + record["eval_callback_seeds"]
    assert max(used) < TRAIN_SEED_LIMIT <= min(eval_seeds)
    assert_disjoint(used, eval_seeds)
    with pytest.raises(AssertionError, match="overlap"):
        assert_disjoint([0, EVAL_SEED_BASE + 5], eval_seeds)
    bad = subprocess.run([sys.executable, str(ROOT / "agents" / "train.py"), "--seed", "1000"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--seed" in bad.stderr


def test_shipped_policies_have_their_run_records():
    shipped = sorted((ROOT / "agents" / "policies").glob("*/model.zip"))
    assert shipped, "compare.py's default needs at least one shipped policy"
    for model in shipped:
        record = json.loads(model.with_name("run.json").read_text())
        assert record["env_id"] in ("RotorDrop-v0", "RotorDrop-v1") and record["command"].startswith("train.py")
        assert model.stat().st_size < 1_000_000      # small files
