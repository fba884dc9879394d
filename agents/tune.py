#!/usr/bin/env python3
"""Ray Tune over agents/train.py: algorithms x seeds x learning rates x reward weights, ASHA.

    python agents/tune.py --algo ppo,sac --seeds 0,1,2 --lr 1e-4,3e-4 --reward-weight force=0.5,1 \\
        --timesteps 200000 --eval-freq 20000            # local Ray on this machine's cores
    python agents/tune.py --address auto ...            # the cluster this machine belongs to (ray start)

Each trial runs ``agents.train.main`` with the trial's options and writes the usual run folder
(``run.json``, ``monitor.csv``, ``evaluations.npz``, ``eval_curve.csv``, the model) to
``<storage>/<name>/runs/<trial id>``; every evaluation of the training script (each
``--eval-freq`` env steps, read from the run folder's ``evaluations.npz``) is reported to Tune as
one iteration with ``eval_mean_return``, which the ASHA scheduler (``--scheduler asha``, default;
``fifo``: none) uses to stop the weaker trials early. PBT is not offered: it needs a trial to
resume from another's checkpoint mid-run, which train.py does not do. At the end a table of the
trials (options, state, evaluations, final return, throughput, run folder) is printed and
written to ``<storage>/<name>/summary.json`` and ``summary.csv``.

Threads: each trial owns ``--cpus-per-trial`` CPUs (default 1): Tune runs at most
``cluster CPUs / cpus-per-trial`` trials at once, and every trial process starts with
``RAYON_NUM_THREADS`` = its CPUs (the Rust env pool; rayon ignores OMP_NUM_THREADS) and
OMP/MKL/OpenBLAS at 1, torch at ``--torch-threads 1`` (train.py), so trial threads never
oversubscribe the cores. Reward weights reach the envs of the trial (training and evaluation)
as the ``reward_weights`` constructor argument; they are recorded in ``run.json``'s
``env_config``. Needs ``pip install 'rotor_gym[ray,train]'``; docs/scale-out.md.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import itertools
import json
import math
import os
import sys
import threading
import time
from pathlib import Path
from typing import Any, Iterator

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from agents.learners.threads import limit_blas_threads  # noqa: E402  (imports nothing heavy)

limit_blas_threads(1)

from agents.common import ALGOS, AGENTS_DIR  # noqa: E402

RAY_HINT = "pip install 'rotor_gym[ray]'"
REWARD_KEYS = ("displacement", "force", "current", "levitated", "termination_penalty")
SCHEDULERS = ("asha", "fifo")
METRIC = "eval_mean_return"


def _list(kind: type, what: str):
    def parse(text: str) -> list:
        try:
            values = [kind(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected comma-separated {what}, got {text!r}") from None
        if not values:
            raise argparse.ArgumentTypeError(f"expected at least one {what}, got {text!r}")
        return values
    return parse


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--algo", type=_list(str, "algorithms"), default=["ppo"], help=f"grid, some of {','.join(ALGOS)}")
    p.add_argument("--library", choices=("sb3", "native"), default="sb3", help="train.py --library")
    p.add_argument("--env", choices=["RotorDrop-v0", "RotorLevitate-v0"], default="RotorDrop-v0")
    p.add_argument("--action-mode", choices=["residual", "direct"], default="residual")
    p.add_argument("--seeds", type=_list(int, "integers"), default=[0], help="grid of run seeds (default 0)")
    p.add_argument("--lr", type=_list(float, "numbers"), default=None,
                   help="grid of learning rates (default: the hyperparameter file's)")
    p.add_argument("--reward-weight", action="append", default=[], metavar="KEY=V1,V2,...",
                   help=f"grid of one reward weight ({', '.join(REWARD_KEYS)}), repeatable")
    p.add_argument("--timesteps", type=int, default=100_000, help="env steps per trial (default 1e5)")
    p.add_argument("--eval-freq", type=int, default=10_000, help="env steps between evaluations = Tune iterations")
    p.add_argument("--eval-episodes", type=int, default=8)
    p.add_argument("--n-envs", type=int, default=None)
    p.add_argument("--hyperparameter", "-H", action="append", default=[], metavar="KEY=VALUE",
                   help="fixed override for every trial (train.py -H), repeatable")
    p.add_argument("--scheduler", choices=SCHEDULERS, default="asha")
    p.add_argument("--grace-evals", type=int, default=1, help="ASHA: evaluations before a trial may be stopped")
    p.add_argument("--cpus-per-trial", type=int, default=1, help="CPUs (and Rust env threads) per trial, >= 1")
    p.add_argument("--torch-threads", type=int, default=1)
    p.add_argument("--address", default=None,
                   help="Ray cluster (auto, HOST:PORT, ray://HOST:10001); default RAY_ADDRESS or a new local Ray")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the new local Ray (default: all)")
    p.add_argument("--storage", type=Path, default=AGENTS_DIR / "runs" / "tune", help="experiment root folder")
    p.add_argument("--name", default=None, help="experiment name (default tune-<env>-<time>)")
    args = p.parse_args(argv)
    bad = [a for a in args.algo if a not in ALGOS]
    if bad:
        p.error(f"--algo: expected some of {','.join(ALGOS)}, got {','.join(bad)}")
    if args.library == "native" and any(a not in ("ppo", "sac") for a in args.algo):
        p.error("--algo: the native library has ppo, sac")
    for option, value in (("--timesteps", args.timesteps), ("--eval-freq", args.eval_freq),
                          ("--eval-episodes", args.eval_episodes), ("--cpus-per-trial", args.cpus_per_trial),
                          ("--torch-threads", args.torch_threads), ("--grace-evals", args.grace_evals)):
        if value < 1:
            p.error(f"{option}: expected an integer >= 1, got {value}")
    if args.eval_freq > args.timesteps:
        p.error(f"--eval-freq: expected <= --timesteps ({args.timesteps}) so that every trial reports an evaluation, "
                f"got {args.eval_freq}")
    if args.num_cpus is not None and args.num_cpus < args.cpus_per_trial:
        p.error(f"--num-cpus: expected >= --cpus-per-trial ({args.cpus_per_trial}), got {args.num_cpus}")
    if args.lr is not None and any(not (lr > 0 and math.isfinite(lr)) for lr in args.lr):
        p.error(f"--lr: expected positive learning rates, got {args.lr}")
    try:
        args.reward_grid = parse_reward_grid(args.reward_weight)
    except ValueError as e:
        p.error(str(e))
    for s in args.seeds:
        if not 0 <= s <= 999:
            p.error(f"--seeds: expected run seeds in 0..999, got {s}")
    if args.name is None:
        args.name = f"tune-{args.env}-{time.strftime('%Y%m%d-%H%M%S')}"
    return args


def parse_reward_grid(items: list[str]) -> dict[str, list[float]]:
    grid: dict[str, list[float]] = {}
    for item in items:
        key, sep, values = item.partition("=")
        key = key.strip()
        if not sep or key not in REWARD_KEYS:
            raise ValueError(f"--reward-weight: expected KEY=V1,V2 with KEY one of {', '.join(REWARD_KEYS)}, got {item!r}")
        try:
            vals = [float(v) for v in values.split(",") if v.strip()]
        except ValueError:
            raise ValueError(f"--reward-weight {key}: expected comma-separated numbers, got {values!r}") from None
        if not vals or any(not (v >= 0 and math.isfinite(v)) for v in vals):
            raise ValueError(f"--reward-weight {key}: expected weights >= 0, got {values!r}")
        grid[key] = vals
    return grid


def search_space(args: argparse.Namespace) -> dict[str, Any]:
    """The Tune grid: every combination of the listed options."""
    from ray import tune

    space: dict[str, Any] = {"algo": tune.grid_search(args.algo), "seed": tune.grid_search(args.seeds)}
    if args.lr is not None:
        space["learning_rate"] = tune.grid_search(args.lr)
    if args.reward_grid:
        keys = sorted(args.reward_grid)
        combos = [dict(zip(keys, vals)) for vals in itertools.product(*(args.reward_grid[k] for k in keys))]
        space["reward_weights"] = tune.grid_search(combos)
    return space


def train_argv(args: dict[str, Any], config: dict[str, Any], out: Path) -> list[str]:
    """train.py's command line for one trial."""
    argv = ["--library", args["library"], "--algo", config["algo"], "--env", args["env"], "--action-mode",
            args["action_mode"], "--timesteps", str(args["timesteps"]), "--seed", str(config["seed"]), "--out", str(out),
            "--eval-freq", str(args["eval_freq"]), "--eval-episodes", str(args["eval_episodes"]),
            "--torch-threads", str(args["torch_threads"]), "--no-progress"]
    if args["n_envs"] is not None:
        argv += ["--n-envs", str(args["n_envs"])]
    for item in args["hyperparameter"]:
        argv += ["-H", item]
    if "learning_rate" in config:
        argv += ["-H", f"learning_rate={config['learning_rate']!r}"]
    return argv


@contextlib.contextmanager
def env_kwargs(extra: dict[str, Any]) -> Iterator[None]:
    """Inside a trial process: ``extra`` (e.g. ``reward_weights``) added to the constructor
    arguments of every env train.py builds — the SB3 adapter (``rotor_gym.sb3.RotorVecEnv``) and
    ``gymnasium.make_vec`` (the registered specs' kwargs: native training and evaluation)."""
    if not extra:
        yield
        return
    import gymnasium

    import rotor_gym  # noqa: F401  (registers the ids)
    from rotor_gym import sb3

    original = sb3.RotorVecEnv

    class RotorVecEnvWith(original):  # type: ignore[misc, valid-type]
        def __init__(self, *a: Any, **kw: Any):
            super().__init__(*a, **{**extra, **kw})

    saved = {i: dict(gymnasium.registry[i].kwargs) for i in ("RotorDrop-v0", "RotorLevitate-v0")}
    sb3.RotorVecEnv = RotorVecEnvWith
    for i in saved:
        gymnasium.registry[i].kwargs.update(extra)
    try:
        yield
    finally:
        sb3.RotorVecEnv = original
        for i, kw in saved.items():
            gymnasium.registry[i].kwargs.clear()
            gymnasium.registry[i].kwargs.update(kw)


def _evaluations(out: Path) -> list[float]:
    import numpy as np

    path = out / "evaluations.npz"
    try:
        with np.load(path) as data:
            return [float(np.mean(r)) for r in data["results"]]
    except (OSError, ValueError, KeyError, EOFError):  # absent, or being written
        return []


def trial(config: dict[str, Any]) -> None:
    """The Tune trainable: train.py in a thread; each new evaluation is one Tune report."""
    from ray import tune

    args = config["_args"]
    ctx = tune.get_context()
    out = Path(args["run_root"]) / ctx.get_trial_id()
    out.mkdir(parents=True, exist_ok=True)
    argv = train_argv(args, config, out)
    errors: list[BaseException] = []

    def run() -> None:
        from agents import train

        try:
            train.main(argv)
        except BaseException as e:  # noqa: BLE001  (re-raised in the trial's thread)
            errors.append(e)

    with env_kwargs({"reward_weights": config["reward_weights"]} if "reward_weights" in config else {}):
        worker = threading.Thread(target=run, name="train", daemon=True)
        worker.start()
        reported = 0
        base = {"run_dir": str(out), "threads": {v: os.environ.get(v) for v in ("RAYON_NUM_THREADS", "OMP_NUM_THREADS")}}
        while True:
            alive = worker.is_alive()
            evals = _evaluations(out)
            if not alive:
                worker.join()
                if errors:
                    raise RuntimeError(f"train.py {' '.join(argv)} failed: {errors[0]!r}") from errors[0]
                break
            if len(evals) > reported:
                for r in evals[reported:]:
                    reported += 1
                    tune.report({METRIC: r, "evaluations": reported, "done": False, **base})
            time.sleep(0.25)
    record = json.loads((out / "run.json").read_text())
    evals = _evaluations(out)
    for r in evals[reported:-1]:
        reported += 1
        tune.report({METRIC: r, "evaluations": reported, "done": False, **base})
    final = evals[-1] if evals else record.get("final_eval_mean_return", float("nan"))
    tune.report({METRIC: final, "evaluations": len(evals), "done": True, "steps_per_s": record["steps_per_s"],
                 "num_timesteps": record["num_timesteps"], "wall_time_s": record["wall_time_s"], **base})


def summarise(results: Any, args: argparse.Namespace) -> list[dict[str, Any]]:
    rows = []
    for r in results:
        m, cfg = r.metrics or {}, r.config or {}
        rows.append({
            "trial": m.get("trial_id") or Path(r.path).name, "algo": cfg.get("algo"), "seed": cfg.get("seed"),
            "learning_rate": cfg.get("learning_rate"), "reward_weights": cfg.get("reward_weights"),
            "state": "error" if r.error else ("completed" if m.get("done") else "stopped (scheduler)"),
            "evaluations": m.get("evaluations"), METRIC: m.get(METRIC), "steps_per_s": m.get("steps_per_s"),
            "run_dir": m.get("run_dir"), "error": repr(r.error) if r.error else None,
        })
    rows.sort(key=lambda row: -(row[METRIC] if isinstance(row[METRIC], (int, float)) and not math.isnan(row[METRIC])
                                else -math.inf))
    return rows


def format_table(rows: list[dict[str, Any]]) -> str:
    head = f"{'trial':<14} {'algo':<5} {'seed':>4} {'lr':>9} {'reward weights':<24} {'state':<20} {'evals':>5} " \
           f"{'return':>9} {'steps/s':>8}  run folder"
    lines = [head]
    for r in rows:
        lr = f"{r['learning_rate']:.2e}" if r["learning_rate"] is not None else "file"
        rw = ",".join(f"{k}={v:g}" for k, v in (r["reward_weights"] or {}).items()) or "default"
        ret = f"{r[METRIC]:9.2f}" if isinstance(r[METRIC], (int, float)) else f"{'-':>9}"
        sps = f"{r['steps_per_s']:8.0f}" if isinstance(r["steps_per_s"], (int, float)) else f"{'-':>8}"
        lines.append(f"{str(r['trial']):<14} {str(r['algo']):<5} {str(r['seed']):>4} {lr:>9} {rw:<24} {r['state']:<20} "
                     f"{str(r['evaluations']):>5} {ret} {sps}  {r['run_dir']}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> list[dict[str, Any]]:
    try:
        import ray
        from ray import tune
    except ImportError:
        raise SystemExit(f"agents/tune.py: Ray Tune is not installed ({RAY_HINT})") from None
    from rotor_gym.ray_sweep import thread_env

    exp = (args.storage.resolve() / args.name)
    run_root = exp / "runs"
    run_root.mkdir(parents=True, exist_ok=True)
    env_vars = thread_env(args.cpus_per_trial)
    env_vars["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])
    owned = not ray.is_initialized()
    if owned:
        kwargs: dict[str, Any] = {"runtime_env": {"env_vars": env_vars}, "log_to_driver": False}
        address = args.address
        if address is None and not os.environ.get("RAY_ADDRESS"):
            address = "local"  # a new Ray: a bare ray.init() would join a cluster already running here
            kwargs.update(include_dashboard=False, num_cpus=args.num_cpus)
        try:
            ray.init(address=address, **kwargs)
        except Exception as e:  # noqa: BLE001
            raise SystemExit(f"agents/tune.py: --address {args.address}: could not connect ({type(e).__name__}: {e})")
    try:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        if cpus < args.cpus_per_trial:
            raise SystemExit(f"--cpus-per-trial: the cluster has {cpus} CPUs, fewer than {args.cpus_per_trial}")
        plain = {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()
                 if k in ("library", "env", "action_mode", "timesteps", "eval_freq", "eval_episodes", "n_envs",
                          "hyperparameter", "torch_threads")}
        plain["run_root"] = str(run_root)
        space = search_space(args)
        space["_args"] = plain
        scheduler = None
        if args.scheduler == "asha":
            from ray.tune.schedulers import ASHAScheduler

            scheduler = ASHAScheduler(time_attr="evaluations", max_t=max(1, args.timesteps // args.eval_freq),
                                      grace_period=args.grace_evals, reduction_factor=2)
        trainable = tune.with_resources(trial, {"cpu": args.cpus_per_trial})
        tuner = tune.Tuner(
            trainable, param_space=space,
            tune_config=tune.TuneConfig(metric=METRIC, mode="max", scheduler=scheduler,
                                        max_concurrent_trials=max(1, cpus // args.cpus_per_trial)),
            run_config=tune.RunConfig(name=args.name, storage_path=str(args.storage.resolve()), verbose=0))
        start = time.perf_counter()
        results = tuner.fit()
        wall = time.perf_counter() - start
    finally:
        if owned:
            ray.shutdown()
    rows = summarise(results, args)
    summary = {"experiment": str(exp), "wall_time_s": wall, "cluster_cpus": cpus, "cpus_per_trial": args.cpus_per_trial,
               "scheduler": args.scheduler, "metric": METRIC, "trials": rows}
    (exp / "summary.json").write_text(json.dumps(summary, indent=2))
    with open(exp / "summary.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]) if rows else ["trial"])
        w.writeheader()
        for r in rows:
            w.writerow({k: (json.dumps(v) if isinstance(v, dict) else v) for k, v in r.items()})
    print(format_table(rows))
    print(f"{len(rows)} trials in {wall:.1f} s on {cpus} CPUs ({args.cpus_per_trial} per trial); "
          f"summary {exp / 'summary.json'}")
    return rows


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    rows = run(args)
    return 1 if any(r["state"] == "error" for r in rows) else 0


if __name__ == "__main__":
    raise SystemExit(main())
