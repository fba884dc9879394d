"""The paper's dropdown study (paper §Procedure, Figs. 3-8, Table 2): levitate with the LQR
baseline from rest on the TDBs, cut the AMB power, and record the TDB loads; sweep speeds and
unbalance phases in parallel (Rust, rayon)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence

from rotor_gym import _core
from rotor_gym.lqr import LqrDesign, design_lqr
from rotor_gym.rotor import Rotor

#: Impacts are counted above this TDB load (N), as in the paper.
IMPACT_THRESHOLD_N = 10e3


@dataclass(frozen=True)
class DropdownResult:
    """One dropdown. ``to_dict()`` is ``rotor-gym dropdown --json``: the ``drop`` schema plus the
    levitation part."""

    speed_hz: float
    unbalance_gmm: float
    phase_deg: float
    tdb: dict[str, dict[str, float]]
    levitation: dict[str, Any]
    drop_time_s: float
    simulated_time_s: float
    steps: int
    diverged: str | None
    drop_trace: dict[str, Any] = field(repr=False)
    spin: dict[str, float] | None = None
    """Speed history of the drop with ``spin_down`` (see :class:`rotor_gym.simulation.DropResult`)."""

    def to_dict(self) -> dict[str, Any]:
        lev = {k: v for k, v in self.levitation.items() if k != "trace"}
        d = {"speed_hz": self.speed_hz, "unbalance_gmm": self.unbalance_gmm, "phase_deg": self.phase_deg,
             "tdb": self.tdb, "levitation": lev, "drop_time_s": self.drop_time_s,
             "simulated_time_s": self.simulated_time_s, "steps": self.steps, "diverged": self.diverged}
        if self.spin is not None:
            d["spin"] = self.spin
        return d


def _result(case: dict[str, Any], d: dict[str, Any]) -> DropdownResult:
    tdb = {t.pop("name"): t for t in d["tdb"]}
    return DropdownResult(case["speed_hz"], case["unbalance_gmm"], case["phase_deg"], tdb, d["levitation"],
                          d["drop_time_s"], d["simulated_time_s"], d["steps"], d["diverged"], d["drop_trace"],
                          d.get("spin"))


def dropdown_batch(rotor: Rotor, cases: Sequence[dict[str, float]], *, duration: float = 1.0, drop_at: float = 0.5,
                   designs: dict[float, LqrDesign] | None = None, model: str = "reduced",
                   progress: bool = False, substeps: int | None = None, **effects: Any) -> list[DropdownResult]:
    """Runs dropdown cases ({speed_hz, unbalance_gmm, phase_deg}) in parallel: rest on the TDBs,
    LQR levitation (designed at each case's speed), power loss at ``drop_at`` s, until
    ``duration`` s. Results are bit-identical to running the cases one by one. ``effects``:
    physics beyond the paper (:data:`rotor_gym.simulation.EFFECT_KEYS`, all off by default); the
    LQR is designed on the paper's model either way. ``substeps``: reduced-model integration steps
    per control period (None: the default, 10)."""
    from rotor_gym.simulation import effects_kwargs

    effects = effects_kwargs(effects)
    if not (duration > 0.0):
        raise ValueError(f"duration: expected a positive duration in s, got {duration}")
    if not rotor.ambs:
        raise ValueError(f"rotor: expected at least one [[amb]] entry to levitate '{rotor.name}', got none")
    if not (0.0 <= drop_at <= duration):
        raise ValueError(f"drop_at: expected a time between 0 and duration = {duration} s, got {drop_at}")
    designs = dict(designs or {})
    for speed in {float(c["speed_hz"]) for c in cases}:
        if speed not in designs:
            designs[speed] = design_lqr(rotor, speed_hz=speed)
    full = [{"speed_hz": float(c["speed_hz"]), "unbalance_gmm": float(c["unbalance_gmm"]),
             "phase_deg": float(c["phase_deg"]), "controller": designs[float(c["speed_hz"])].controller_matrices()}
            for c in cases]
    chunk = max(1, os.cpu_count() or 1) if progress else max(1, len(full))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(full), desc="dropdown cases", unit="case")
    out: list[DropdownResult] = []
    for start in range(0, len(full), chunk):
        part = full[start:start + chunk]
        reports = _core.dropdown_batch(rotor._core, part, drop_at, duration - drop_at, model=model, substeps=substeps, **effects)
        out.extend(_result(c, d) for c, d in zip(part, reports))
        if bar is not None:
            bar.update(len(part))
    if bar is not None:
        bar.close()
    return out


def dropdown(rotor: Rotor, speed_hz: float = 50.0, unbalance_gmm: float = 0.0, phase_deg: float = 0.0, *,
             duration: float = 1.0, drop_at: float = 0.5, design: LqrDesign | None = None,
             model: str = "reduced", **effects: Any) -> DropdownResult:
    """One dropdown (paper Figs. 4, 5, 7, 8); ``effects`` as for :func:`dropdown_batch`."""
    designs = {float(speed_hz): design} if design is not None else None
    case = {"speed_hz": speed_hz, "unbalance_gmm": unbalance_gmm, "phase_deg": phase_deg}
    return dropdown_batch(rotor, [case], duration=duration, drop_at=drop_at, designs=designs, model=model,
                          **effects)[0]


def sweep_cases(speeds_hz: Iterable[float], phases: int, unbalance_gmm: float) -> list[dict[str, float]]:
    """Cases of the paper's phase sweep: each speed x ``phases`` phases equally spaced over 360 deg."""
    if phases < 1:
        raise ValueError(f"phases: expected at least 1, got {phases}")
    return [{"speed_hz": float(s), "unbalance_gmm": float(unbalance_gmm), "phase_deg": 360.0 * k / phases}
            for s in speeds_hz for k in range(phases)]


def summarise(results: Sequence[DropdownResult]) -> dict[str, dict[str, Any]]:
    """Per speed: the critical TDB (largest force over all phases) and the most-loaded TDB (most
    impacts above 10 kN in one case)."""
    summary: dict[str, dict[str, Any]] = {}
    for speed in sorted({r.speed_hz for r in results}):
        rs = [r for r in results if r.speed_hz == speed]
        force = max(((t["peak_force_n"], name) for r in rs for name, t in r.tdb.items()))
        impacts = max(((t["impacts_over_10kn"], name) for r in rs for name, t in r.tdb.items()))
        summary[f"{speed:g}"] = {"critical_tdb": force[1], "max_force_n": force[0],
                                 "most_impacts_tdb": impacts[1], "max_impacts": impacts[0]}
    return summary
