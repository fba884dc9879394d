"""Cross-check of the Rust core against the independent NumPy/SciPy re-implementation of the
reduced-model drop (``rotor_gym.crosscheck``, issue 7).

Both sides integrate the same linear model (taken from the core) with the same HHT-α scheme and
contact law, so they agree to round-off amplified by the dynamics. Measured on the paper preset
(32 modes, 10 substeps) on the 2-core dev machine:

* force law at the Rust states of two drops (2 x 250 periods x 3 TDBs, 383 in contact):
  max |ΔF| / max(|F|, 1 N) = 6e-16 (≈ 2 ulp); penetration and sliding velocity bit-identical;
* 50 Hz, no unbalance, 60 ms (8 / 6 / 0 impacts over 10 kN in both): max |Δx|, |Δy| at the TDBs
  2.1e-11 m (of 2.3e-4 m), max |ΔF| in the trace 0.010 N (of 25 kN); per-step peaks: |F| within
  3.8e-5 N (1.5e-9 relative), |f_x| within 4.6e-4 N, |f_y| within 3.8e-5 N;
* 150 Hz, 500 g mm, 20 ms (1 / 2 / 1 impacts): max |Δx|, |Δy| 2.4e-12 m, max |ΔF| 7.2e-4 N;
  peaks |F| within 4.3e-5 N (1.7e-9 relative), components within 8.6e-5 N.

Where the difference comes from: both sides round differently in the linear algebra; notably
Rust multiplies by an explicit inverse S⁻¹ of the iteration matrix (cond(S) ≈ 4e4), NumPy solves
with an LU factorisation. The free-falling rigid-body motion integrates that round-off (the
difference grows ∝ t³ before the first touch, 5e-14 m at 5 ms) and the contacts amplify it.
Replacing the LU solve by LAPACK's explicit inverse in the NumPy code alone moves its trajectory
by 7e-10 m at 60 ms, 35x the Rust–NumPy difference, so what we see is round-off, not a model
difference. The tolerances below are the measured values times 4–7; a peak is bounded by the
force tolerance (|max a − max b| ≤ max |a − b|). The windows end well before the drops become
sensitive to initial conditions (docs/convergence.md: 50 Hz deterministic for ~100 ms,
150 Hz / 500 g mm for ~17–48 ms) and need no step bisection in Rust (asserted via the step
count).
"""

from __future__ import annotations

import functools
import time

import numpy as np
import pytest

import rotor_gym as rg
from rotor_gym import crosscheck as cc

FORCE_KEYS = ("fx", "fy", "normal", "contact_normal", "friction", "penetration", "sliding_velocity")

# speed (Hz), unbalance (g mm), duration (s); tolerances: TDB displacement (m) and TDB force (N,
# traces and per-step peaks), ≈ 5x the measured values in the module docstring.
CASES = {
    "50hz": dict(speed_hz=50.0, unbalance_gmm=0.0, duration=0.06, x_tol=1e-10, f_tol=0.05),
    "150hz_500gmm": dict(speed_hz=150.0, unbalance_gmm=500.0, duration=0.02, x_tol=1e-11, f_tol=0.005),
}


#: The same drops with the modal contact integrator (RotorDrop-v1; rust/rotor-core/src/sim/
#: modal_step.rs), re-implemented independently in ``crosscheck._Modal`` (complex
#: diagonalisation, full Newton with central differences). Measured on the dev machine: 50 Hz,
#: 60 ms: max |Δx|, |Δy| 9.4e-13 m, max |ΔF| 5.0e-4 N, peaks within 2.0e-5 N; 150 Hz, 500 g mm,
#: 20 ms: 1.1e-14 m, 9.8e-7 N, peaks within 2.1e-7 N (closer than HHT's: no explicit S⁻¹).
#: Tolerances ≈ 10x (NumPy's BLAS rounds differently on other machines).
MODAL_CASES = {
    "50hz": dict(CASES["50hz"], x_tol=1e-11, f_tol=0.005),
    "150hz_500gmm": dict(CASES["150hz_500gmm"], x_tol=1e-12, f_tol=5e-5),
}


@functools.lru_cache(maxsize=None)
def _run(case: str, integrator: str = "hht") -> tuple[dict, rg.DropResult]:
    c = CASES[case]
    rotor = rg.Rotor.preset("paper")
    numpy_out = cc.drop_scenario(rotor, c["speed_hz"], c["unbalance_gmm"], 0.0, c["duration"], integrator=integrator)
    rust = rg.drop(rotor, c["speed_hz"], c["unbalance_gmm"], 0.0, duration=c["duration"], integrator=integrator)
    return numpy_out, rust


def test_tdb_force_law_matches_rust_at_drop_states(paper):
    """The NumPy contact law at the Rust states of a drop (contact, sliding with friction)
    against ``Simulation.tdb_forces()``: all fields to a few ulp."""
    params = cc.TdbParams.from_dicts(paper.tdbs)
    worst = dict.fromkeys(FORCE_KEYS, 0.0)
    touching = 0
    for speed, unbalance in ((150.0, 500.0), (50.0, 0.0)):
        sim = cc._drop_simulation(paper, speed, unbalance, 30.0, None, None)
        for _ in range(250):
            sim.step(1)
            d = sim.model_data()
            pn = np.asarray(d["P"])[d["nonlinear_rows"]]
            u, w = pn @ d["q"], pn @ d["v"]
            mine = cc.tdb_force(params, u[0::2], u[1::2], w[0::2], w[1::2], d["spin"])
            rust = sim.tdb_forces()
            for key in FORCE_KEYS:
                ref = np.array([f[key] for f in rust])
                scale = np.maximum(np.abs(ref), 1.0) if key not in ("penetration", "sliding_velocity") else 1.0
                worst[key] = max(worst[key], float((np.abs(mine[key] - ref) / scale).max()))
            touching += sum(f["normal"] > 0.0 for f in rust)
    print("force law, worst relative difference:", worst, "contact states:", touching)
    assert touching > 200  # the comparison really covers contact states
    for key in ("fx", "fy", "normal", "contact_normal", "friction"):
        assert worst[key] < 1e-14, key  # measured 5e-16
    assert worst["penetration"] < 1e-18 and worst["sliding_velocity"] < 1e-13  # measured 0, 0


def test_tdb_force_law_closed_form(paper):
    """The NumPy law on its own: static force, no adhesion, friction bound and Stribeck peak."""
    p = cc.TdbParams.from_dicts(paper.tdbs[:1])
    c = p.clearance[0]
    th, re = 2.0, 1e-4
    r = c + re
    f = cc.tdb_force(p, [r * np.cos(th)], [r * np.sin(th)], [0.0], [0.0], 0.0)
    expect = 1.305e8 * re + 2.02e9 * re ** (10 / 9)  # s = 1 - 3e-8 at 0.1 mm
    assert np.hypot(f["fx"], f["fy"])[0] == pytest.approx(expect, rel=1e-6)
    assert f["fx"][0] * np.cos(th) + f["fy"][0] * np.sin(th) < 0  # pushes the rotor inward
    # Separating fast at 0.1 um: the support part would pull (13 N - 3270 N) and is clamped.
    f = cc.tdb_force(p, [0.0], [-(c + 1e-7)], [0.0], [1.0], 0.0)
    hunt_crossley = 2.02e9 * 1e-7 ** (10 / 9) * (1 - 1.5 * 0.08)
    assert f["normal"][0] == f["contact_normal"][0] == pytest.approx(hunt_crossley, rel=1e-4)
    # Clearance left: no force.
    f = cc.tdb_force(p, [0.0, 0.0], [0.0, -0.5 * c], [1.0, 0.0], [0.0, 0.0], 300.0)
    assert np.all(f["fx"] == 0) and np.all(f["fy"] == 0) and f["sliding_velocity"][0] == 300.0 * p.radius[0]
    v = np.linspace(-1.0, 1.0, 200_001)
    mu = cc.friction_coefficient(p, v)
    assert np.all(np.abs(mu) <= 0.2) and np.array_equal(mu, -cc.friction_coefficient(p, -v))
    k = np.argmax(mu)
    assert mu[k] == pytest.approx(0.195584, abs=1e-5) and v[k] / 0.01 == pytest.approx(0.734, abs=0.01)


@pytest.mark.parametrize("integrator, case", [("hht", k) for k in CASES] + [("modal", k) for k in MODAL_CASES])
def test_drop_trajectory_matches_rust(integrator, case):
    c = (CASES if integrator == "hht" else MODAL_CASES)[case]
    numpy_out, rust = _run(case, integrator)
    tr = rust.trace
    assert rust.diverged is None
    assert rust.steps == numpy_out["steps"]  # no bisected step in Rust: same fixed steps
    np.testing.assert_array_equal(numpy_out["time_s"], tr["time_s"])
    dx = max(np.abs(numpy_out[k] - tr[k]).max() for k in ("tdb_x_m", "tdb_y_m"))
    df = max(np.abs(numpy_out[k] - tr[k]).max() for k in ("tdb_fx_n", "tdb_fy_n"))
    names = numpy_out["tdb_names"]
    rust_peak = np.array([rust.tdb[n]["peak_force_n"] for n in names])
    rust_impacts = [rust.tdb[n]["impacts_over_10kn"] for n in names]
    peak_diff = {k: np.abs(numpy_out[k] - np.array([rust.tdb[n][k] for n in names])).max()
                 for k in ("peak_force_n", "peak_fx_n", "peak_fy_n")}
    print(f"{integrator} {case}: max |dx| {dx:.2e} m, max |dF| {df:.2e} N, peak differences (N) "
          + ", ".join(f"{k} {v:.1e}" for k, v in peak_diff.items())
          + f" (max peak {rust_peak.max():.0f} N), impacts {numpy_out['impacts'].tolist()} vs {rust_impacts}, "
          f"NumPy {1e6 * numpy_out['wall_time_s'] / numpy_out['steps']:.0f} us/step")
    assert rust_peak.max() > 10e3  # the window contains real impacts
    assert dx < c["x_tol"]
    assert df < c["f_tol"]
    # A peak is a max over steps, so |peak difference| <= max per-step force difference: the
    # force tolerance bounds the peaks (and their x, y components) too.
    for k, v in peak_diff.items():
        assert v < c["f_tol"], k
    assert list(numpy_out["impacts"]) == rust_impacts


def test_failed_newton_iteration_raises(paper):
    """No bisection here: a contact step whose Newton iteration fails is a clear error."""
    sim = cc._drop_simulation(paper, 50.0, 0.0, 0.0, None, None)
    model = cc.from_simulation(sim)
    model.max_newton_iterations = 1  # one iteration never reaches 1e-13 m in contact
    with pytest.raises(cc.CrosscheckError, match="did not converge"):
        cc.simulate(model, 200)


def test_compare_timing_reports_both_and_the_ratio(paper):
    started = time.perf_counter()
    t = cc.compare_timing(paper, 50.0, 0.0, 0.0, duration=0.01)
    elapsed = time.perf_counter() - started
    print("timing (10 ms drop):", t, f"whole call {elapsed:.3f} s")
    assert t["periods"] == 100 and t["steps"] == 1000
    # The two timings are of disjoint parts of the call, in seconds: they fit inside the call's own
    # wall time measured here (a unit error, e.g. ms, or a timer around the wrong code fails).
    assert t["numpy_s"] > 0 and t["rust_s"] > 0 and t["numpy_s"] + t["rust_s"] <= elapsed
    assert t["max_tdb_displacement_difference_m"] < 1e-11
