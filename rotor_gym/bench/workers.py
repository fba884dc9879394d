"""Fresh-interpreter workers: each timing runs in its own process with its thread count fixed.

A worker script reads a JSON spec from argv[1] and prints one JSON document as its last stdout line."""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
from typing import Any

_THREAD_VARIABLES = ("RAYON_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def run_worker(script: str, spec: dict[str, Any], threads: int = 1) -> Any:
    """Runs a worker script in a fresh interpreter with ``threads`` rayon and BLAS threads."""
    env = {**os.environ, **{name: str(threads) for name in _THREAD_VARIABLES}}
    proc = subprocess.run([sys.executable, "-c", script, json.dumps(spec)], capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        raise RuntimeError(f"bench worker failed (exit {proc.returncode}, spec {spec}):\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def median(values: list[float]) -> float:
    return float(statistics.median(values))
