"""Issue 16, item 5 and the agents part of item 11: policy files are loaded without running code
from them (agents/common.py), give the same actions as SB3's own loader on the shipped policy, and
the agents' scripts reject bad files, bad numbers and unwritable outputs before any work."""

from __future__ import annotations

import base64
import io
import json
import os
import pickle
import shutil
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")
torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")
torch.set_num_threads(1)

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from agents import common, compare, train  # noqa: E402
from agents.common import PolicyFileError, UntrustedPolicyWarning, load_model, pickle_globals, read_model_file  # noqa: E402

SHIPPED = ROOT / "agents" / "policies" / "ppo-drop-residual"
ENV = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")


class Payload:
    """Unpickling this writes a marker file (what a malicious policy file would do)."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (exec, (f"open({self.marker!r}, 'w').write('pwned')",))


def payloads(marker: Path) -> dict[str, bytes]:
    """The same payload in several encodings: GLOBAL (protocol 0), STACK_GLOBAL (protocol 4) and
    STACK_GLOBAL whose module/name strings are memo references (BINGET)."""
    p = Payload(marker)
    return {"proto0": pickle.dumps(p, protocol=0), "proto4": pickle.dumps(p, protocol=4),
            "memo": pickle.dumps(["builtins", "exec", p], protocol=4)}


def copy_policy(dst: Path, *, data: dict | None = None, members: dict[str, bytes] | None = None, keep=None) -> Path:
    """A copy of the shipped policy folder (model.zip + run.json) with `data` and/or zip members replaced."""
    dst.mkdir(parents=True, exist_ok=True)
    shutil.copy(SHIPPED / "run.json", dst / "run.json")
    with zipfile.ZipFile(SHIPPED / "model.zip") as src, zipfile.ZipFile(dst / "model.zip", "w") as out:
        for name in src.namelist():
            if keep is not None and name not in keep:
                continue
            blob = src.read(name)
            if name == "data" and data is not None:
                blob = json.dumps(data).encode()
            if members and name in members:
                blob = members.pop(name)
            out.writestr(name, blob)
        for name, blob in (members or {}).items():
            out.writestr(name, blob)
    return dst / "model.zip"


def shipped_data() -> dict:
    with zipfile.ZipFile(SHIPPED / "model.zip") as z:
        return json.loads(z.read("data"))


def sb3_old_loader(path: Path):
    """The loader agents/common.py used before the fix (PPO.load with custom_objects)."""
    from stable_baselines3 import PPO

    safe = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0, "clip_range": lambda _: 0.0,
            "clip_range_vf": None, "exploration_schedule": lambda _: 0.0}
    return PPO.load(path, device="cpu", custom_objects=safe, print_system_info=False)


# ----------------------------------------------------------------------------- the shipped policy


def test_shipped_policy_loads_without_warning_and_acts_like_sb3s_loader():
    with warnings.catch_warnings():
        warnings.simplefilter("error", UntrustedPolicyWarning)
        policy = load_model(SHIPPED / "model.zip")
    reference = sb3_old_loader(SHIPPED / "model.zip")
    rng = np.random.default_rng(16)
    obs = np.concatenate([rng.uniform(-10, 10, (32, 21)), rng.normal(0, 0.5, (32, 21)), np.zeros((1, 21))]).astype(np.float32)
    # ... and real observations from the comparison env.
    from rotor_gym.envs import RotorDropVectorEnv

    venv = RotorDropVectorEnv(num_envs=2, action_mode="residual")
    real, _ = venv.reset(seed=[1, 2])
    obs = np.concatenate([obs, real.astype(np.float32)])
    new, _ = policy.predict(obs, deterministic=True)
    old, _ = reference.predict(obs, deterministic=True)
    assert new.shape == (len(obs), 6)
    np.testing.assert_array_equal(new, old)
    # The weights are the same tensors, and nothing else of the file was needed.
    for key, value in reference.policy.state_dict().items():
        assert torch.equal(policy.state_dict()[key], value), key


def test_compare_parses_the_shipped_policy_with_its_action_mode():
    (lqr, learned) = compare.parse_policies(f"lqr,{SHIPPED / 'model.zip'}")
    assert (lqr.name, learned.name, learned.action_mode) == ("lqr", "ppo-drop-residual", "residual")


# ----------------------------------------------------------------------------- malicious files


@pytest.mark.parametrize("encoding", ["proto0", "proto4", "memo"])
@pytest.mark.parametrize("where", ["extra_key", "observation_space", "policy_class", "lr_schedule"])
def test_pickle_payload_in_data_is_refused_and_never_runs(tmp_path, where, encoding):
    marker = tmp_path / "marker"
    payload = payloads(marker)[encoding]
    # The payload is live: unpickling it writes the marker.
    proof = tmp_path / "proof"
    pickle.loads(payloads(proof)[encoding])
    assert proof.read_text() == "pwned"

    data = shipped_data()
    serialized = base64.b64encode(payload).decode()
    if where == "extra_key":
        data["evil"] = {":type:": "<class 'int'>", ":serialized:": serialized}
    else:
        data[where][":serialized:"] = serialized  # readable fields kept: only the pickle is evil
    path = copy_policy(tmp_path / "evil", data=data)
    with pytest.warns(UntrustedPolicyWarning):
        with pytest.raises(PolicyFileError) as info:
            load_model(path)
    message = str(info.value)
    assert "refused" in message and ("evil" if where == "extra_key" else where) in message, message
    assert "nothing from the file was unpickled" in message
    if where != "extra_key":
        assert "builtins.exec" in message, message
    assert not marker.exists()


def test_old_loader_ran_the_payload(tmp_path):
    """Why: SB3's loader with the old custom_objects executes a payload under an extra key and
    under observation_space (the regression the tests above guard against)."""
    for where in ("evil", "observation_space"):
        marker = tmp_path / f"marker-{where}"
        data = shipped_data()
        serialized = base64.b64encode(payloads(marker)["proto4"]).decode()
        if where == "evil":
            data["evil"] = {":type:": "<class 'int'>", ":serialized:": serialized}
        else:
            data[where][":serialized:"] = serialized
        path = copy_policy(tmp_path / where, data=data)
        try:
            sb3_old_loader(path)
        except Exception:
            pass
        assert marker.read_text() == "pwned", where


def test_compare_refuses_an_evil_policy_with_a_clear_error(tmp_path):
    marker = tmp_path / "marker"
    data = shipped_data()
    data["evil"] = {":type:": "<class 'int'>", ":serialized:": base64.b64encode(payloads(marker)["proto4"]).decode()}
    data["observation_space"][":serialized:"] = base64.b64encode(payloads(marker)["proto0"]).decode()
    path = copy_policy(tmp_path / "evil", data=data)
    done = subprocess.run([sys.executable, str(ROOT / "agents" / "compare.py"), "--policies", str(path), "--scenarios",
                           "quick", "--limit", "1"], capture_output=True, text=True, cwd=tmp_path, env=ENV, timeout=300)
    assert done.returncode == 2, done.stderr
    assert "refused" in done.stderr and "Traceback" not in done.stderr
    assert "outside" in done.stderr  # the untrusted-location warning
    assert "comparison" not in done.stdout
    assert not marker.exists()


def test_weights_with_a_pickle_payload_are_refused(tmp_path):
    marker = tmp_path / "marker"
    buf = io.BytesIO()
    torch.save({"w": torch.zeros(2), "evil": Payload(marker)}, buf)
    path = copy_policy(tmp_path / "evil", members={"policy.pth": buf.getvalue()})
    with pytest.warns(UntrustedPolicyWarning), pytest.raises(PolicyFileError, match="policy.pth"):
        read_model_file(path)
    assert not marker.exists()


@pytest.mark.parametrize("change", ["features_extractor", "activation", "policy_name", "algo"])
def test_constructor_arguments_only_from_plain_values(tmp_path, change):
    data = shipped_data()
    record = json.loads((SHIPPED / "run.json").read_text())
    if change == "features_extractor":
        data["policy_kwargs"]["features_extractor_class"] = "<class 'os.system'>"
    elif change == "activation":
        data["policy_kwargs"]["activation_fn"] = "<class 'builtins.exec'>"
    elif change == "policy_name":
        record["hyperparameters"]["policy"] = "mymodule.Evil"
    else:
        record["algo"] = "a2c"
    path = copy_policy(tmp_path / "p", data=data)
    (tmp_path / "p" / "run.json").write_text(json.dumps(record))
    with pytest.warns(UntrustedPolicyWarning), pytest.raises(PolicyFileError):
        read_model_file(path)


def test_pickle_scanner_names_every_import():
    import gymnasium as gym

    box = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
    for protocol in range(0, pickle.HIGHEST_PROTOCOL + 1):
        found = pickle_globals(pickle.dumps(Payload(Path("/nonexistent")), protocol=protocol))
        assert ("builtins", "exec") in found, (protocol, found)
        assert ("gymnasium.spaces.box", "Box") in pickle_globals(pickle.dumps(box, protocol=protocol))
    assert pickle_globals(pickle.dumps({"a": [1, 2.0, "x"]})) == set()
    # STACK_GLOBAL whose name is not a string constant cannot be checked: refused.
    odd = b"\x80\x04K\x01K\x02\x93."  # PROTO 4, BININT1 1, BININT1 2, STACK_GLOBAL, STOP
    with pytest.raises(ValueError, match="not a constant"):
        pickle_globals(odd)


# ----------------------------------------------------------------------------- not an SB3 file


@pytest.mark.parametrize("kind", ["text", "empty-zip", "no-weights", "bad-json", "folder"])
def test_non_sb3_files_give_a_clear_error(tmp_path, kind):
    folder = tmp_path / "p"
    folder.mkdir()
    shutil.copy(SHIPPED / "run.json", folder / "run.json")
    path = folder / "model.zip"
    if kind == "text":
        path.write_text("not a zip\n")
    elif kind == "empty-zip":
        with zipfile.ZipFile(path, "w") as z:
            z.writestr("readme.txt", "hello")
    elif kind == "no-weights":
        copy_policy(folder, keep={"data"})
    elif kind == "bad-json":
        copy_policy(folder, members={"data": b"{not json"})
    else:
        path.mkdir()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UntrustedPolicyWarning)
        with pytest.raises(PolicyFileError) as info:
            read_model_file(path)
    assert str(path) in str(info.value)
    assert ("not an SB3 model file" in str(info.value)) or kind == "folder", str(info.value)


def test_compare_on_a_non_sb3_zip_exits_2_without_traceback(tmp_path):
    folder = tmp_path / "p"
    folder.mkdir()
    shutil.copy(SHIPPED / "run.json", folder / "run.json")
    with zipfile.ZipFile(folder / "model.zip", "w") as z:
        z.writestr("hello.txt", "hi")
    done = subprocess.run([sys.executable, str(ROOT / "agents" / "compare.py"), "--policies", str(folder / "model.zip"),
                           "--limit", "1"], capture_output=True, text=True, cwd=tmp_path, env=ENV, timeout=300)
    assert done.returncode == 2
    assert "not an SB3 model file" in done.stderr and "Traceback" not in done.stderr


def test_copy_outside_the_policies_folder_warns_but_loads(tmp_path):
    path = copy_policy(tmp_path / "copy")
    with pytest.warns(UntrustedPolicyWarning, match="outside"):
        policy = load_model(path)
    assert policy.predict(np.zeros(21, np.float32), deterministic=True)[0].shape == (6,)


# ----------------------------------------------------------------------------- compare.py / train.py arguments


@pytest.mark.parametrize("argv", [
    ["--json", "/dev/full"],
    ["--json", "{tmp}"],
    ["--json", "{file}/out.json"],
    ["--plots", "{file}"],
    ["--plots", "{file}/plots"],
    ["--limit", "0"],
    ["--orbit-scenario", "1"],
    ["--orbit-scenario", "-1"],
    ["--policies", "lqr,{tmp}/missing.zip"],
])
def test_compare_checks_outputs_and_numbers_before_the_run(tmp_path, monkeypatch, capsys, argv):
    (tmp_path / "file").write_text("x")
    argv = [a.format(tmp=tmp_path, file=tmp_path / "file") for a in argv]

    def no_run(*a, **k):
        raise AssertionError("the suite ran before the arguments were checked")

    monkeypatch.setattr(compare, "compare", no_run)
    with pytest.raises(SystemExit) as info:
        compare.main(["--policies", "lqr", "--limit", "1", *argv])
    assert info.value.code == 2
    err = capsys.readouterr().err
    option = next(a for a in argv if a.startswith("--"))
    assert f"{option}" in err and "Traceback" not in err, err


@pytest.mark.parametrize("argv, option", [
    (["--eval-freq", "-5"], "--eval-freq"),
    (["--eval-freq", "0"], "--eval-freq"),
    (["--eval-episodes", "0"], "--eval-episodes"),
    (["--torch-threads", "0"], "--torch-threads"),
    (["--n-envs", "0"], "--n-envs"),
    (["--n-envs", "501"], "--n-envs"),
    (["--timesteps", "0"], "--timesteps"),
    (["--seed", "-1"], "--seed"),
    (["--out", "{file}"], "--out"),
])
def test_train_rejects_bad_numbers_and_outputs_before_training(tmp_path, capsys, argv, option):
    (tmp_path / "file").write_text("x")
    argv = [a.format(file=tmp_path / "file") for a in argv]
    with pytest.raises(SystemExit) as info:
        train.parse_args(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert option in err, err
    assert "expected" in err, err
    assert train.parse_args(["--eval-freq", "1"]).eval_freq == 1
