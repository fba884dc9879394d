"""The whole suite: every section not skipped, the targets, the machine and the total wall time."""

from __future__ import annotations

import dataclasses
import os
import time
from typing import Any, Callable

from rotor_gym.bench.drop import drop_section
from rotor_gym.bench.env import env_section
from rotor_gym.bench.flops import flops_section
from rotor_gym.bench.machine import machine_info
from rotor_gym.bench.memory import memory_section
from rotor_gym.bench.modal_scale import modal_section
from rotor_gym.bench.numpy_ratio import numpy_section
from rotor_gym.bench.report import targets
from rotor_gym.bench.rl import rl_section
from rotor_gym.bench.settings import Settings


def run_suite(s: Settings, skip: tuple[str, ...] = (), progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Every section not in ``skip``; returns the JSON document."""
    started = time.perf_counter()
    say = progress or (lambda _msg: None)
    results: dict[str, Any] = {"bench": {"settings": dataclasses.asdict(s), "skipped": list(skip)},
                               "machine": machine_info()}
    sections: list[tuple[str, str, Callable[[], dict[str, Any]]]] = [
        ("env", "env_throughput", lambda: env_section(s)),
        ("drop", "drop_realtime", lambda: drop_section(s)),
        ("numpy", "numpy_crosscheck", lambda: numpy_section(s)),
        ("memory", "memory", lambda: memory_section(s)),
        ("flops", "flops", lambda: flops_section(s, results.get("env_throughput", {}).get("rows"))),
        ("rl", "rl_workloads", lambda: rl_section(s)),
        ("modal", "modal_scale", lambda: modal_section(s)),
    ]
    for name, key, measure in sections:
        if name in skip:
            results[key] = {"skipped": True}
            continue
        say(f"bench: {name} ...")
        t0 = time.perf_counter()
        results[key] = {**measure(), "section_wall_s": time.perf_counter() - t0}
    results["targets"] = targets(results)
    results["machine"]["load_average_end"] = list(os.getloadavg())
    results["total_wall_s"] = time.perf_counter() - started
    return results
