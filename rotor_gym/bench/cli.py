"""``rotor-gym bench``: arguments, settings and output."""

from __future__ import annotations

import json
import math
import sys
from typing import Any

from rotor_gym.bench.report import format_tables
from rotor_gym.bench.settings import LEVITATED_RESET, SECTIONS, Settings
from rotor_gym.bench.suite import run_suite


def add_parser(sub: Any) -> None:
    p = sub.add_parser("bench", help="benchmark suite: env throughput, drop real-time factor, NumPy ratio, memory, FLOPs",
                       description="Measures, in one run: env-steps/s (single env and make_vec per --sizes and "
                                   "--threads), the paper drop's real-time factor (reduced and full model, peak-force "
                                   "accuracy), Rust vs the NumPy/SciPy cross-check, memory per env and per model, "
                                   "FLOPs per env-step and GFLOP/s vs NumPy matmul. Each timing in a fresh process.")
    p.add_argument("--env", default="RotorDrop-v0", choices=sorted(LEVITATED_RESET))
    p.add_argument("--sizes", default=None, help="comma-separated num_envs values (default 1,16,64,256,1024)")
    p.add_argument("--threads", default=None, help="comma-separated thread counts (default 1,2)")
    p.add_argument("--repeats", type=int, default=None, help="timed windows per env figure (default 3; 2 from 1024 envs)")
    p.add_argument("--min-time", type=float, default=None, help="seconds per env window (default 0.5)")
    p.add_argument("--quick", action="store_true", help="a smoke run of every section in seconds (figures not meaningful)")
    p.add_argument("--skip", default="", help=f"comma-separated sections to skip: {','.join(SECTIONS)}")
    p.add_argument("--json", action="store_true", help="print one JSON document instead of the tables")
    p.set_defaults(func=run)


def _ints(text: str, name: str) -> tuple[int, ...]:
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"{name}: expected comma-separated positive integers, got {text!r}") from None
    if not values or min(values) < 1:
        raise ValueError(f"{name}: expected comma-separated positive integers, got {text!r}")
    return values


def settings_from(args: Any) -> Settings:
    overrides: dict[str, Any] = {"env_id": args.env}
    if args.sizes is not None:
        overrides["sizes"] = _ints(args.sizes, "--sizes")
    if args.threads is not None:
        overrides["threads"] = _ints(args.threads, "--threads")
    if args.repeats is not None:
        if args.repeats < 1:
            raise ValueError(f"--repeats: expected >= 1, got {args.repeats}")
        overrides["repeats"] = args.repeats
    if args.min_time is not None:
        if not (math.isfinite(args.min_time) and args.min_time > 0):
            raise ValueError(f"--min-time: expected a positive number of seconds, got {args.min_time}")
        overrides["min_time"] = args.min_time
    return Settings.quick_run(**overrides) if args.quick else Settings(**overrides)


def _skipped(text: str) -> tuple[str, ...]:
    names = tuple(x.strip() for x in text.split(",") if x.strip())
    unknown = [x for x in names if x not in SECTIONS]
    if unknown:
        raise ValueError(f"--skip: unknown sections {unknown}; expected some of {','.join(SECTIONS)}")
    return names


def run(args: Any) -> int:
    results = run_suite(settings_from(args), _skipped(args.skip), progress=lambda msg: print(msg, file=sys.stderr))
    print(json.dumps(results, indent=2, allow_nan=False) if args.json else format_tables(results))
    return 0
