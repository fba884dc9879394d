"""What the convergence study runs: the cases, the thresholds and the three run sizes."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

TDBS = ["TDB-CD1", "TDB-CD2", "TDB-ES"]
CLEARANCE = 2.0e-4  # m, all three TDBs of the paper preset
SEP_THRESHOLD = 0.01 * CLEARANCE  # m, 2 um: trajectories have "separated" beyond this
CASES = [(50.0, 0.0), (50.0, 500.0), (150.0, 0.0), (150.0, 500.0)]  # (Hz, g mm), phase 0


@dataclass
class Config:
    """One run size of the study. ``vars(config)`` (minus ``check_duration``) is stored in
    ``results.json`` under ``config``; use `Config.study` or `Config.quick_run`."""

    quick: bool
    duration: float                  # s, every drop unless stated
    tolerances: list[float]          # m, full-model tolerance sweep
    ref_tol: float                   # m, full-model reference (chosen in docs/convergence.md)
    check_tol: float                 # m, ref_tol / 10 (as computed): defines the deterministic window
    check_duration: dict             # (Hz, g mm) -> s of the check_tol runs (full length at 50 Hz/0) ...
    check_duration_default: float    # s ... else long enough to see the separation
    modes: list[int]                 # reduced-model mode counts swept (10 substeps)
    substeps: list[int]              # reduced-model substeps swept (at the chosen modes)
    phases: list[float]              # deg, unbalance phases of the phase sweeps and the robustness grid
    sweep_second_tol: Optional[float]  # m, second full ensemble at 150 Hz (None: not run)
    growth_duration: float           # s, the growth check and its variants
    repeats: int                     # fresh runs per cost figure
    full_escalation_check: bool = False  # --full-escalation-check
    choice: Optional[tuple] = None   # --choice MODES SUBSTEPS: override the automatic choice (None: automatic)
    robust_grid: list[tuple] = field(default_factory=list)  # (modes, substeps) of the robustness check

    @classmethod
    def study(cls) -> "Config":
        """The study of docs/convergence.md (~16 min on one core)."""
        return cls(quick=False, duration=0.5, tolerances=[1e-8, 1e-9, 1e-10, 1e-11], ref_tol=1e-11, check_tol=1e-11 / 10,
                   check_duration={(50.0, 0.0): 0.5}, check_duration_default=0.2, modes=[8, 16, 24, 32, 48],
                   substeps=[5, 10, 20, 40], phases=[22.5 * k for k in range(16)], sweep_second_tol=1e-10,
                   growth_duration=1.0, repeats=3,
                   robust_grid=[(16, 10), (24, 10), (32, 5), (32, 10), (32, 20), (48, 10), (48, 20)])

    @classmethod
    def quick_run(cls) -> "Config":
        """``--quick``: 0.1 s drops, four phases (~40 s on one core)."""
        return cls(quick=True, duration=0.1, tolerances=[1e-8, 1e-9, 1e-10], ref_tol=1e-10, check_tol=1e-10 / 10,
                   check_duration={(50.0, 0.0): 0.1}, check_duration_default=0.1, modes=[8, 16, 32],
                   substeps=[5, 10, 20], phases=[0.0, 90.0, 180.0, 270.0], sweep_second_tol=None,
                   growth_duration=0.2, repeats=1, robust_grid=[(16, 10), (32, 10)])
