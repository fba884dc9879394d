"""Throughput benchmarks of the environments (``rotor-gym bench``).

Each figure is measured in a fresh subprocess (so ``RAYON_NUM_THREADS`` takes effect) as the
median of ``repeats`` timed windows of at least ``min_time`` seconds, after a warm-up. The
workload: ``RotorDrop-v0`` in residual mode with zero actions — the baseline LQR catching the
rotor, with autoresets at the 300-step limit (so reset cost, including the simulated drop, is
included in the rate).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from typing import Any

_WORKER = r"""
import json, sys, time
import numpy as np, gymnasium as gym, rotor_gym
spec = json.loads(sys.argv[1])
kind, n, repeats, min_time = spec["kind"], spec["num_envs"], spec["repeats"], spec["min_time"]
kwargs = {"action_mode": "residual"}
if kind == "single":
    env = gym.make(spec["env_id"], **kwargs)
    env.reset(seed=0)
    zero = np.zeros(6, np.float32)
    def run(k):
        for _ in range(k):
            _, _, term, trunc, _ = env.step(zero)
            if term or trunc:
                env.reset()
else:
    env = gym.make_vec(spec["env_id"], num_envs=n, **kwargs)
    env.reset(seed=0)
    zero = np.zeros((n, 6), np.float32)
    def run(k):
        for _ in range(k):
            env.step(zero)
run(5)
rates = []
for _ in range(repeats):
    k, elapsed = 0, 0.0
    t0 = time.perf_counter()
    while elapsed < min_time:
        run(10)
        k += 10
        elapsed = time.perf_counter() - t0
    rates.append(k * n / elapsed)
print(json.dumps(sorted(rates)))
"""


def env_throughput(env_id: str, kind: str, num_envs: int, threads: int, repeats: int = 3, min_time: float = 1.0) -> dict[str, Any]:
    """Env-steps per second (median of ``repeats``) for a single env (``kind="single"``,
    through ``gymnasium.make``) or the native vector env (``kind="vector"``)."""
    spec = {"env_id": env_id, "kind": kind, "num_envs": num_envs if kind == "vector" else 1, "repeats": repeats,
            "min_time": min_time}
    env = {**os.environ, "RAYON_NUM_THREADS": str(threads)}
    out = subprocess.run([sys.executable, "-c", _WORKER, json.dumps(spec)], capture_output=True, text=True, env=env, check=True)
    rates = json.loads(out.stdout.strip().splitlines()[-1])
    return {"env_id": env_id, "kind": kind, "num_envs": spec["num_envs"], "threads": threads,
            "median_steps_per_s": rates[len(rates) // 2], "rates": rates}


def env_table(env_id: str = "RotorDrop-v0", sizes: tuple[int, ...] = (1, 64, 256), threads: tuple[int, ...] = (1, 2),
              repeats: int = 3, min_time: float = 1.0) -> list[dict[str, Any]]:
    rows = [env_throughput(env_id, "single", 1, 1, repeats, min_time)]
    for n in sizes:
        for t in threads:
            rows.append(env_throughput(env_id, "vector", n, t, repeats, min_time))
    return rows


def format_table(rows: list[dict[str, Any]]) -> str:
    lines = ["| what | num_envs | threads | env-steps/s (median) |", "|---|---|---|---|"]
    for r in rows:
        what = "gymnasium.make (single)" if r["kind"] == "single" else "make_vec (native)"
        lines.append(f"| {what} | {r['num_envs']} | {r['threads']} | {r['median_steps_per_s']:,.0f} |")
    return "\n".join(lines)


def add_parser(sub: Any) -> None:
    p = sub.add_parser("bench", help="environment throughput (env-steps/s), single env and native vector env",
                       description="Measures env-steps/s of the single env (gymnasium.make) and of make_vec for each "
                                   "--sizes at 1 and 2 threads; medians of --repeats windows of --min-time s, each "
                                   "figure in a fresh process.")
    p.add_argument("--env", default="RotorDrop-v0", choices=["RotorDrop-v0", "RotorLevitate-v0"])
    p.add_argument("--sizes", default="1,64,256", help="comma-separated num_envs values (default 1,64,256)")
    p.add_argument("--threads", default="1,2", help="comma-separated thread counts (default 1,2)")
    p.add_argument("--repeats", type=int, default=3, help="timed windows per figure (default 3)")
    p.add_argument("--min-time", type=float, default=1.0, help="seconds per window (default 1)")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    p.set_defaults(func=run)


def _ints(text: str, name: str) -> tuple[int, ...]:
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"{name}: expected comma-separated positive integers, got {text!r}") from None
    if not values or min(values) < 1:
        raise ValueError(f"{name}: expected comma-separated positive integers, got {text!r}")
    return values


def run(args: Any) -> int:
    if args.repeats < 1 or not args.min_time > 0:
        raise ValueError(f"--repeats/--min-time: expected >= 1 and > 0, got {args.repeats}, {args.min_time}")
    rows = env_table(args.env, _ints(args.sizes, "--sizes"), _ints(args.threads, "--threads"), args.repeats, args.min_time)
    print(json.dumps({"env_throughput": rows}, indent=2) if args.json else format_table(rows))
    return 0
