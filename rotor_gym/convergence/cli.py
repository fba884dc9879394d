"""``rotor-gym convergence``: arguments, the run cache and the output folder."""

from __future__ import annotations

import argparse
import importlib.util
import json
import pickle
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

#: The folder of the full study when ``--out`` is not given (relative to the working directory).
DEFAULT_OUT = Path("convergence-results")


def add_parser(sub: Any, missing: type[Exception]) -> None:
    p = sub.add_parser("convergence", help="convergence study of the drop: full model vs tolerance, reduced model "
                                           "vs modes/substeps (docs/convergence.md)",
                       description="The study behind docs/convergence.md on the paper preset: the full-order model vs "
                                   "its tolerance, the Craig-Bampton reduced model vs modes and substeps, the four "
                                   "paper cases, unbalance-phase statistics, a growth check of the TDB forces and the "
                                   "cost. Writes results.json and the figures (*.png) into --out and prints the "
                                   "markdown tables. Simulations run one at a time (~16 min; --quick ~40 s).")
    p.add_argument("--quick", action="store_true", help="short smoke run: 0.1 s drops, 4 phases")
    p.add_argument("--out", type=Path, default=None,
                   help=f"output directory (default: ./{DEFAULT_OUT}; --quick: a new temporary directory, so a "
                        "smoke run never overwrites the study)")
    p.add_argument("--full-escalation-check", action="store_true",
                   help="also run the 3x-friction drop with the full model (slow, > 100 s)")
    p.add_argument("--choice", type=int, nargs=2, metavar=("MODES", "SUBSTEPS"), default=None,
                   help="use this reduced configuration for the substeps sweep, the four cases, the phase "
                        "sweeps, the growth check and the cost instead of the automatic choice (which is "
                        "still computed and stored in results.json under choice.automatic)")
    p.add_argument("--cache", type=Path, default=None, help="pickle of the runs, reused if present")
    p.add_argument("--integrator", choices=["hht", "modal"], default="hht",
                   help="the reduced model's contact-period integrator (default hht; modal: RotorDrop-v1's, "
                        "docs/performance.md); the full-order reference is the same either way")
    p.set_defaults(func=lambda a: run(a, missing))


def jsonable(o):
    if isinstance(o, dict):
        return {str(k): jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [jsonable(v) for v in o]
    import numpy as np

    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return o


def run(args: argparse.Namespace, missing: type[Exception]) -> int:
    """Run the study of `args`; returns the exit code. Raises `missing` without matplotlib (before any work)."""
    if importlib.util.find_spec("matplotlib") is None:
        raise missing("rotor-gym convergence writes figures: install matplotlib "
                                     "(pip install 'rotor_gym[plot]')")
    if args.choice is not None and min(args.choice) < 1:
        raise ValueError(f"--choice: expected two positive integers MODES SUBSTEPS, got {args.choice}")
    from rotor_gym.convergence.figures import figures
    from rotor_gym.convergence.runs import Runs
    from rotor_gym.convergence.settings import Config
    from rotor_gym.convergence.study import study
    from rotor_gym.convergence.tables import tables

    cfg = Config.quick_run() if args.quick else Config.study()
    cfg.full_escalation_check = args.full_escalation_check
    cfg.choice = tuple(args.choice) if args.choice else None
    out = args.out or (Path(tempfile.mkdtemp(prefix="rotor_gym_convergence_quick_")) if args.quick else DEFAULT_OUT)
    out.mkdir(parents=True, exist_ok=True)
    runs = Runs(pickle.loads(args.cache.read_bytes()) if args.cache and args.cache.exists() else None,
                integrator=args.integrator)
    t0 = time.perf_counter()
    try:
        R = study(cfg, runs)
    finally:
        if args.cache:
            args.cache.write_bytes(pickle.dumps(runs.cache))
    R["study_wall_time_s"] = time.perf_counter() - t0
    (out / "results.json").write_text(json.dumps(jsonable(R), indent=1))
    figures(cfg, runs, R, out)
    print(tables(cfg, R))
    print(f"\nwrote {out}/results.json and figures; study wall time {R['study_wall_time_s']:.0f} s", file=sys.stderr)
    return 0
