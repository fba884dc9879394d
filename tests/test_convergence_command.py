"""``rotor-gym convergence --quick`` (the study of docs/convergence.md on 0.1 s drops, ~40 s):
the command writes results.json with every table and the figures, every number is finite, and
the reduced model agrees with the full reference as the study documents."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any, Iterator

import pytest

from rotor_gym.convergence.settings import CASES, TDBS

#: results.json: one entry per section of docs/convergence.md, plus the run's settings.
SECTIONS = ["config", "machine", "tolerance", "window", "modes", "substeps", "robustness", "choice", "cases",
            "phases", "growth", "cost", "study_wall_time_s"]
CASE_KEYS = [f"{s:g}Hz_{u:g}gmm" for s, u in CASES]
FIGURES = ["full_tolerance.png", "reduced_modes.png", "reduced_substeps.png", "growth_150Hz_500gmm.png",
           "phases_150Hz_500gmm.png", "phases_50Hz_500gmm.png"] + [
           f"{kind}_{ck}.png" for kind in ("orbits", "force", "window") for ck in CASE_KEYS]
#: The acceptance test of docs/convergence.md: every TDB peak within 2 % of the full reference.
ACCEPTANCE_PCT = 2.0
#: docs/convergence.md: with 32 modes the three deterministic cases agree within 0.05 % on every
#: peak (against 1e-11); --quick's reference is 1e-10, whose own peaks differ by up to 0.01 %.
THIRTY_TWO_MODES_PCT = 0.1
DETERMINISTIC = ["50Hz_0gmm", "50Hz_500gmm", "150Hz_0gmm"]  # 150 Hz / 500 g mm is chaotic


def _numbers(o: Any, path: str = "") -> Iterator[tuple[str, float]]:
    if isinstance(o, dict):
        for k, v in o.items():
            yield from _numbers(v, f"{path}.{k}")
    elif isinstance(o, list):
        for i, v in enumerate(o):
            yield from _numbers(v, f"{path}[{i}]")
    elif isinstance(o, (int, float)) and not isinstance(o, bool):
        yield path, float(o)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory) -> tuple[Path, dict, str]:
    pytest.importorskip("matplotlib")
    out = tmp_path_factory.mktemp("convergence")
    proc = subprocess.run([sys.executable, "-m", "rotor_gym", "convergence", "--quick", "--out", str(out)],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return out, json.loads((out / "results.json").read_text()), proc.stdout


def test_results_hold_every_table_with_finite_numbers(quick_run):
    out, R, stdout = quick_run
    assert list(R) == SECTIONS
    assert R["config"]["quick"] is True and R["config"]["duration"] == 0.1
    for section in ("window", "cases"):
        assert list(R[section]) == CASE_KEYS
    for section in ("tolerance", "modes", "substeps"):
        assert list(R[section]) == ["50Hz_0gmm", "150Hz_500gmm"]
    assert list(R["phases"]) == ["150Hz_500gmm", "50Hz_500gmm"]
    assert [row["modes"] for row in R["modes"]["50Hz_0gmm"]] == R["config"]["modes"]
    numbers = list(_numbers(R))
    assert len(numbers) > 500
    bad = [(p, v) for p, v in numbers if not math.isfinite(v)]
    assert not bad, bad[:10]
    for ck in CASE_KEYS:
        for n in TDBS:
            assert R["cases"][ck]["chosen"]["full"]["peak_force_n"][n] > 0
    # the markdown tables of the document are printed
    for heading in ("### Full model vs tolerance", "### Deterministic windows", "### Reduced model vs modes",
                    "### Four cases", "### Unbalance-phase statistics", "### Growth check", "### Cost"):
        assert heading in stdout


def test_figures_are_written(quick_run):
    out, _, _ = quick_run
    for name in FIGURES:
        png = out / name
        assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000, name


def test_reduced_model_agrees_with_the_full_reference_as_documented(quick_run):
    _, R, _ = quick_run
    choice = R["choice"]
    assert choice["modes"] == 32, choice  # no mode count passes the impact criterion: the largest swept
    for ck in DETERMINISTIC:
        for label in ("chosen", "modes16_substeps10"):
            row = R["cases"][ck][label]
            assert 0.03 <= row["window_s"] <= 0.1, (ck, row["window_s"])
            errs = row["peak_err_pct"]
            assert max(abs(e) for e in errs.values()) < ACCEPTANCE_PCT, (ck, label, errs)
        errs = R["cases"][ck]["chosen"]["window_peak_err_pct"]
        assert max(abs(e) for e in errs.values()) < THIRTY_TWO_MODES_PCT, (ck, errs)
    # the 50 Hz drop passes the acceptance with the chosen configuration over the window, impacts included
    row = R["cases"]["50Hz_0gmm"]["chosen"]
    assert row["window_reduced_impacts"] == row["window_full_impacts"], row
    # the chaotic case: the early CD1 and CD2 peaks still agree within the acceptance
    errs = R["cases"]["150Hz_500gmm"]["chosen"]["window_peak_err_pct"]
    assert abs(errs["TDB-CD1"]) < ACCEPTANCE_PCT and abs(errs["TDB-CD2"]) < ACCEPTANCE_PCT, errs
    # no reduced configuration stops early on any phase (the bisection of failed fixed steps)
    for key, rob in R["robustness"].items():
        assert rob["diverged_phases_deg"] == [], (key, rob)
    # the Simulation-API loop of the growth check reproduces drop() exactly; the cost runs are deterministic
    assert R["growth"]["reproduces_drop_max_dx_m"] == 0.0
    assert all(c["deterministic"] for c in R["cost"].values()), R["cost"]
    # the full model's tolerance sweep: peaks at 1e-9 within 0.1 % of the reference at the 50 Hz drop
    rows = {r["tolerance"]: r for r in R["tolerance"]["50Hz_0gmm"]}
    ref = rows[R["config"]["ref_tol"]]["peak_force_n"]
    for n in TDBS:
        assert abs(rows[1e-9]["peak_force_n"][n] / ref[n] - 1) < 1e-3, (n, rows[1e-9]["peak_force_n"], ref)
