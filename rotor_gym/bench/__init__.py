"""The benchmark suite (``rotor-gym bench [--json]``): every figure and the baseline it is
compared with are measured in the same run, each timing in a fresh subprocess with its thread
count fixed (``RAYON_NUM_THREADS`` and the BLAS thread variables).

Sections (names for ``--skip``):

``env``
    Env-steps/s of ``RotorDrop-v0`` in residual mode with zero actions (the LQR baseline in
    charge): the single env through ``gymnasium.make`` and ``gymnasium.make_vec`` for each
    ``--sizes`` at each ``--threads``, the median of ``--repeats`` windows of at least
    ``--min-time`` s and ``min_steps`` vector steps after a warm-up; plus the ratio to the
    lowest thread count per size. Two workloads:

    * ``levitated`` (every row): ``reset(options={"power_loss_s": 0, "unbalance_gmm": 0})``,
      so power never goes off and the LQR holds the rotor clear of the TDBs from the first step
      (with the default unbalance range a few % of the sampled envs rub the TDBs even powered),
      and no truncation inside the windows: each env-step is one 1 ms control period out of
      contact, the same for every batch size and the case of the FLOP count. (A drop reset
      simulates 30–210 ms with contact, ~0.1 s of wall time per env: 1024 of them would not fit
      the time budget.)
    * ``episodes`` (single env only): the registered defaults — 300-step episodes, each reset
      simulating the settle and a 20–200 ms drop — inside the timed windows.

``drop``
    The paper drop (levitated at 50 Hz, power cut, 0.5 s) on one core: real-time factor
    simulated / wall time of the reduced model (code default and faster configurations; median
    of ``drop_repeats``) and of the full-order model (one run), and per reduced configuration
    the largest relative deviation of the per-TDB peak force from the full model of this run.

``numpy``
    ``rotor_gym.crosscheck.compare_timing`` on the first ``numpy_window_s`` of the same drop:
    NumPy/SciPy and Rust wall time per simulated second on the identical window and model.

``memory``
    Accounted heap (``EnvBatch.heap_bytes()``) and measured RSS (``VmRSS``) per env and per
    model, from fresh processes: a bare ``import rotor_gym``, ``make_vec`` with N = 1 and with
    N = ``memory_envs``, each after a levitated reset and a few steps.

``flops``
    Analytical FLOP count (2 per multiply-add; dense kernels plus vector updates) of one
    env-step out of contact — HHT-α substeps, or the exact free-flight period map when the core
    has it — times the measured env-steps/s, against NumPy's float64 matmul GFLOP/s on the same
    threads (the machine peak).

Also: the machine (CPU, cores, load average at start and end, versions, date), the targets with
``met`` flags, and the suite's total wall time.

One module per section (``env``, ``drop``, ``numpy_ratio``, ``memory``, ``flops``), plus
``settings`` (what runs, the targets), ``workers`` (fresh-process runner), ``machine``,
``report`` (targets and tables), ``suite`` and ``cli``.
"""

from rotor_gym.bench.cli import add_parser, run, settings_from
from rotor_gym.bench.flops import (ModelDims, control_period_flops, env_model_dims, env_step_flops,
                                   free_flight_period_flops, hht_step_flops)
from rotor_gym.bench.report import format_tables, targets
from rotor_gym.bench.settings import (FULL_CONFIG, LEVITATED_RESET, REDUCED_CONFIGS, SECTIONS, Settings)
from rotor_gym.bench.suite import run_suite

__all__ = ["FULL_CONFIG", "LEVITATED_RESET", "REDUCED_CONFIGS", "SECTIONS", "ModelDims", "Settings", "add_parser",
           "control_period_flops", "env_model_dims", "env_step_flops", "format_tables", "free_flight_period_flops",
           "hht_step_flops", "run", "run_suite", "settings_from", "targets"]
