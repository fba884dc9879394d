"""The observation layout, as the Rust core writes it (rust/rotor-core/src/env/observation.rs):
blocks of entries with their units and normalisation, for p AMB axes."""

from __future__ import annotations

from functools import lru_cache
from typing import Any

from rotor_gym import _core

#: Observation bound: every entry is clipped to +-OBS_LIMIT.
OBS_LIMIT: float = _core.OBS_LIMIT
#: Spin normalisation (Hz): observation entry "spin" = Omega / (2 pi SPIN_REFERENCE_HZ).
SPIN_REFERENCE_HZ: float = _core.SPIN_REFERENCE_HZ


@lru_cache(maxsize=None)
def _layout(p: int, n_generalised: int, privileged: bool) -> tuple[dict[str, Any], ...]:
    return tuple(_core.observation_layout(p, n_generalised, privileged))


def layout(p: int, n_generalised: int = 0, privileged: bool = False) -> list[dict[str, Any]]:
    """Blocks (name, start, len, unit, normalised_by, description) in order."""
    return [dict(b) for b in _layout(p, n_generalised, privileged)]


def index(p: int, name: str) -> int:
    """First index of block ``name`` ("sensors", "sensor_rates", "currents", "spin",
    "power_on", "time_since_power", "state_q", "state_v")."""
    for b in _layout(p, 0, False):
        if b["name"] == name:
            return int(b["start"])
    raise KeyError(f"observation block {name!r}: expected one of {[b['name'] for b in _layout(p, 0, False)]}")
