"""Dropdown cases as Ray tasks across a cluster (``rotor-gym sweep --ray [ADDRESS]``,
``rotor-gym dropdown --ray``): the same cases, the same per-case function, the same results.

Each case runs in a Ray task as :func:`rotor_gym.dropdown.dropdown_batch` of that one case, with
the LQR designs computed once in the driver (exactly as the local path does) and shipped to the
tasks; a case's result depends on nothing else, so the results — and the CLI's JSON — are
bitwise those of the local sweep. The rotor travels as its preset name or its file's text and
is rebuilt once per worker process.

Threads: a task asks for ``cpus_per_task`` CPUs (default 1) and runs with
``RAYON_NUM_THREADS`` set to that number (rayon ignores ``OMP_NUM_THREADS``; the Rust pool reads
``RAYON_NUM_THREADS`` once, when it starts) and the BLAS/OpenMP pools at 1 thread, through the
task's ``runtime_env``, so a node runs as many single-threaded cases at once as it has CPUs and
never more busy threads than cores. Ray itself is optional: ``pip install 'rotor_gym[ray]'``.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any, Sequence

RAY_HINT = "pip install 'rotor_gym[ray]'"
#: Environment variables of the thread pools a task (or trial, or env runner) must size.
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def ray_available() -> bool:
    import importlib.util

    return importlib.util.find_spec("ray") is not None


def check_address(text: str) -> str:
    """A ``--ray`` ADDRESS: ``auto``, ``local``, ``HOST:PORT`` or ``ray://HOST:PORT`` ("" = none)."""
    import re

    if text in ("", "auto", "local") or re.fullmatch(r"(ray://)?[A-Za-z0-9_.\-\[\]:]+:\d{1,5}", text):
        return text
    import argparse

    raise argparse.ArgumentTypeError(f"expected a Ray address: auto, local, HOST:PORT or ray://HOST:PORT, got {text!r} "
                                     f"(give ROTOR_OR_PRESET before --ray)")


def thread_env(cpus: int, blas_threads: int = 1) -> dict[str, str]:
    """``runtime_env`` variables for a Ray worker that owns ``cpus`` CPUs: the Rust pool gets
    them all, BLAS/OpenMP (and torch's OpenMP) ``blas_threads``."""
    if int(cpus) < 1:
        raise ValueError(f"cpus: expected an integer >= 1, got {cpus!r}")
    env = {"RAYON_NUM_THREADS": str(int(cpus))}
    env.update({v: str(int(blas_threads)) for v in THREAD_VARS})
    return env


def rotor_spec(rotor_or_preset: str | os.PathLike[str]) -> tuple[str, str, str]:
    """What a worker needs to rebuild the rotor: ``("preset", name, name)`` or
    ``("toml", file text, file path)`` (workers need not see the driver's files)."""
    from rotor_gym.rotor import Rotor

    if Rotor.is_preset_name(rotor_or_preset):
        name = os.fspath(rotor_or_preset)
        return ("preset", name, name)
    path = Path(os.fspath(rotor_or_preset))
    return ("toml", path.read_text(), str(path))


_ROTORS: dict[tuple[str, str, str], Any] = {}


def _rotor_from_spec(spec: tuple[str, str, str]) -> Any:
    from rotor_gym.rotor import Rotor

    if spec not in _ROTORS:
        kind, body, source = spec
        _ROTORS[spec] = Rotor.preset(body) if kind == "preset" else Rotor.from_toml_str(body, source)
    return _ROTORS[spec]


def _strip_traces(result: Any) -> Any:
    lev = {k: v for k, v in result.levitation.items() if k != "trace"}
    return dataclasses.replace(result, levitation=lev, drop_trace={})


def run_case(spec: tuple[str, str, str], design: Any, case: dict[str, float], duration: float, drop_at: float,
             model: str, substeps: int | None, effects: dict[str, Any], keep_traces: bool) -> Any:
    """One case, in a worker: :func:`rotor_gym.dropdown.dropdown_batch` of that case alone."""
    from rotor_gym.dropdown import dropdown_batch

    rotor = _rotor_from_spec(spec)
    result = dropdown_batch(rotor, [case], duration=duration, drop_at=drop_at,
                            designs={float(case["speed_hz"]): design}, model=model, substeps=substeps, **effects)[0]
    return result if keep_traces else _strip_traces(result)


class RayConnection:
    """``with RayConnection(address):`` uses the Ray already initialised in this process, or
    connects to ``address`` (None: ``RAY_ADDRESS`` if set, else a new local Ray — never a cluster
    that happens to run here; ``"auto"``: the cluster
    started on this machine with ``ray start``; ``HOST:PORT``; ``ray://HOST:10001``) and shuts
    it down afterwards. Errors name ``option``."""

    def __init__(self, address: str | None = None, option: str = "--ray", num_cpus: int | None = None):
        self.address, self.option, self.num_cpus = address or None, option, num_cpus
        self._owned = False

    def __enter__(self) -> Any:
        if not ray_available():
            raise ImportError(f"{self.option}: Ray is not installed ({RAY_HINT})")
        import ray

        if not ray.is_initialized():
            kwargs: dict[str, Any] = {"log_to_driver": False, "configure_logging": True, "logging_level": "warning"}
            address = self.address
            if address == "local" or (address is None and not os.environ.get("RAY_ADDRESS")):
                # A new Ray of this machine's own: "local", because a bare ray.init() would join
                # any cluster started here with `ray start` (or ray.cluster_utils) instead.
                address = "local"
                kwargs.update(include_dashboard=False, num_cpus=self.num_cpus)
            try:
                ray.init(address=address, **kwargs)
            except Exception as e:  # ConnectionError, ValueError, RuntimeError, ...
                where = self.address or os.environ.get("RAY_ADDRESS") or "a new local Ray instance"
                raise ValueError(f"{self.option} {self.address or ''}".rstrip()
                                 + f": could not connect to {where} ({type(e).__name__}: {e})") from None
            self._owned = True
        return ray

    def __exit__(self, *exc: Any) -> None:
        if self._owned:
            import ray

            ray.shutdown()


def dropdown_batch(rotor_or_preset: str | os.PathLike[str], cases: Sequence[dict[str, float]], *,
                   duration: float = 1.0, drop_at: float = 0.5, address: str | None = None, cpus_per_task: int = 1,
                   designs: dict[float, Any] | None = None, model: str = "reduced", substeps: int | None = None,
                   progress: bool = False, keep_traces: bool = True, rotor: Any = None,
                   **effects: Any) -> list[Any]:
    """:func:`rotor_gym.dropdown.dropdown_batch` with each case a Ray task (results in the order
    of ``cases``, bitwise equal to the local ones). ``rotor_or_preset``: as for ``Rotor.load``
    (the workers rebuild it from the preset name or the file's text; pass the loaded ``rotor``
    too to skip loading it again here). ``keep_traces=False`` drops the recorded traces in the
    worker (the sweep needs only the TDB reports), which keeps the transfers small."""
    from rotor_gym.dropdown import dropdown_batch as local_batch
    from rotor_gym.lqr import design_lqr
    from rotor_gym.rotor import Rotor
    from rotor_gym.simulation import effects_kwargs

    if not isinstance(cpus_per_task, int) or cpus_per_task < 1:
        raise ValueError(f"cpus_per_task: expected an integer >= 1, got {cpus_per_task!r}")
    rotor = rotor if rotor is not None else Rotor.load(rotor_or_preset)
    spec = rotor_spec(rotor_or_preset)
    effects = effects_kwargs(effects)
    # The local function's checks, before any task is sent (it returns at once for no cases).
    local_batch(rotor, [], duration=duration, drop_at=drop_at, model=model, substeps=substeps, **effects)
    designs = dict(designs or {})
    for speed in {float(c["speed_hz"]) for c in cases}:
        if speed not in designs:
            designs[speed] = design_lqr(rotor, speed_hz=speed)
    with RayConnection(address) as ray:
        task = ray.remote(run_case).options(num_cpus=cpus_per_task,
                                            runtime_env={"env_vars": thread_env(cpus_per_task)})
        spec_ref = ray.put(spec)
        design_refs = {s: ray.put(d) for s, d in designs.items()}
        pending = {task.remote(spec_ref, design_refs[float(c["speed_hz"])], dict(c), duration, drop_at, model,
                               substeps, effects, keep_traces): k for k, c in enumerate(cases)}
        out: list[Any] = [None] * len(cases)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(cases), desc="dropdown cases (ray)", unit="case")
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                out[pending.pop(ref)] = ray.get(ref)
                if bar is not None:
                    bar.update(1)
        if bar is not None:
            bar.close()
    return out
