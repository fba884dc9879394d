"""Scenario suites of ``agents/compare.py``: the tiers ``standard`` (alias ``full``), ``hard`` and
``quick``, and suites from a JSON file, every scenario with its own held-out seed.

A scenario is a set of ``RotorDrop-v0`` reset options (``speed_hz``, ``unbalance_gmm``,
``phase_deg``, ``power_loss_s``, the range forms such as ``speed_range_hz``, ``fault_mode``) and
a seed; a value left out is drawn by the env from its default range with that seed.

Seeds (all ≥ ``EVAL_SEED_BASE``, disjoint from every training seed, asserted):

* ``standard``: ``EVAL_SEED_BASE + i`` — unchanged since the first suite, for continuity;
* ``hard``: ``EVAL_SEED_BASE + 100_000 + i``;
* a file: the scenario's ``"seed"`` if given (must be ≥ ``TRAIN_SEED_LIMIT``), else
  ``EVAL_SEED_BASE + 200_000 + i``.

The ``hard`` tier (48 scenarios) covers the band where the closed loop's least-damped mode
(≈ 135 Hz) meets the running speed: speeds 120–150 Hz evenly (0.64 Hz apart), unbalance
500–1500 g mm, power loss 0.1–0.5 s, phase 0–360°, the last three from a Kronecker
(golden-ratio) low-discrepancy sequence — deterministic on every platform and NumPy version —
and model mismatch drawn per episode (:data:`MISMATCH`: the env's domain-randomisation ranges,
drawn in Rust from the plant stream of the scenario's seed, so the same on every run; the
controllers keep the nominal model). ``hard-nominal`` is the same 48 scenarios and seeds
without mismatch (the hard tier of the first runs, kept for continuity): the plant stream is
separate from the episode's, so speed, unbalance, phase, loss and sensor-noise seed are equal
and the two tiers pair episode by episode.

Calibration (docs/results.md, "Hard tier with model mismatch"): the ranges were set from the
issue's examples and typical AMB tolerances (k_i, k_s ±10 %, i_max ±10 %, sensor bias ±5 µm =
2.5 % of the 0.2 mm clearance, noise up to 2 µm, TDB support ±30 %) with μ_d 0.05–0.2 first:
the LQR succeeded in 16 of 48, but 16 of the 48 drops went into dry whirl above the 100 kN limit
before power returned (lost for every controller). With μ_d 0.05–0.15 (the rotor file's 0.1
± 50 %) 6 of 48 are lost before power returns and the LQR succeeds in 17 of 48 (0.35), inside
the 30–80 % the tier must have for the strongest classical baseline; this is the tier.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.common import EVAL_SEED_BASE, TRAIN_SEED_LIMIT
from rotor_gym.envs.config import reset_option_keys

TIERS = ("standard", "full", "hard", "hard-nominal", "quick")
HARD_SEED_OFFSET = 100_000
FILE_SEED_OFFSET = 200_000
#: Reset option names a scenario may set (the env's ``reset(options=...)`` keys).
OPTION_KEYS = reset_option_keys()


@dataclass(frozen=True)
class Scenario:
    """One episode of a suite. The four named values are the fixed-value options (None: drawn
    by the env); ``extra`` holds any other reset options (range forms, ``fault_mode``)."""

    index: int
    speed_hz: float | None
    unbalance_gmm: float | None
    power_loss_s: float | None
    phase_deg: float | None
    tier: str = "standard"
    seed_override: int | None = None
    extra: tuple[tuple[str, Any], ...] = field(default=())

    @property
    def seed(self) -> int:
        if self.seed_override is not None:
            return self.seed_override
        offset = {"standard": 0, "hard": HARD_SEED_OFFSET, "hard-nominal": HARD_SEED_OFFSET}.get(self.tier, FILE_SEED_OFFSET)
        return EVAL_SEED_BASE + offset + self.index

    @property
    def loss(self) -> str:
        if self.power_loss_s is None:
            return "drawn"
        return "short" if self.power_loss_s < 0.1 else "long"

    def options(self) -> dict[str, Any]:
        named = {"speed_hz": self.speed_hz, "unbalance_gmm": self.unbalance_gmm, "power_loss_s": self.power_loss_s,
                 "phase_deg": self.phase_deg}
        return {**{k: v for k, v in named.items() if v is not None}, **dict(self.extra)}


def standard_suite(phases: tuple[float, ...] = (0.0, 90.0, 180.0, 270.0)) -> list[Scenario]:
    """50/100/150 Hz × 0/500/1000 g mm × 50/150 ms × phases (72 with four phases)."""
    out = []
    for speed in (50.0, 100.0, 150.0):
        for unbalance in (0.0, 500.0, 1000.0):
            for loss in (0.05, 0.15):
                for phase in phases:
                    out.append(Scenario(len(out), speed, unbalance, loss, phase))
    return out


#: Model mismatch of the ``hard`` tier: domain-randomisation ranges (env argument names), drawn
#: per episode by the env (units: scales of the rotor file's value, m, friction coefficient).
MISMATCH: dict[str, tuple[float, float]] = {
    "amb_current_stiffness_scale_range": (0.9, 1.1),
    "amb_negative_stiffness_scale_range": (0.9, 1.1),
    "amb_max_current_scale_range": (0.9, 1.1),
    "sensor_bias_range_m": (-5e-6, 5e-6),
    "sensor_noise_range_m": (0.0, 2e-6),
    "tdb_support_stiffness_scale_range": (0.7, 1.3),
    "tdb_support_damping_scale_range": (0.7, 1.3),
    "tdb_friction_dynamic_range": (0.05, 0.15),
}


#: Env constructor arguments of a tier (the same for every controller): the ``hard`` tier applies
#: the force limit to the power loss simulated in reset (``force_limit_in_reset``). With mismatch,
#: some drops there run into dry whirl above the 100 kN limit before power returns; the episode is
#: lost for every controller either way, and simulating the destroyed TDB on costs up to minutes
#: per drop (bisected substeps). ``hard-nominal`` and ``standard`` keep the defaults (continuity).
TIER_ENV_KWARGS: dict[str, dict[str, Any]] = {"hard": {"force_limit_in_reset": True}}


def suite_env_kwargs(scenarios: list[Scenario]) -> dict[str, Any]:
    """The env arguments of a suite: its tier's (:data:`TIER_ENV_KWARGS`); a suite mixing tiers
    (``quick``) takes every tier's that agree, and refuses ones that conflict."""
    out: dict[str, Any] = {}
    for tier in dict.fromkeys(s.tier for s in scenarios):
        for k, v in TIER_ENV_KWARGS.get(tier, {}).items():
            if out.setdefault(k, v) != v:
                raise ValueError(f"suite mixes tiers with different {k!r}")
    return out


def hard_suite(n: int = 48, mismatch: bool = True) -> list[Scenario]:
    """See the module docs (``mismatch=False``: the ``hard-nominal`` tier)."""
    golden = (0.6180339887498949, 0.4142135623730951, 0.7320508075688772)  # frac(phi), frac(sqrt2), frac(sqrt3)
    extra = tuple(sorted(MISMATCH.items())) if mismatch else ()
    tier = "hard" if mismatch else "hard-nominal"
    out = []
    for k in range(n):
        u = [math.modf((k + 1) * g)[0] for g in golden]
        out.append(Scenario(k, round(120.0 + 30.0 * k / (n - 1), 6), round(500.0 + 1000.0 * u[0], 3),
                            round(0.1 + 0.4 * u[1], 4), round(360.0 * u[2], 3), tier=tier, extra=extra))
    return out


def quick_suite() -> list[Scenario]:
    """A small subset of each tier, for tests: the standard suite at phase 0 (18) and the first
    6 hard scenarios (their own seeds)."""
    return standard_suite(phases=(0.0,)) + hard_suite()[:6]


def load_suite(path: Path) -> list[Scenario]:
    """A JSON list of objects whose keys are reset option names plus an optional ``"seed"``.
    Errors name the entry and the key."""
    try:
        data = json.loads(Path(path).read_text())
    except OSError as e:
        raise ValueError(f"--scenarios {path}: cannot read it ({e.strerror})") from None
    except (ValueError, UnicodeDecodeError) as e:
        raise ValueError(f"--scenarios {path}: not valid JSON ({e})") from None
    if not isinstance(data, list) or not data:
        raise ValueError(f"--scenarios {path}: expected a non-empty JSON list of scenario objects")
    out = []
    for i, entry in enumerate(data):
        where = f"--scenarios {path}: entry {i}"
        if not isinstance(entry, dict):
            raise ValueError(f"{where}: expected an object of reset options, got {type(entry).__name__}")
        unknown = sorted(set(entry) - set(OPTION_KEYS) - {"seed"})
        if unknown:
            raise ValueError(f"{where}: unknown key {unknown[0]!r}; expected reset option names ({', '.join(OPTION_KEYS)}) or 'seed'")
        seed = entry.get("seed")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or not TRAIN_SEED_LIMIT <= seed < 2**63):
            raise ValueError(f"{where}: key 'seed': expected an integer from {TRAIN_SEED_LIMIT} (held out from training) "
                             f"to 2**63 - 1, got {seed!r}")
        named = {k: entry[k] for k in ("speed_hz", "unbalance_gmm", "power_loss_s", "phase_deg") if k in entry}
        for k, v in named.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{where}: key {k!r}: expected a finite number, got {v!r}")
        extra = tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in entry.items()
                             if k not in named and k != "seed"))
        out.append(Scenario(i, *(float(named[k]) if k in named else None
                                 for k in ("speed_hz", "unbalance_gmm", "power_loss_s", "phase_deg")),
                            tier="file", seed_override=seed, extra=extra))
    seeds = [s.seed for s in out]
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"--scenarios {path}: two scenarios share a seed; give each its own (or leave 'seed' out)")
    return out


def scenario_suite(kind: str) -> list[Scenario]:
    """A tier by name, or a suite from a ``.json`` file."""
    if kind in ("standard", "full"):
        return standard_suite()
    if kind == "hard":
        return hard_suite()
    if kind == "hard-nominal":
        return hard_suite(mismatch=False)
    if kind == "quick":
        return quick_suite()
    if kind.endswith(".json"):
        return load_suite(Path(kind))
    raise ValueError(f"--scenarios: expected one of {', '.join(TIERS)} or a FILE.json, got {kind!r}")
