"""compare.py traces the orbits of any scenario of a suite (``--orbit-scenario N``): the traced
episode is that scenario's, one TDB position per step, and the report names the scenario."""

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from agents import compare  # noqa: E402
from agents.scenarios import scenario_suite  # noqa: E402


def test_the_orbit_of_a_chosen_scenario_is_traced_and_named():
    suite = scenario_suite("quick")[18:20]            # two hard scenarios (with model mismatch)
    report, traces = compare.compare([compare.lqr_policy()], suite, with_traces=True, orbit_position=1)
    assert report["orbit_scenario"]["speed_hz"] == suite[1].speed_hz
    assert report["suite_env_kwargs"] == {"force_limit_in_reset": True}
    trace = traces["lqr"]
    steps = report["episodes"]["lqr"][1]["steps"]
    x = np.asarray(trace["x"])
    assert x.shape == (steps, 3) and np.all(np.isfinite(x))
    # Inside the TDB clearance (0.2 mm) plus the support's deflection under at most 100 kN.
    assert np.max(np.hypot(x, np.asarray(trace["y"]))) < 0.5e-3
