#!/usr/bin/env python3
"""Compare the LQR baseline with learned policies on a fixed, seeded RotorDrop-v0 scenario suite.

    python agents/compare.py                                   # LQR vs every shipped policy, full suite
    python agents/compare.py --policies lqr,agents/policies/ppo-drop-residual/model.zip --scenarios quick --json out.json

Suites (agents/scenarios.py): ``standard`` (alias ``full``, the default): speed 50/100/150 Hz x
unbalance 0/500/1000 g mm x power loss short (50 ms) / long (150 ms) x unbalance phase
0/90/180/270 deg = 72 episodes; ``hard``: 48 episodes at 120-150 Hz, 500-1500 g mm, 0.1-0.5 s,
with model mismatch drawn per episode (``agents.scenarios.MISMATCH``); ``hard-nominal``: the same
48 without mismatch; ``quick``: the standard suite at phase 0 plus the first 6 hard scenarios (24); or ``FILE.json``, a
list of reset-option objects with an optional ``"seed"``. Every scenario has its own held-out
seed (standard: ``EVAL_SEED_BASE + i``), disjoint from every training seed (asserted), so sensor
noise and everything else is identical for every policy and every run.

Statistics (agents/stats.py): per metric the suite mean and its 95 % bootstrap CI over episodes
(``policies.NAME.ci95``), and for each learned policy the paired difference to the LQR on the
same scenarios with its CI and the probability of improvement (``paired_with_lqr``).

Every policy runs through the same native vector env (``RotorDropVectorEnv``, 300 steps of
1 ms after power returns) and observation path: the LQR as ``LqrPolicy.for_env`` in
``action_mode="direct"``; a learned policy in the action mode it was trained with (read from
its ``run.json``) — in residual mode the env adds the same LQR to the policy's action, scaled by
the ``residual_scale`` the policy was trained with (``INTERFACE_ENV_KWARGS``; nothing of the
training distribution is taken from the run record).

Metrics per episode, all counted from the moment power returns (the episode start):
``success`` — levitated without interruption for the last >= 50 ms of the episode (levitated:
power on, no TDB contact in the step, every sensor within 0.25 clearance = 50 um), i.e.
re-levitated and held; ``time_to_relevitate_s`` — start of that final levitated stretch
(successful episodes only); ``peak_force_after_power_n`` — largest TDB force; ``impacts_after_power``
— rising crossings of 10 kN summed over the TDBs; ``rms_current_a`` and ``peak_current_a`` over
the six AMB axes. An episode that ends early (TDB force above 100 kN, divergence) is a failure.

Security: learned policies are SB3 ``.zip`` files. They are loaded without unpickling anything
from the file's ``data`` (pickled entries off an allow-list, or importing anything unexpected, make
the file refused; spaces come from the env, the policy class from ``run.json``; the weights are read
with ``torch.load(weights_only=True)``), see agents/common.py. Files outside ``agents/policies/``
get a warning: loading them runs no code from them, but the controller is whatever they contain.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

# One BLAS/OpenMP (and so torch intra-op) thread unless the user set the variables, before NumPy
# and torch start their pools (as train.py): idle pools would spin against the env's threads, and
# a product split over threads may round differently from one machine to another. (The LQR design
# pins its own BLAS calls, rotor_gym.lqr.design_lqr.)
from agents.learners.threads import limit_blas_threads  # noqa: E402  (imports nothing heavy)

limit_blas_threads(1)

import numpy as np  # noqa: E402

from agents.common import (EVAL_SEED_BASE, POLICIES_DIR, TRAIN_SEED_LIMIT, assert_disjoint, build_policy, env_spaces,
                           is_native_policy, load_policy, read_model_file)
from agents.metrics import MetricAccumulator
from agents.scenarios import TIERS, Scenario, scenario_suite, suite_env_kwargs
from agents.stats import HIGHER_IS_BETTER, mean_ci, paired

EPISODE_STEPS = 300
METRICS = ("success_rate", "time_to_relevitate_s", "peak_force_after_power_n", "impacts_after_power", "rms_current_a",
           "peak_current_a")
#: The scenario whose orbits are plotted (LQR vs learned).
ORBIT_SCENARIO = {"speed_hz": 150.0, "unbalance_gmm": 1000.0, "power_loss_s": 0.15, "phase_deg": 0.0}


@dataclass
class EpisodeResult:
    scenario: int
    success: bool
    time_to_relevitate_s: float | None
    peak_force_after_power_n: float
    impacts_after_power: int
    rms_current_a: float
    peak_current_a: float
    steps: int


#: Env constructor arguments that are part of a learned controller's interface: how its action
#: becomes a current (residual mode: baseline + action x residual_scale x i_max). A policy is
#: evaluated with the values it was trained with; everything else a run record holds (the training
#: distribution: ranges, domain randomisation, reset_bank, reward weights) is not passed, so every
#: policy runs on the same suite.
INTERFACE_ENV_KWARGS = ("residual_scale",)


class Policy:
    """A named controller with the action mode of the env it runs in and the interface arguments
    (``INTERFACE_ENV_KWARGS``) that env is built with."""

    def __init__(self, name: str, action_mode: str, make: Callable[[Any], Callable[[np.ndarray, np.ndarray], np.ndarray]],
                 env_kwargs: dict[str, Any] | None = None):
        self.name, self.action_mode, self.make = name, action_mode, make
        self.env_kwargs: dict[str, Any] = dict(env_kwargs or {})


def lqr_policy() -> Policy:
    from rotor_gym.lqr import LqrPolicy

    def make(venv: Any):
        policy = LqrPolicy.for_env(venv)
        state: dict[str, Any] = {"x": None}

        def act(obs: np.ndarray, start: np.ndarray) -> np.ndarray:
            action, state["x"] = policy.predict(obs, state["x"], episode_start=start)
            return action

        return act

    return Policy("lqr", "direct", make)


def scheduled_lqr_policy() -> Policy:
    """Gain-scheduled LQR over speed (rotor_gym/baselines.py): the design nearest to each
    episode's speed, from a 50-150 Hz grid."""
    from rotor_gym.baselines import ScheduledLqrPolicy

    def make(venv: Any):
        policy = ScheduledLqrPolicy.for_env(venv)
        state: dict[str, Any] = {"x": None}

        def act(obs: np.ndarray, start: np.ndarray) -> np.ndarray:
            action, state["x"] = policy.predict(obs, state["x"], episode_start=start)
            return action

        return act

    return Policy("lqr-scheduled", "direct", make)


def unbalance_rejection_policy() -> Policy:
    """LQR + synchronous unbalance force rejection (rotor_gym/baselines.py)."""
    from rotor_gym.baselines import UnbalanceRejectionLqrPolicy

    def make(venv: Any):
        policy = UnbalanceRejectionLqrPolicy.for_env(venv)
        state: dict[str, Any] = {"x": None}

        def act(obs: np.ndarray, start: np.ndarray) -> np.ndarray:
            action, state["x"] = policy.predict(obs, state["x"], episode_start=start)
            return action

        return act

    return Policy("lqr-unbalance-rejection", "direct", make)


#: Classical baselines by name (``--policies``).
BASELINES = {"lqr": lqr_policy, "lqr-scheduled": scheduled_lqr_policy, "lqr-unbalance-rejection": unbalance_rejection_policy}


def learned_policy(path: Path) -> Policy:
    """A learned policy, fully loaded and checked now (before any episode runs): see agents/common.py."""
    record = path.with_name("run.json")
    if not record.is_file():
        raise ValueError(f"{path}: expected its run record {record.name} next to it (written by train.py)")
    try:
        info = json.loads(record.read_text())
    except (ValueError, UnicodeDecodeError) as e:
        raise ValueError(f"{record}: not valid JSON ({e})") from None
    if not isinstance(info, dict):
        raise ValueError(f"{record}: expected a JSON object (a train.py run record), got {type(info).__name__}")
    # v1 is v0 with the modal integrator (same physics, spaces and reward): its policies run in the
    # same RotorDrop-v0 suite as every other controller.
    if info.get("env_id") not in ("RotorDrop-v0", "RotorDrop-v1"):
        raise ValueError(f"{path}: trained on {info.get('env_id')!r}; the comparison suite is RotorDrop-v0 (v1 policies run in it too)")
    if info.get("action_mode") not in ("residual", "direct"):
        raise ValueError(f"{record}: 'action_mode': expected 'residual' or 'direct', got {info.get('action_mode')!r}")
    seeds = [info.get("train_env_seeds", [0, 0]), info.get("eval_callback_seeds", [0, 0])]
    if not all(isinstance(r, list) and len(r) == 2 and all(isinstance(x, int) for x in r) for r in seeds):
        raise ValueError(f"{record}: 'train_env_seeds' / 'eval_callback_seeds': expected [first, last] integer pairs, got {seeds}")
    try:
        assert_disjoint(seeds[0] + seeds[1], [EVAL_SEED_BASE])
    except AssertionError as e:
        raise ValueError(f"{path}: {e}") from None
    env_kwargs = interface_env_kwargs(info, record)
    if is_native_policy(path):      # train.py --library native: model.pt + policy.json (agents/learners/policy_file.py)
        model = load_policy(path, *env_spaces(info))
    else:
        model = build_policy(read_model_file(path), *env_spaces(info))

    def make(venv: Any):
        if tuple(venv.single_observation_space.shape) != tuple(model.observation_space.shape):
            raise ValueError(f"{path}: the policy takes observations of shape {model.observation_space.shape}, the "
                             f"comparison env gives {venv.single_observation_space.shape}")

        def act(obs: np.ndarray, start: np.ndarray) -> np.ndarray:
            return model.predict(obs, deterministic=True)[0]

        return act

    name = path.parent.name if path.stem in ("model", "best_model") else path.stem
    return Policy(name, info["action_mode"], make, env_kwargs)


def interface_env_kwargs(info: dict[str, Any], record: Path) -> dict[str, Any]:
    """The ``INTERFACE_ENV_KWARGS`` a run was trained with: from its ``env_kwargs`` (train.py
    ``--env-kwarg``), else from its ``env_config`` (the env's full configuration, in every record);
    a key in neither keeps the env's default."""
    out: dict[str, Any] = {}
    sources = [info.get(k) for k in ("env_kwargs", "env_config")]
    for key in INTERFACE_ENV_KWARGS:
        source = next((s for s in sources if isinstance(s, dict) and key in s), None)
        if source is None:
            continue
        value = source[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value <= 0:
            raise ValueError(f"{record}: {key!r}: expected a positive number, got {value!r}")
        out[key] = float(value)
    return out


def run_policy(policy: Policy, scenarios: list[Scenario], orbit_index: int | None = None) -> tuple[list[EpisodeResult], dict[str, Any] | None]:
    """All scenarios at once in one vector env; returns per-episode results and, for
    ``orbit_index``, the rotor-centre trace at each TDB."""
    from rotor_gym.envs import RotorDropVectorEnv

    n = len(scenarios)
    venv = RotorDropVectorEnv(num_envs=n, max_episode_steps=EPISODE_STEPS, action_mode=policy.action_mode,
                              **suite_env_kwargs(scenarios), **policy.env_kwargs)
    seeds = [s.seed for s in scenarios]
    assert_disjoint(range(0, TRAIN_SEED_LIMIT), seeds)
    obs = None
    for i, s in enumerate(scenarios):
        mask = np.zeros(n, bool)
        mask[i] = True
        obs, _ = venv.reset(seed=seeds, options={"reset_mask": mask, **s.options()})
    act = policy.make(venv)
    active = np.ones(n, bool)
    metrics = MetricAccumulator(n)
    trace: dict[str, list] = {"x": [], "y": [], "force": []}
    start = np.ones(n, bool)
    for _ in range(EPISODE_STEPS):
        action = np.asarray(act(obs, start), dtype=np.float32)
        start[:] = False
        obs, reward, terminated, truncated, info = venv.step(action)
        if orbit_index is not None and active[orbit_index]:
            trace["x"].append(info["tdb_x_m"][orbit_index].tolist())
            trace["y"].append(info["tdb_y_m"][orbit_index].tolist())
            trace["force"].append(info["tdb_force_n"][orbit_index].tolist())
        active = metrics.update(info, terminated, truncated, active)
        if not active.any():
            break
    results = [EpisodeResult(s.index, **metrics.result(i)) for i, s in enumerate(scenarios)]
    return results, (trace if orbit_index is not None else None)


#: Per-episode field of each summary metric.
EPISODE_FIELD = {"success_rate": "success", "time_to_relevitate_s": "time_to_relevitate_s",
                 "peak_force_after_power_n": "peak_force_after_power_n", "impacts_after_power": "impacts_after_power",
                 "rms_current_a": "rms_current_a", "peak_current_a": "peak_current_a"}


def per_episode(results: list[EpisodeResult], metric: str) -> list[float | None]:
    v = [getattr(r, EPISODE_FIELD[metric]) for r in results]
    return [None if x is None else float(x) for x in v]


def confidence_intervals(results: list[EpisodeResult]) -> dict[str, list[float] | None]:
    """95 % bootstrap CI of each metric's mean over the episodes (agents/stats.py)."""
    return {m: mean_ci(per_episode(results, m)) for m in METRICS}


def paired_with(results: list[EpisodeResult], baseline: list[EpisodeResult]) -> dict[str, Any]:
    """Each metric of ``results`` minus the baseline's on the same scenarios (agents/stats.py)."""
    return {m: paired(per_episode(results, m), per_episode(baseline, m), HIGHER_IS_BETTER[m]) for m in METRICS}


def summarise(results: list[EpisodeResult]) -> dict[str, Any]:
    times = [r.time_to_relevitate_s for r in results if r.time_to_relevitate_s is not None]
    return {
        "episodes": len(results),
        "success_rate": float(np.mean([r.success for r in results])),
        "time_to_relevitate_s": float(np.mean(times)) if times else None,
        "peak_force_after_power_n": float(np.mean([r.peak_force_after_power_n for r in results])),
        "impacts_after_power": float(np.mean([r.impacts_after_power for r in results])),
        "rms_current_a": float(np.mean([r.rms_current_a for r in results])),
        "peak_current_a": float(np.mean([r.peak_current_a for r in results])),
    }


def groups(scenarios: list[Scenario], results: list[EpisodeResult]) -> dict[str, dict[str, Any]]:
    """Means per speed, per unbalance and per power-loss length (in that order); values a
    scenario leaves to the env are grouped as 'drawn'. A suite with more than 8 distinct values
    of a quantity (e.g. the hard tier's speeds) is grouped into 3 equal-width bins."""
    def label(name: str, unit: str, key: str):
        values = sorted({getattr(s, key) for s in scenarios if getattr(s, key) is not None})
        edges = np.linspace(values[0], values[-1], 4) if len(values) > 8 else None

        def f(s: Scenario) -> str:
            v = getattr(s, key)
            if v is None:
                return f"{name}=drawn"
            if edges is None:
                return f"{name}={v:g}{unit}"
            k = min(int(np.searchsorted(edges, v, side="right")) - 1, 2)
            return f"{name}={edges[k]:.3g}-{edges[k + 1]:.3g}{unit}"
        return f

    loss_bins = label("power_loss", "s", "power_loss_s")
    labels = (label("speed", "Hz", "speed_hz"), label("unbalance", "gmm", "unbalance_gmm"),
              lambda s: f"power_loss={s.loss}" if s.tier == "standard" else loss_bins(s))
    out: dict[str, dict[str, Any]] = {}
    for label in labels:
        by: dict[str, list[EpisodeResult]] = {}
        for s, r in zip(scenarios, results):
            by.setdefault(label(s), []).append(r)
        out.update({k: summarise(v) for k, v in by.items()})
    return out


def markdown_table(policies: dict[str, dict[str, Any]]) -> str:
    head = "| policy | success rate | time to re-levitate (ms) | peak TDB force after power (kN) | impacts > 10 kN | RMS current (A) | peak current (A) |"
    lines = [head, "|---|---|---|---|---|---|---|"]
    for name, m in policies.items():
        t = "–" if m["time_to_relevitate_s"] is None else f"{1e3 * m['time_to_relevitate_s']:.1f}"
        lines.append(f"| {name} | {m['success_rate']:.2f} | {t} | {m['peak_force_after_power_n'] / 1e3:.1f} | "
                     f"{m['impacts_after_power']:.2f} | {m['rms_current_a']:.2f} | {m['peak_current_a']:.2f} |")
    return "\n".join(lines)


def plot(report: dict[str, Any], traces: dict[str, Any], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    written = []
    names = list(report["policies"])
    group_keys = [k for k in next(iter(report["groups"].values()))]
    fig, axes = plt.subplots(2, 3, figsize=(15, 7.5))
    for ax, metric in zip(axes.ravel(), METRICS):
        width = 0.8 / len(names)
        for j, name in enumerate(names):
            vals = [report["groups"][name][g][metric] for g in group_keys]
            vals = [np.nan if v is None else v for v in vals]
            ax.bar(np.arange(len(group_keys)) + j * width, vals, width, label=name)
        ax.set_xticks(np.arange(len(group_keys)) + 0.4 - width / 2, group_keys, rotation=35, ha="right", fontsize=8)
        ax.set_title(metric)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    path = out / "metrics-by-group.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    written.append(path)

    if traces:
        fig, axes = plt.subplots(1, 3, figsize=(13, 4.4))
        tdbs = ("TDB-CD1", "TDB-CD2", "TDB-ES")
        for k, ax in enumerate(axes):
            circle = np.linspace(0, 2 * np.pi, 200)
            ax.plot(0.2 * np.cos(circle), 0.2 * np.sin(circle), color="grey", lw=1)
            for name, tr in traces.items():
                ax.plot(1e3 * np.array(tr["x"])[:, k], 1e3 * np.array(tr["y"])[:, k], lw=0.8, label=name)
            ax.set_aspect("equal")
            ax.set_title(tdbs[k] if k < len(tdbs) else f"TDB {k}")
            ax.set_xlabel("x [mm]")
            ax.set_ylabel("y [mm]")
        axes[0].legend(fontsize=8)
        s = report.get("orbit_scenario") or ORBIT_SCENARIO
        fig.suptitle(f"rotor centre after power returns: {s['speed_hz']:g} Hz, {s['unbalance_gmm']:g} g mm, "
                     f"{1e3 * s['power_loss_s']:g} ms power loss (clearance circle grey)")
        fig.tight_layout()
        path = out / "orbit-comparison.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    return written


def parse_policies(spec: str | None) -> list[Policy]:
    if spec is None:
        paths = sorted(POLICIES_DIR.glob("*/model.zip"))
        return [lqr_policy()] + [learned_policy(p) for p in paths]
    out = []
    for item in [s.strip() for s in spec.split(",") if s.strip()]:
        if item in BASELINES:
            out.append(BASELINES[item]())
        else:
            path = Path(item)
            if not path.exists():
                raise ValueError(f"--policies: {item!r} is neither a baseline ({', '.join(BASELINES)}) nor an existing model file")
            out.append(learned_policy(path))
    if not out:
        raise ValueError("--policies: expected 'lqr' and/or model paths, got nothing")
    return out


def compare(policies: list[Policy], scenarios: list[Scenario], with_traces: bool = True,
            orbit_position: int | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """Every policy on the suite. Orbits are traced for the suite's ``orbit_position``-th scenario,
    or (None) for ``ORBIT_SCENARIO`` if the suite has it."""
    if orbit_position is None:
        orbit = next((s.index for s in scenarios if all(getattr(s, k) == v for k, v in ORBIT_SCENARIO.items())), None)
        position = None if orbit is None else [s.index for s in scenarios].index(orbit)
    else:
        position = orbit_position
    report: dict[str, Any] = {"scenarios": len(scenarios), "suite": [asdict(s) | {"seed": s.seed} for s in scenarios],
                              "suite_env_kwargs": suite_env_kwargs(scenarios),
                              "orbit_scenario": None if position is None else asdict(scenarios[position]), "policies": {}, "groups": {}, "episodes": {}, "paired_with_lqr": {}}
    traces = {}
    all_results: dict[str, list[EpisodeResult]] = {}
    for p in policies:
        results, trace = run_policy(p, scenarios, position if with_traces else None)
        all_results[p.name] = results
        report["policies"][p.name] = summarise(results)
        report["policies"][p.name]["action_mode"] = p.action_mode
        report["policies"][p.name]["env_kwargs"] = dict(p.env_kwargs)
        report["policies"][p.name]["ci95"] = confidence_intervals(results)
        report["groups"][p.name] = groups(scenarios, results)
        report["episodes"][p.name] = [asdict(r) for r in results]
        if trace is not None:
            traces[p.name] = trace
    if "lqr" in all_results:
        for name, results in all_results.items():
            if name != "lqr":
                report["paired_with_lqr"][name] = paired_with(results, all_results["lqr"])
    return report, traces


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--policies", default=None, help="comma-separated: baselines 'lqr', 'lqr-scheduled', 'lqr-unbalance-rejection' and/or train.py model .zip paths (loaded "
                                                      "without unpickling, see agents/common.py); "
                                                      "default: lqr and every agents/policies/*/model.zip")
    ap.add_argument("--scenarios", default="standard", metavar="|".join(TIERS) + "|FILE.json",
                    help="suite: standard (= full, 72 episodes, default), hard (48, 120-150 Hz, 500-1500 g mm, "
                         "0.1-0.5 s, model mismatch per episode), hard-nominal (the same without mismatch), quick (a subset of each, 24), or a JSON list of reset-option objects with an "
                         "optional 'seed' (agents/scenarios.py)")
    ap.add_argument("--limit", type=int, default=None, help="only the first N scenarios of the suite")
    ap.add_argument("--perturb-phase-deg", type=float, default=0.0,
                    help="round-off sensitivity run: shift every scenario's unbalance phase by this many degrees "
                         "(e.g. 1e-7: the state at power return moves by ~1e-12 m); compare with an unperturbed run")
    ap.add_argument("--json", type=Path, default=None, help="write the report as JSON")
    ap.add_argument("--plots", type=Path, default=None, help="write plots into this folder (needs matplotlib)")
    ap.add_argument("--orbit-scenario", type=int, default=None, metavar="N",
                    help="plot the orbits of the suite's N-th scenario (0-based; default: the standard suite's "
                         "150 Hz / 1000 g mm / 150 ms / 0 deg one, if the suite has it)")
    args = ap.parse_args(argv)
    try:
        scenarios = scenario_suite(args.scenarios)
    except ValueError as e:
        ap.error(str(e))
    if args.perturb_phase_deg != 0.0:
        from dataclasses import replace

        if not (abs(args.perturb_phase_deg) < 1.0):
            ap.error(f"--perturb-phase-deg: expected a small shift below 1 degree, got {args.perturb_phase_deg}")
        scenarios = [replace(s, phase_deg=None if s.phase_deg is None else s.phase_deg + args.perturb_phase_deg)
                     for s in scenarios]
    if args.limit is not None:
        if args.limit < 1:
            ap.error(f"--limit: expected >= 1, got {args.limit}")
        scenarios = scenarios[: args.limit]
    if args.orbit_scenario is not None and not 0 <= args.orbit_scenario < len(scenarios):
        ap.error(f"--orbit-scenario: expected 0 to {len(scenarios) - 1} (the suite has {len(scenarios)} scenarios), got {args.orbit_scenario}")
    # Outputs first: a bad path must fail now, not after the whole suite has run.
    from rotor_gym.cli_checks import check_output_dir, check_output_file

    try:
        if args.json is not None:
            check_output_file(args.json, "--json", create_parent=True)
        if args.plots is not None:
            import importlib.util

            if importlib.util.find_spec("matplotlib") is None:
                raise ValueError("--plots: needs matplotlib (pip install 'rotor_gym[plot]')")
            check_output_dir(args.plots, "--plots")
        policies = parse_policies(args.policies)
    except ValueError as e:
        ap.error(str(e))
    report, traces = compare(policies, scenarios, with_traces=args.plots is not None, orbit_position=args.orbit_scenario)
    report["perturb_phase_deg"] = args.perturb_phase_deg
    print(f"RotorDrop-v0 comparison, {len(scenarios)} scenarios ({args.scenarios} suite), seeds from {EVAL_SEED_BASE}")
    print(markdown_table(report["policies"]))
    try:
        if args.json is not None:
            args.json.write_text(json.dumps(report, indent=2))
            print(f"wrote {args.json}")
        if args.plots is not None:
            for path in plot(report, traces, args.plots):
                print(f"wrote {path}")
    except OSError as e:
        print(f"compare.py: error: cannot write the output: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
