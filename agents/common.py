"""Shared by train.py and compare.py: seed ranges, hyperparameter files, algorithm registry and
the safe loading of SB3 model files.

Seeds: training uses env seeds below ``TRAIN_SEED_LIMIT`` (run seed s -> envs s*1000 + i, its
evaluation callback s*1000 + 500 + i); the comparison suite uses seeds from ``EVAL_SEED_BASE``
on. The two ranges are disjoint, which both scripts assert.

Security — loading a policy file. An SB3 ``.zip`` holds a ``data`` JSON whose non-JSON entries
(``observation_space``, ``action_space``, ``policy_class``, ``policy_kwargs``, schedules, buffers,
...) are cloudpickles under ``":serialized:"``, plus ``.pth`` tensors. ``PPO.load`` unpickles every
``data`` entry that is not in ``custom_objects`` — including any extra key an attacker adds — so
passing ``custom_objects`` does *not* make ``PPO.load`` safe (it never covered the spaces,
``policy_class`` or unknown keys). :func:`load_model` therefore does not call ``PPO.load`` and
never unpickles anything from ``data``:

- the zip is read with :mod:`zipfile` and ``data`` with :func:`json.loads`;
- every ``":serialized:"`` entry must be on :data:`SERIALIZED_ALLOWED` and is *not* unpickled:
  its pickle is only read opcode by opcode (:func:`pickle_globals`, :mod:`pickletools`, which
  executes and imports nothing) and the file is refused if it would import anything outside
  that entry's expected classes (e.g. ``builtins.exec``, ``os.system``);
- the spaces come from the environment, the policy class from the algorithm named in
  ``run.json`` (``MlpPolicy`` only), the policy's constructor arguments only from the plain
  JSON fields of ``policy_kwargs`` (activation function by name from a fixed table);
- the weights come from ``policy.pth`` with ``torch.load(weights_only=True)`` (PyTorch's
  restricted unpickler: tensors and plain containers only; needs torch >= 2.6, which fixed
  CVE-2025-32434), loaded with ``load_state_dict(strict=True)``. ``policy.optimizer.pth`` and
  ``pytorch_variables.pth`` are not read.

What this does not protect against: a bug in PyTorch's restricted unpickler, or a
policy that is harmless to load but controls the rotor badly — the weights are whatever the file
says. Files outside ``agents/policies/`` get an :class:`UntrustedPolicyWarning`.
"""

from __future__ import annotations

import base64
import binascii
import io
import json
import pickletools
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

#: The agents train, compare and publish on RotorDrop-v0 deliberately (the published results'
#: version; docs/environments.md, "Versions"): Gymnasium's note that v1 exists is not news here.
#: (After importing gymnasium, whose own "once" filter would otherwise be in front of this one.)
import gymnasium  # noqa: E402,F401
warnings.filterwarnings("ignore", message=".*RotorDrop-v0 is out of date", category=DeprecationWarning)

AGENTS_DIR = Path(__file__).resolve().parent
HYPERPARAMS_DIR = AGENTS_DIR / "hyperparams"
POLICIES_DIR = AGENTS_DIR / "policies"

TRAIN_SEED_LIMIT = 1_000_000
EVAL_SEED_BASE = 1_000_000_000
MAX_RUN_SEED = 999
ENVS_PER_RUN_SEED = 1000

ALGOS = ("ppo", "sac", "td3")


def train_seed_base(seed: int) -> int:
    if not (0 <= seed <= MAX_RUN_SEED):
        raise ValueError(f"--seed: expected an integer in [0, {MAX_RUN_SEED}], got {seed}")
    return seed * ENVS_PER_RUN_SEED


def assert_disjoint(train_seeds: range | list[int], eval_seeds: range | list[int]) -> None:
    """Training and evaluation seeds must not overlap (so evaluation scenarios are unseen)."""
    if max(train_seeds) >= TRAIN_SEED_LIMIT or min(eval_seeds) < TRAIN_SEED_LIMIT:
        raise AssertionError(f"seed ranges overlap: training {min(train_seeds)}..{max(train_seeds)}, "
                             f"evaluation {min(eval_seeds)}..{max(eval_seeds)} (limit {TRAIN_SEED_LIMIT})")


def load_hyperparams(algo: str, env_id: str) -> dict[str, Any]:
    """``agents/hyperparams/<algo>.yml`` entry for ``env_id`` (yaml.safe_load: plain data only)."""
    path = HYPERPARAMS_DIR / f"{algo}.yml"
    table = yaml.safe_load(path.read_text())
    if not isinstance(table, dict) or env_id not in table:
        raise ValueError(f"{path}: expected an entry for env id {env_id!r}, found {sorted(table or {})}")
    return dict(table[env_id])


def algo_class(algo: str) -> Any:
    import stable_baselines3 as sb3

    if algo not in ALGOS:
        raise ValueError(f"--algo: expected one of {ALGOS}, got {algo!r}")
    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]


class PolicyFileError(ValueError):
    """A policy file that is not a loadable SB3 model written by train.py, or that is refused."""


class UntrustedPolicyWarning(UserWarning):
    """A policy file loaded from outside ``agents/policies/``."""


#: Serialized (pickled) ``data`` entries a train.py model may contain, each with the globals its
#: pickle may import (module, name). None of them is ever unpickled; they are only scanned.
_NUMPY = {("numpy", "dtype"), ("numpy", "ndarray"), ("numpy", "float32"), ("numpy", "float64"),
          ("numpy._core.numeric", "_frombuffer"), ("numpy._core.multiarray", "_reconstruct"),
          ("numpy._core.multiarray", "scalar")}
_NUMPY |= {("numpy.core" + m[len("numpy._core"):], n) for m, n in _NUMPY if m.startswith("numpy._core")}
_RNG = {("numpy.random._pickle", "__generator_ctor"), ("numpy.random._pickle", "__bit_generator_ctor"),
        ("numpy.random._pickle", "__randomstate_ctor"), ("numpy.random._pcg64", "PCG64"),
        ("numpy.random._mt19937", "MT19937"), ("numpy.random.bit_generator", "SeedSequence"),
        ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence")}
_SPACE = {("gymnasium.spaces.box", "Box")} | _NUMPY | _RNG
_SCHEDULE = {("stable_baselines3.common.utils", n) for n in ("ConstantSchedule", "FloatSchedule", "LinearSchedule")}
_ACTIVATIONS = {"Tanh", "ReLU", "ELU"}
SERIALIZED_ALLOWED: dict[str, set[tuple[str, str]]] = {
    "observation_space": _SPACE,
    "action_space": _SPACE,
    "policy_class": set(),  # the algorithm's MlpPolicy class only (checked in read_model_file)
    "policy_kwargs": {("torch.nn.modules.activation", n) for n in _ACTIVATIONS},
    "lr_schedule": _SCHEDULE, "clip_range": _SCHEDULE, "clip_range_vf": _SCHEDULE, "exploration_schedule": _SCHEDULE,
    "_last_obs": _NUMPY, "_last_episode_starts": _NUMPY, "_last_original_obs": _NUMPY,
    "ep_info_buffer": {("collections", "deque")} | _NUMPY, "ep_success_buffer": {("collections", "deque")} | _NUMPY,
    "rollout_buffer_class": {("stable_baselines3.common.buffers", "RolloutBuffer")},
    "replay_buffer_class": {("stable_baselines3.common.buffers", "ReplayBuffer")},
    "train_freq": {("stable_baselines3.common.type_aliases", "TrainFreq"),
                   ("stable_baselines3.common.type_aliases", "TrainFrequencyUnit")},
    "action_noise": {("stable_baselines3.common.noise", n) for n in
                     ("NormalActionNoise", "OrnsteinUhlenbeckActionNoise", "VectorizedActionNoise")} | _NUMPY,
}
#: policy_kwargs keys rebuilt from plain JSON (anything else, e.g. a features extractor class, is refused).
_POLICY_KWARGS_PLAIN = {"net_arch": (list, dict), "log_std_init": (int, float), "use_sde": bool, "ortho_init": bool,
                        "full_std": bool, "use_expln": bool, "squash_output": bool, "n_critics": int,
                        "share_features_extractor": bool, "normalize_images": bool, "clip_mean": (int, float)}
#: Size limits of the zip members read (bytes): refuses zip bombs before inflating them.
MAX_DATA_BYTES = 64 << 20
MAX_WEIGHTS_BYTES = 1 << 30
_STR_OPS = {"SHORT_BINUNICODE", "BINUNICODE", "BINUNICODE8", "UNICODE", "STRING", "BINSTRING", "SHORT_BINSTRING"}


def pickle_globals(blob: bytes) -> set[tuple[str, str]]:
    """The (module, name) of every global a pickle would import, read statically with
    :func:`pickletools.genops` and a symbolic stack (nothing is executed or imported). Raises
    ValueError when a global's name is not a string constant of the pickle (cannot be decided
    statically) or for the copyreg extension opcodes."""
    import _compat_pickle

    mark, unknown = object(), object()
    stack: list[Any] = []
    memo: dict[int, Any] = {}
    found: set[tuple[str, str]] = set()
    proto = 0

    def add(module: str, attr: str) -> None:
        # As pickle.Unpickler.find_class: Python 2 names are mapped for protocols < 3.
        if proto < 3:
            if (module, attr) in _compat_pickle.NAME_MAPPING:
                module, attr = _compat_pickle.NAME_MAPPING[(module, attr)]
            elif module in _compat_pickle.IMPORT_MAPPING:
                module = _compat_pickle.IMPORT_MAPPING[module]
        found.add((module, attr))

    for op, arg, _ in pickletools.genops(blob):
        name = op.name
        if name == "PROTO":
            proto = int(arg)
        if name in ("GLOBAL", "INST"):
            module, _, attr = str(arg).partition(" ")
            add(module, attr)
        elif name in ("EXT1", "EXT2", "EXT4"):
            raise ValueError("uses the copyreg extension registry (a global that cannot be named statically)")
        if name == "STACK_GLOBAL":
            if len(stack) < 2 or not all(isinstance(x, str) for x in stack[-2:]):
                raise ValueError("imports a global whose name is not a constant")
            attr, module = stack.pop(), stack.pop()
            add(module, attr)
            stack.append(unknown)
            continue
        if name in _STR_OPS:
            stack.append(arg if isinstance(arg, str) else unknown)
            continue
        if name in ("PUT", "BINPUT", "LONG_BINPUT", "MEMOIZE"):
            if not stack:
                raise ValueError("malformed pickle (memoizes an empty stack)")
            memo[len(memo) if name == "MEMOIZE" else arg] = stack[-1]
            continue
        if name in ("GET", "BINGET", "LONG_BINGET"):
            if arg not in memo:
                raise ValueError("malformed pickle (reads an unset memo entry)")
            stack.append(memo[arg])
            continue
        before = op.stack_before
        if pickletools.markobject in before or (name == "POP" and stack and stack[-1] is mark):
            if mark not in stack:
                raise ValueError("malformed pickle (no mark)")
            while stack.pop() is not mark:
                pass
            below = before.index(pickletools.markobject) if pickletools.markobject in before else 0
            if len(stack) < below:
                raise ValueError("malformed pickle (stack underflow)")
            del stack[len(stack) - below:]
        else:
            if len(stack) < len(before):
                raise ValueError("malformed pickle (stack underflow)")
            del stack[len(stack) - len(before):]
        stack.extend(mark if x is pickletools.markobject else unknown for x in op.stack_after)
    return found


@dataclass(frozen=True)
class ModelFile:
    """The checked contents of a train.py model zip (nothing unpickled): see :func:`read_model_file`."""

    path: Path
    algo: str
    record: dict[str, Any]
    data: dict[str, Any]
    """The plain JSON entries of ``data`` (serialized entries left out)."""
    policy_kwargs: dict[str, Any]
    state_dict: dict[str, Any]
    obs_shape: tuple[int, ...] | None
    action_shape: tuple[int, ...] | None


def _space_shape(path: Path, key: str, entry: dict[str, Any]) -> tuple[int, ...] | None:
    if entry.get(":type:") != "<class 'gymnasium.spaces.box.Box'>":
        raise PolicyFileError(f"{path}: data entry {key!r}: expected a gymnasium Box, got {entry.get(':type:')!r}")
    shape = entry.get("_shape")
    if shape is None:
        return None
    if not (isinstance(shape, list) and all(isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in shape)):
        raise PolicyFileError(f"{path}: data entry {key!r}: expected '_shape' as a list of positive integers, got {shape!r}")
    return tuple(shape)


def _plain_policy_kwargs(path: Path, entry: Any) -> dict[str, Any]:
    import torch.nn as nn

    if entry is None:
        return {}
    if not isinstance(entry, dict):
        raise PolicyFileError(f"{path}: data entry 'policy_kwargs': expected a dict, got {type(entry).__name__}")
    out: dict[str, Any] = {}
    for key, value in entry.items():
        if key in (":type:", ":serialized:"):
            continue
        if key == "activation_fn":
            names = {f"<class 'torch.nn.modules.activation.{n}'>": n for n in _ACTIVATIONS}
            if value not in names:
                raise PolicyFileError(f"{path}: policy_kwargs.activation_fn: expected one of "
                                      f"{sorted(names)}, got {value!r}")
            out[key] = getattr(nn, names[value])
        elif key in _POLICY_KWARGS_PLAIN and isinstance(value, _POLICY_KWARGS_PLAIN[key]):
            out[key] = value
        else:
            raise PolicyFileError(f"{path}: policy_kwargs.{key} = {value!r} is not supported by the safe loader "
                                  f"(expected plain values of {sorted(_POLICY_KWARGS_PLAIN) + ['activation_fn']})")
    return out


def _read_member(path: Path, archive: zipfile.ZipFile, name: str, limit: int) -> bytes:
    try:
        info = archive.getinfo(name)
    except KeyError:
        raise PolicyFileError(f"{path}: not an SB3 model file (the zip has no {name!r}; it has "
                              f"{sorted(archive.namelist())[:10]})") from None
    if info.file_size > limit:
        raise PolicyFileError(f"{path}: zip member {name!r} is {info.file_size} bytes, more than the limit of {limit}")
    return archive.read(name)


def _algo_for(path: Path, record: dict[str, Any] | None) -> str:
    if record is not None:
        algo = record.get("algo")
        if algo not in ALGOS:
            raise PolicyFileError(f"{path}: run.json 'algo': expected one of {ALGOS}, got {algo!r}")
        return algo
    algo = next((a for a in ALGOS if a in path.name.lower()), None)
    if algo is None:
        raise PolicyFileError(f"{path}: cannot tell the algorithm (no run.json next to it, no ppo/sac/td3 in the name)")
    return algo


def read_model_file(path: str | Path) -> ModelFile:
    """Reads and checks a model zip without unpickling anything from ``data`` (see the module
    docstring); the weights are read with ``torch.load(weights_only=True)``. Raises
    :class:`PolicyFileError` (a ValueError) with the file and the reason; warns with
    :class:`UntrustedPolicyWarning` for files outside ``agents/policies/``."""
    import torch

    path = Path(path)
    if tuple(int(x) for x in torch.__version__.split("+")[0].split(".")[:2]) < (2, 6):
        raise PolicyFileError(f"{path}: loading policies needs torch >= 2.6 (torch.load(weights_only=True) is "
                              f"unsafe before it, CVE-2025-32434); installed {torch.__version__}")
    if not path.is_file():
        raise PolicyFileError(f"{path}: expected an SB3 model .zip file, got {'a directory' if path.is_dir() else 'no such file'}")
    try:
        inside = path.resolve().is_relative_to(POLICIES_DIR.resolve())
    except OSError:
        inside = False
    if not inside:
        warnings.warn(f"{path} is outside {POLICIES_DIR}: loaded without unpickling its data (weights through "
                      "torch.load(weights_only=True)), but its controller is whatever the file says — check where "
                      "it comes from", UntrustedPolicyWarning, stacklevel=2)
    record_path = path.with_name("run.json")
    record = None
    if record_path.is_file():
        try:
            record = json.loads(record_path.read_text())
        except (ValueError, UnicodeDecodeError) as e:
            raise PolicyFileError(f"{record_path}: not valid JSON ({e})") from None
        if not isinstance(record, dict):
            raise PolicyFileError(f"{record_path}: expected a JSON object, got {type(record).__name__}")
    algo = _algo_for(path, record)
    hyper = (record or {}).get("hyperparameters") or {}
    policy_name = hyper.get("policy", "MlpPolicy") if isinstance(hyper, dict) else None
    if policy_name != "MlpPolicy":
        raise PolicyFileError(f"{path}: run.json hyperparameters.policy: expected 'MlpPolicy', got {policy_name!r}")
    expected_class = algo_class(algo).policy_aliases["MlpPolicy"]

    try:
        archive = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as e:
        raise PolicyFileError(f"{path}: not an SB3 model file (not a readable zip archive: {e})") from None
    with archive:
        raw = _read_member(path, archive, "data", MAX_DATA_BYTES)
        weights = _read_member(path, archive, "policy.pth", MAX_WEIGHTS_BYTES)
    try:
        data = json.loads(raw.decode("utf-8"))
    except (ValueError, UnicodeDecodeError) as e:
        raise PolicyFileError(f"{path}: not an SB3 model file ('data' is not JSON: {e})") from None
    if not isinstance(data, dict):
        raise PolicyFileError(f"{path}: not an SB3 model file ('data' is a JSON {type(data).__name__}, expected an object)")

    plain: dict[str, Any] = {}
    for key, entry in data.items():
        if not (isinstance(entry, dict) and ":serialized:" in entry):
            plain[key] = entry
            continue
        if key not in SERIALIZED_ALLOWED:
            raise PolicyFileError(f"{path}: refused: data entry {key!r} is a pickled object (':serialized:') that is "
                                  f"not on the allow-list of a train.py model ({sorted(SERIALIZED_ALLOWED)}); nothing "
                                  "from the file was unpickled")
        allowed = {(expected_class.__module__, expected_class.__qualname__)} if key == "policy_class" else SERIALIZED_ALLOWED[key]
        try:
            blob = base64.b64decode(str(entry[":serialized:"]).encode(), validate=True)
            imports = pickle_globals(blob)
        except (ValueError, binascii.Error) as e:
            raise PolicyFileError(f"{path}: refused: data entry {key!r}: its pickle cannot be checked ({e}); nothing "
                                  "from the file was unpickled") from None
        bad = sorted(imports - allowed)
        if bad:
            expected = (", ".join(sorted(f"{m}.{n}" for m, n in allowed)) if len(allowed) <= 3 else
                        f"the classes listed for it in agents.common.SERIALIZED_ALLOWED")
            raise PolicyFileError(f"{path}: refused: data entry {key!r} is a pickle that would import "
                                  f"{', '.join(f'{m}.{n}' for m, n in bad)} (expected only {expected}); nothing from "
                                  "the file was unpickled")
    obs = data.get("observation_space")
    act = data.get("action_space")
    obs_shape = _space_shape(path, "observation_space", obs) if isinstance(obs, dict) else None
    act_shape = _space_shape(path, "action_space", act) if isinstance(act, dict) else None
    policy_kwargs = _plain_policy_kwargs(path, data.get("policy_kwargs"))

    try:
        state = torch.load(io.BytesIO(weights), map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises UnpicklingError, RuntimeError, ... on bad or refused content
        raise PolicyFileError(f"{path}: refused: policy.pth is not a plain tensor state dict "
                              f"(torch.load(weights_only=True): {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''})") from None
    if not (isinstance(state, dict) and all(isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in state.items())):
        raise PolicyFileError(f"{path}: policy.pth: expected a dict of named tensors, got {type(state).__name__}")
    return ModelFile(path, algo, record or {}, plain, policy_kwargs, state, obs_shape, act_shape)


def build_policy(model: ModelFile, observation_space: Any, action_space: Any) -> Any:
    """The SB3 policy (``MlpPolicy`` of the file's algorithm) on the env's spaces, with the file's
    weights (``load_state_dict(strict=True)``), in evaluation mode on the CPU."""
    import torch

    for what, shape, space in (("observation", model.obs_shape, observation_space), ("action", model.action_shape, action_space)):
        if shape is not None and tuple(space.shape) != shape:
            raise PolicyFileError(f"{model.path}: trained with {what} shape {shape}, the environment's is {tuple(space.shape)}")
    cls = algo_class(model.algo).policy_aliases["MlpPolicy"]
    kwargs = dict(model.policy_kwargs)
    if model.algo == "ppo":
        use_sde = model.data.get("use_sde", False)
        if not isinstance(use_sde, bool):
            raise PolicyFileError(f"{model.path}: data 'use_sde': expected true/false, got {use_sde!r}")
        kwargs["use_sde"] = use_sde
    try:
        policy = cls(observation_space, action_space, lambda _: 0.0, **kwargs)
        policy.load_state_dict(model.state_dict, strict=True)
    except (TypeError, ValueError, RuntimeError) as e:
        raise PolicyFileError(f"{model.path}: the weights do not fit a {model.algo.upper()} MlpPolicy with "
                              f"{kwargs} ({type(e).__name__}: {str(e).splitlines()[0]})") from None
    policy = policy.to(torch.device("cpu"))
    policy.set_training_mode(False)
    return policy


def env_spaces(record: dict[str, Any]) -> tuple[Any, Any]:
    """Observation and action spaces of the env a run record was trained on (env id, action
    mode and ``privileged_obs`` from ``run.json``; the default rotor)."""
    import gymnasium as gym

    import rotor_gym  # noqa: F401  (registers the env ids)

    env_id = record.get("env_id", "RotorDrop-v0")
    if env_id not in ("RotorDrop-v0", "RotorDrop-v1", "RotorLevitate-v0"):
        raise PolicyFileError(f"run.json 'env_id': expected 'RotorDrop-v0', 'RotorDrop-v1' or 'RotorLevitate-v0', got {env_id!r}")
    mode = record.get("action_mode", "residual")
    if mode not in ("residual", "direct"):
        raise PolicyFileError(f"run.json 'action_mode': expected 'residual' or 'direct', got {mode!r}")
    privileged = (record.get("env_config") or {}).get("privileged_obs", False) is True
    with warnings.catch_warnings():
        # Only the spaces are needed (equal in every version): not Gymnasium's note that
        # RotorDrop-v0 has a newer version (a caller's "error" filter would raise it).
        warnings.filterwarnings("ignore", message=".*is out of date", category=DeprecationWarning)
        env = gym.make(env_id, action_mode=mode, privileged_obs=privileged)
    try:
        return env.observation_space, env.action_space
    finally:
        env.close()


def load_model(path: str | Path, observation_space: Any = None, action_space: Any = None) -> Any:
    """The SB3 policy stored in a train.py model zip, loaded safely: :func:`read_model_file`
    (no unpickling of ``data``; weights with ``torch.load(weights_only=True)``) then
    :func:`build_policy` on the given spaces, or on the spaces of the env named in the
    ``run.json`` next to the file. Returns the policy (``predict(obs, deterministic=True)`` as
    on an SB3 model), not the algorithm object: it cannot be trained further.
    Shipped policies live in ``agents/policies/<name>/`` (``model.zip`` + ``run.json``)."""
    model = read_model_file(path)
    if observation_space is None or action_space is None:
        obs_space, act_space = env_spaces(model.record)
        observation_space = observation_space or obs_space
        action_space = action_space or act_space
    return build_policy(model, observation_space, action_space)


# --- native learner policies (train.py --library native) ----------------------------------------


def is_native_policy(path: str | Path) -> bool:
    """A native learner's policy: ``model.pt`` (tensor state dict) with ``policy.json`` beside it."""
    return Path(path).suffix == ".pt"


def load_policy(path: str | Path, observation_space: Any = None, action_space: Any = None) -> Any:
    """Any train.py policy, loaded without unpickling: an SB3 ``model.zip`` through
    :func:`load_model`, or a native ``model.pt`` + ``policy.json`` through
    :func:`agents.learners.policy_file.load` (``torch.load(weights_only=True)``, a plain
    ``nn.Sequential`` rebuilt from the JSON, ``load_state_dict(strict=True)``). Spaces default
    to those of the env in the ``run.json`` next to the file. Returns an object with
    ``predict(obs, deterministic=True)`` and ``observation_space``. Files outside
    ``agents/policies/`` get an :class:`UntrustedPolicyWarning`."""
    path = Path(path)
    if not is_native_policy(path):
        return load_model(path, observation_space, action_space)
    from agents.learners import policy_file

    try:
        inside = path.resolve().is_relative_to(POLICIES_DIR.resolve())
    except OSError:
        inside = False
    if not inside:
        warnings.warn(f"{path} is outside {POLICIES_DIR}: loaded without unpickling (weights through "
                      "torch.load(weights_only=True)), but its controller is whatever the file says — check where "
                      "it comes from", UntrustedPolicyWarning, stacklevel=2)
    if observation_space is None or action_space is None:
        record_path = path.with_name("run.json")
        record: dict[str, Any] = {}
        if record_path.is_file():
            try:
                record = json.loads(record_path.read_text())
            except (ValueError, UnicodeDecodeError) as e:
                raise PolicyFileError(f"{record_path}: not valid JSON ({e})") from None
        obs_space, act_space = env_spaces(record if isinstance(record, dict) else {})
        observation_space = observation_space or obs_space
        action_space = action_space or act_space
    try:
        return policy_file.load(path, observation_space, action_space)
    except policy_file.NativePolicyError as e:
        raise PolicyFileError(str(e)) from None
