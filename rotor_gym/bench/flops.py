"""Section ``flops``: analytical FLOPs per env-step and achieved GFLOP/s against the matmul peak."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from rotor_gym.bench.env import env_throughput
from rotor_gym.bench.settings import Settings
from rotor_gym.bench.workers import median, run_worker

_MATMUL_WORKER = r"""
import json, sys, time
import numpy as np
spec = json.loads(sys.argv[1])
n = spec["size"]
a, b = np.random.default_rng(0).standard_normal((2, n, n))
a @ b
rates = []
for _ in range(spec["repeats"]):
    started = time.perf_counter()
    a @ b
    rates.append(2.0 * n ** 3 / (time.perf_counter() - started) / 1e9)
print(json.dumps(rates))
"""


@dataclass(frozen=True)
class ModelDims:
    """Sizes that set the cost of one env-step (reduced model of the env)."""

    n: int  # generalised coordinates (rows of M)
    n_local: int  # local physical DoFs (rows of P)
    n_nl: int  # nonlinear local DoFs (rows of P_n: TDB x, y)
    n_tdb_dofs: int  # 2 per TDB
    n_currents: int  # AMB current channels
    n_sensors: int  # sensor channels
    n_controller: int  # state of the baseline controller
    substeps: int  # HHT steps per env control period
    control_period_s: float


def env_model_dims(env_id: str) -> ModelDims:
    """The dimensions of the env's reduced model and baseline controller."""
    import gymnasium

    from rotor_gym.simulation import Simulation

    env = gymnasium.make(env_id, action_mode="residual").unwrapped
    substeps = env._batch.substeps
    sim = Simulation(env.rotor, 0.0, "reduced", modes=env.args.modes, substeps=substeps,
                     control_period=env.args.control_period_s)
    d = sim.model_data()
    ctrl = env.baseline_design.controller_matrices()
    return ModelDims(n=len(d["M"]), n_local=len(d["P"]), n_nl=len(d["nonlinear_rows"]), n_tdb_dofs=2 * len(env.rotor.tdbs),
                     n_currents=len(sim.currents), n_sensors=len(sim.sensors()), n_controller=len(ctrl["a"]),
                     substeps=substeps, control_period_s=env.args.control_period_s)


def hht_step_flops(d: ModelDims) -> dict[str, int]:
    """One HHT-α step out of contact (``Hht::step`` in rust/rotor-core/src/sim/hht.rs, error
    estimate off as for the reduced model, then ``Simulation::refresh_tdb_forces``)."""
    n = d.n
    return {
        "M q_pred (rhs)": 2 * n * n,
        "D (kw q_pred - v_pred) (rhs)": 2 * n * n,
        "P^T f_local (rhs)": 2 * d.n_local * n,
        "S^-1 rhs (q0)": 2 * n * n,
        "P_n q_pred, P_n v_pred, P_n q0": 3 * 2 * d.n_nl * n,
        "Z F (q1 += c Z F, also with F = 0)": 2 * n * d.n_nl,
        "M a1 (memory term)": 2 * n * n,
        "TDB refresh: P_tdb q, P_tdb v": 2 * 2 * d.n_tdb_dofs * n,
        "vector updates (10 axpy/scale of length n)": 10 * 2 * n,
    }


def free_flight_period_flops(d: ModelDims, checkpoints: int = 10) -> dict[str, int]:
    """One control period by the exact free-flight map (``FreeFlight::advance`` in
    rust/rotor-core/src/sim/free_flight.rs, then ``Simulation::set_state``, which rebuilds the
    HHT state: ``Hht::initial_state`` and the TDB refresh). Augmented state
    N = 2n + 2 (unbalance phasor) + 1 (constant) + n_currents."""
    n, big = d.n, 2 * d.n + 3 + d.n_currents
    return {
        "Phi z (2n x N)": 2 * 2 * n * big,
        "checkpoint rows ((K-1) n_tdb_dofs x N)": 2 * (checkpoints - 1) * d.n_tdb_dofs * big,
        "P_tdb q, P_tdb q1 (clearance check)": 2 * 2 * d.n_tdb_dofs * n,
        "set_state: P^T f_local": 2 * d.n_local * n,
        "set_state: P_n q, P_n v, P_n^T F": 3 * 2 * d.n_nl * n,
        "set_state: D v, K q, M^-1 memory": 3 * 2 * n * n,
        "set_state: TDB refresh": 2 * 2 * d.n_tdb_dofs * n,
    }


def control_period_flops(d: ModelDims) -> dict[str, int]:
    """Per env-step, either path: the new zero-order hold (``Simulation::set_currents``: force
    jump P^T df and M^-1 P^T df), the sensors and the baseline controller (``LinearController``)."""
    nc, m, p = d.n_controller, d.n_currents, d.n_sensors
    return {
        "set_currents: P^T df, (M^-1 P^T) df": 2 * 2 * d.n_local * d.n,
        "sensors P_s q": 2 * p * d.n,
        "controller output C x + D y": 2 * m * nc + 2 * m * p,
        "controller update A x + B_y y + B_u u": 2 * nc * nc + 2 * nc * p + 2 * nc * m,
    }


def env_step_flops(d: ModelDims, path: str) -> int:
    """FLOPs of one env-step (one control period) out of contact on ``path`` ('hht': ``substeps``
    HHT steps; 'free_flight': the period map)."""
    if path == "hht":
        integration = d.substeps * sum(hht_step_flops(d).values())
    elif path == "free_flight":
        integration = sum(free_flight_period_flops(d).values())
    else:
        raise ValueError(f"path: expected 'hht' or 'free_flight', got {path!r}")
    return integration + sum(control_period_flops(d).values())


def free_flight_available() -> bool:
    """Whether the env integrates free-flight periods with the exact map (default on when the
    core and the env arguments have it)."""
    from rotor_gym import _core
    from rotor_gym.envs.config import task_defaults

    return task_defaults("drop").get("exact_free_flight") is True and hasattr(_core.Simulation, "free_periods")


def matmul_peak(s: Settings, threads: int) -> dict[str, Any]:
    """NumPy float64 matmul GFLOP/s on ``threads`` BLAS threads (best and median of the repeats)."""
    rates = run_worker(_MATMUL_WORKER, {"size": s.matmul_size, "repeats": s.matmul_repeats}, threads)
    return {"threads": threads, "matmul_size": s.matmul_size, "repeats": len(rates),
            "best_gflops": max(rates), "median_gflops": median(rates)}


def flops_section(s: Settings, env_rows: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """FLOP counts per env-step and achieved GFLOP/s against the matmul peak. The levitated env
    rates of the ``env`` section are reused when it ran; the HHT path is measured separately
    (``exact_free_flight=False``) when the free-flight map is the default."""
    dims = env_model_dims(s.env_id)
    paths = ["free_flight", "hht"] if free_flight_available() else ["hht"]
    peaks = {t: matmul_peak(s, t) for t in s.threads}
    cases = [("single", 1, min(s.threads))] + [("vector", s.flops_envs, t) for t in s.threads]
    achieved = []
    for path in paths:
        kwargs = {} if path == paths[0] else {"exact_free_flight": False}
        flops = env_step_flops(dims, path)
        for kind, n, t in cases:
            row = next((r for r in env_rows or [] if not kwargs and r["workload"] == "levitated"
                        and (r["kind"], r["num_envs"], r["threads"]) == (kind, n, t)), None)
            rate = (row or env_throughput(s, kind, n, t, "levitated", kwargs))["median_steps_per_s"]
            gflops = flops * rate / 1e9
            achieved.append({"path": path, "kind": kind, "num_envs": n, "threads": t, "env_steps_per_s": rate,
                             "flops_per_env_step": flops, "gflops": gflops, "peak_gflops": peaks[t]["best_gflops"],
                             "fraction_of_peak": gflops / peaks[t]["best_gflops"],
                             "rate_from": "env section" if row else "measured here"})
    counts = {"hht_step": hht_step_flops(dims), "control_period": control_period_flops(dims)}
    if "free_flight" in paths:
        counts["free_flight_period"] = free_flight_period_flops(dims)
    return {"dims": dataclasses.asdict(dims), "default_path": paths[0],
            "convention": "2 FLOPs per multiply-add; dense mat-vec products plus vector updates, out of contact "
                          "(contact steps add the Newton iteration)",
            "counts": {k: {**v, "total": sum(v.values())} for k, v in counts.items()},
            "per_env_step": {p: env_step_flops(dims, p) for p in paths},
            "hht_step_total": sum(hht_step_flops(dims).values()),
            "peak": list(peaks.values()), "peak_baseline": "NumPy float64 matmul, best of the repeats, same thread count",
            "achieved": achieved}
