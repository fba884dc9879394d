"""Ray scale-out (issue 18, docs/scale-out.md): the distributed sweep on a local two-node Ray
cluster gives the local sweep's JSON byte for byte; a 2-trial Tune run writes the usual run
folders and a summary; ``--ray`` without Ray names the install. Skipped when Ray is absent
(it is in the ``test`` extra, so CI runs them)."""

from __future__ import annotations

import ast
import contextlib
import io
import json
import os
import sys
from pathlib import Path

import pytest

from rotor_gym import cli, ray_sweep

ROOT = Path(__file__).resolve().parent.parent
SWEEP = ["sweep", "paper", "--speeds-hz", "50,100", "--phases", "2", "--duration", "0.6", "--json"]


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(argv)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def two_node_cluster():
    """A Ray cluster of two simulated nodes with one CPU each (head + worker) on this machine."""
    pytest.importorskip("ray")
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
    cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    yield cluster
    cluster.shutdown()


def test_distributed_sweep_equals_local_sweep_bytewise(two_node_cluster):
    code, local, _ = run_cli(SWEEP)
    assert code == 0
    assert len(json.loads(local)["cases"]) == 4
    code, distributed, err = run_cli(SWEEP + ["--ray", two_node_cluster.address])
    assert code == 0, err
    assert distributed == local


def test_distributed_cases_ran_on_both_nodes(two_node_cluster):
    """The cases are spread over the cluster's nodes, each task with its Rust pool sized to its
    one CPU (RAYON_NUM_THREADS) and BLAS at one thread."""
    import ray

    ray.init(address=two_node_cluster.address)
    try:
        @ray.remote(num_cpus=1, runtime_env={"env_vars": ray_sweep.thread_env(1)})
        def where(_: int) -> tuple[str, str, str]:
            import time

            time.sleep(0.5)  # both tasks are in flight at once: one per node
            return ray.get_runtime_context().get_node_id(), os.environ["RAYON_NUM_THREADS"], os.environ["OMP_NUM_THREADS"]

        got = ray.get([where.remote(k) for k in range(2)])
        results = ray_sweep.dropdown_batch("paper", [{"speed_hz": 50.0, "unbalance_gmm": 500.0, "phase_deg": 90.0}],
                                           duration=0.6, keep_traces=False)
    finally:
        ray.shutdown()
    assert len({node for node, _, _ in got}) == 2
    assert {(r, o) for _, r, o in got} == {("1", "1")}
    from rotor_gym import Rotor
    from rotor_gym.dropdown import dropdown

    local = dropdown(Rotor.preset("paper"), 50.0, 500.0, 90.0, duration=0.6)
    assert results[0].tdb == local.tdb and results[0].drop_trace == {}


def test_ray_flag_without_ray_names_the_install(monkeypatch):
    monkeypatch.setattr(ray_sweep, "ray_available", lambda: False)
    for argv in (SWEEP + ["--ray"], ["dropdown", "paper", "--ray", "auto"]):
        code, out, err = run_cli(argv)
        assert code == 1 and out == ""
        assert "--ray" in err and "pip install 'rotor_gym[ray]'" in err


def test_tune_two_trials_write_run_folders_and_summary(tmp_path):
    """agents/tune.py: a 2-trial grid (reward weight force = 0.5, 2) under ASHA on a local
    2-CPU Ray: each trial's run folder holds what train.py writes, with the trial's weights and
    learning rate in its run.json, and the summary lists both with their final evaluation."""
    pytest.importorskip("ray.tune")
    import numpy as np

    sys.path.insert(0, str(ROOT))
    from agents import tune as agents_tune

    argv = ["--seeds", "0", "--lr", "1e-3", "--reward-weight", "force=0.5,2", "--timesteps", "512", "--eval-freq", "256",
            "--eval-episodes", "1", "--n-envs", "2", "-H", "n_steps=128", "-H", "batch_size=128", "-H", "n_epochs=1",
            "--grace-evals", "2", "--num-cpus", "2", "--storage", str(tmp_path), "--name", "exp"]
    assert agents_tune.main(argv) == 0
    summary = json.loads((tmp_path / "exp" / "summary.json").read_text())
    assert summary["cpus_per_trial"] == 1 and len(summary["trials"]) == 2
    forces = set()
    for row in summary["trials"]:
        assert row["state"] == "completed" and row["evaluations"] == 2
        run = Path(row["run_dir"])
        assert run.parent == tmp_path / "exp" / "runs"
        for name in ("run.json", "monitor.csv", "evaluations.npz", "eval_curve.csv", "model.zip"):
            assert (run / name).is_file(), name
        record = json.loads((run / "run.json").read_text())
        assert record["num_timesteps"] >= 512 and record["hyperparameters"]["learning_rate"] == 1e-3
        weights = record["env_config"]["reward_weights"]  # train.py records a dict as its repr
        weights = ast.literal_eval(weights) if isinstance(weights, str) else weights
        assert weights["force"] == row["reward_weights"]["force"]
        assert record["threads"]["rayon_threads"] == 1 and record["threads"]["torch_threads"] == 1
        with np.load(run / "evaluations.npz") as ev:
            assert row["eval_mean_return"] == pytest.approx(float(np.mean(ev["results"][-1])))
        forces.add(row["reward_weights"]["force"])
    assert forces == {0.5, 2.0}
    assert (tmp_path / "exp" / "summary.csv").read_text().count("\n") == 3


def test_ray_flag_rejects_what_is_not_an_address():
    """``rotor-gym sweep --ray paper`` (the rotor after the flag) is a usage error naming --ray,
    before any Ray is started."""
    code, out, err = run_cli(["sweep", "--ray", "paper"])
    assert code == 2 and out == ""
    assert "--ray" in err and "'paper'" in err and "ROTOR_OR_PRESET before --ray" in err


def test_base_install_does_not_import_ray():
    """Ray stays optional: importing the package and building the CLI (with its --ray flags)
    does not import it."""
    import subprocess

    code = ("import sys, rotor_gym, rotor_gym.cli, rotor_gym.study_commands; rotor_gym.cli.build_parser(); "
            "print(sorted(m for m in sys.modules if m == 'ray' or m.startswith('ray.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"
