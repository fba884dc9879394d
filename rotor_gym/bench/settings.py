"""What the suite measures and the issue's targets (the default run and the quick smoke run)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

SECTIONS = ("env", "drop", "numpy", "memory", "flops", "rl", "modal")

#: The issue's targets.
REALTIME_TARGET = 100.0  # reduced-model paper drop, x faster than real time (README)
PEAK_FORCE_TOLERANCE = 0.02  # reduced vs full model, relative, every TDB
NUMPY_SPEEDUP_TARGET = 300.0  # Rust vs the NumPy/SciPy re-implementation
MEMORY_TARGET_BYTES = 16 * 1024  # per env
THROUGHPUT_TARGET = 500_000.0  # env-steps/s of make_vec(THROUGHPUT_TARGET_ENVS) on 2 threads
THROUGHPUT_TARGET_ENVS = 256
THREAD_SCALING_TARGET = 1.8  # 2 threads vs 1 at THROUGHPUT_TARGET_ENVS
#: Issue 13's targets (section ``rl``).
RL_RANDOM_TARGET = 20_000.0  # env-steps/s, make_vec(64), random direct actions, default episodes, 2 threads
RL_FIRST_RESET_TARGET = 1.0  # s, first reset of make_vec(256)
RL_CARTPOLE_TARGET = 0.7  # levitated make_vec(256) vs CartPoleVectorEnv(256)
RL_DROP_TARGET = 30.0  # x real time, paper drop 150 Hz / 500 g mm, 1 thread
RL_STALL_TARGET = 0.05  # "no stall visible in the throughput": slowest step - median <= 5 % of a 300-step episode's wall time
MODAL_TARGETS_S = {250: 2.0, 500: 5.0}  # s, damped Rotor.modal by element count, 1 thread

#: The paper drop scenario.
DROP_ROTOR = "paper"
DROP_SPEED_HZ = 50.0

#: Reduced-model configurations of the drop section, timed against the full model.
REDUCED_CONFIGS = (
    {"label": "reduced, code default", "modes": None, "substeps": None,
     "validation": "the code default: 32 modes / 10 substeps (docs/convergence.md)"},
    {"label": "reduced, 32 modes / 5 substeps", "modes": 32, "substeps": 5,
     "validation": "validated in docs/convergence.md: peaks within 0.04 % of the full model at 1e-11 m, "
                   "0/16 early stops at 150 Hz / 500 g mm"},
    {"label": "reduced, 16 modes / 5 substeps", "modes": 16, "substeps": 5,
     "validation": "not in the convergence study (16 modes / 10 substeps is: peaks within 0.1 %)"},
)
FULL_CONFIG = {"label": "full-order, default tolerance", "tolerance": None,
               "validation": "the baseline of the peak-force deviations (tolerance: core default, 1e-9 m)"}

#: Reset options of the levitated workload, per env id.
LEVITATED_RESET = {"RotorDrop-v0": {"power_loss_s": 0.0, "unbalance_gmm": 0.0}, "RotorDrop-v1": {"power_loss_s": 0.0, "unbalance_gmm": 0.0},
                   "RotorLevitate-v0": {"unbalance_gmm": 0.0}}
NO_TRUNCATION = 10**9


@dataclass(frozen=True)
class Settings:
    """What the suite runs; ``Settings()`` is the default run, :meth:`quick_run` the smoke test."""

    env_id: str = "RotorDrop-v0"
    sizes: tuple[int, ...] = (1, 16, 64, 256, 1024)
    threads: tuple[int, ...] = (1, 2)
    repeats: int = 3
    min_time: float = 0.5  # s per window
    min_steps: int = 3  # vector steps per window
    big_batch: int = 1024  # from this num_envs on, at most big_batch_repeats windows
    big_batch_repeats: int = 2
    episode_min_time: float = 1.5  # s per window of the episodes workload
    episode_sizes: tuple[int, ...] = (64,)  # make_vec sizes also run on the episodes workload
    one_speed_sizes: tuple[int, ...] = (256,)  # make_vec sizes also run levitated at one speed
    episode_vector_steps: int = 601  # two 300-step episodes plus their NEXT_STEP autoreset steps
    drop_duration: float = 0.5
    drop_repeats: int = 3
    numpy_window: float = 0.03
    numpy_repeats: int = 3
    memory_envs: int = 256
    memory_steps: int = 5
    flops_envs: int = 256
    matmul_size: int = 1024
    matmul_repeats: int = 10
    rl_envs: int = 64  # section rl: random direct actions
    rl_steps: int = 600
    rl_reset_envs: int = 256
    rl_levitated_envs: int = 256
    rl_stall_steps: int = 604  # two 300-step episodes, their autoreset steps and two more
    rl_drop_duration: float = 0.5
    modal_elements: tuple[int, ...] = (250, 500)  # section modal
    modal_modes: int = 8
    modal_repeats: int = 3
    quick: bool = False

    @classmethod
    def quick_run(cls, **overrides: Any) -> "Settings":
        """A smoke version of every section (seconds, not minutes; the figures are not meaningful)."""
        base = dict(sizes=(1, 4), repeats=1, min_time=0.05, min_steps=2, big_batch_repeats=1, episode_min_time=0.1,
                    episode_sizes=(4,), episode_vector_steps=3, one_speed_sizes=(4,),
                    drop_duration=0.02, drop_repeats=1, numpy_window=0.003, numpy_repeats=1, memory_envs=32,
                    memory_steps=2, flops_envs=4, matmul_size=256, matmul_repeats=3, rl_envs=4, rl_steps=3, rl_reset_envs=4,
                    rl_levitated_envs=4, rl_stall_steps=3, rl_drop_duration=0.005, modal_elements=(250,), modal_repeats=1, quick=True)
        return cls(**{**base, **overrides})

    def repeats_for(self, num_envs: int) -> int:
        return min(self.repeats, self.big_batch_repeats) if num_envs >= self.big_batch else self.repeats
