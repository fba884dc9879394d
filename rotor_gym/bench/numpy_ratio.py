"""Section ``numpy``: Rust against the NumPy/SciPy re-implementation (``rotor_gym.crosscheck``)."""

from __future__ import annotations

from typing import Any

from rotor_gym.bench.settings import DROP_ROTOR, DROP_SPEED_HZ, NUMPY_SPEEDUP_TARGET, Settings
from rotor_gym.bench.workers import median, run_worker

_NUMPY_WORKER = r"""
import json, sys
from rotor_gym import Rotor
from rotor_gym.crosscheck import compare_timing
spec = json.loads(sys.argv[1])
rotor = Rotor.preset(spec["rotor"])
print(json.dumps([compare_timing(rotor, spec["speed_hz"], 0.0, 0.0, spec["window_s"]) for _ in range(spec["repeats"])]))
"""


def _simulation_default(name: str) -> Any:
    """A default argument of :class:`rotor_gym.Simulation` (the crosscheck's Rust side uses them)."""
    from rotor_gym import _core

    return _core.simulation_defaults()[name]


def numpy_section(s: Settings) -> dict[str, Any]:
    """Rust against the NumPy/SciPy re-implementation on the first ``numpy_window`` s of the drop."""
    spec = {"rotor": DROP_ROTOR, "speed_hz": DROP_SPEED_HZ, "window_s": s.numpy_window, "repeats": s.numpy_repeats}
    runs = run_worker(_NUMPY_WORKER, spec, threads=1)
    numpy_s, rust_s = median([r["numpy_s"] for r in runs]), median([r["rust_s"] for r in runs])
    simulated = runs[0]["periods"] * _simulation_default("control_period")
    speedup = numpy_s / rust_s
    return {"scenario": f"{DROP_ROTOR} drop at {DROP_SPEED_HZ:g} Hz, first {s.numpy_window * 1e3:g} ms after the power cut",
            "model": "reduced, code default (32 modes / 10 substeps)", "threads": 1, "repeats": len(runs),
            "periods": runs[0]["periods"], "steps": runs[0]["steps"], "simulated_s": simulated,
            "numpy_wall_s": [r["numpy_s"] for r in runs], "rust_wall_s": [r["rust_s"] for r in runs],
            "numpy_s_per_simulated_s": numpy_s / simulated, "rust_s_per_simulated_s": rust_s / simulated,
            "numpy_us_per_step": 1e6 * numpy_s / runs[0]["steps"], "rust_us_per_step": 1e6 * rust_s / runs[0]["steps"],
            "rust_speedup_vs_numpy": speedup, "baseline": "rotor_gym.crosscheck (NumPy/SciPy), identical window and model",
            "target": NUMPY_SPEEDUP_TARGET, "met": speedup >= NUMPY_SPEEDUP_TARGET,
            "max_tdb_displacement_difference_m": max(r["max_tdb_displacement_difference_m"] for r in runs)}
