"""Uniform free-free steel beam: Timoshenko FE vs the analytical beam theories.

Independent references used here:
- Euler-Bernoulli free-free frequencies f_n = (beta_n L)^2 / (2 pi L^2) sqrt(E I / (rho A))
  (no shear, no rotary inertia; also tabulated in tests/data/uniform-beam/reference.json);
- the exact (continuous) Timoshenko beam, solved below from its characteristic equation with
  the free-free boundary conditions (bending moment and shear force zero at both ends);
- ROSS 2.3.0 results for the 20-element beam and an 8x finer mesh (reference.json).

Physics being checked: shear deformation and rotary inertia lower the frequencies below
Euler-Bernoulli's, by a relative amount ~ (d/L)^2 that grows with mode number; as the beam becomes
slender the ratio Timoshenko/EB rises monotonically to 1. The consistent-mass FE model converges
to the continuous Timoshenko beam from above as the mesh is refined.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference_helpers import pair_representatives

from rotor_gym import Rotor

# Steel of tests/data/uniform-beam/rotor.toml (checked against reference.json's EI and rho A below).
YOUNGS_MODULUS = 2.11e11  # Pa
SHEAR_MODULUS = 8.12e10  # Pa
DENSITY = 7810.0  # kg/m^3
LENGTH = 1.0  # m

# Free-free Euler-Bernoulli eigenvalues beta_n L (roots of cos(x) cosh(x) = 1).
BETA_L = (4.730040744862704, 7.853204624095838, 10.995607838001671, 14.137165491257464)

N_MODES = 3  # flexible modes compared in the slenderness and mesh studies
DIAMETERS = (0.1, 0.05, 0.02, 0.01)  # m, decreasing: ever more slender
SLENDER_MESH = 80  # elements for the slenderness study


def section(diameter: float) -> tuple[float, float]:
    """Area [m^2] and second moment of area [m^4] of a solid circular section."""
    return math.pi * diameter**2 / 4.0, math.pi * diameter**4 / 64.0


def euler_bernoulli_hz(diameter: float, length: float = LENGTH, n_modes: int = N_MODES) -> np.ndarray:
    area, inertia = section(diameter)
    c = math.sqrt(YOUNGS_MODULUS * inertia / (DENSITY * area))
    return np.array([bl**2 / (2.0 * math.pi * length**2) * c for bl in BETA_L[:n_modes]])


def cowper_solid() -> float:
    """Cowper's shear coefficient of a solid circular section, 6(1+nu)/(7+6nu)."""
    nu = YOUNGS_MODULUS / (2.0 * SHEAR_MODULUS) - 1.0
    return 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu)


def timoshenko_exact_hz(diameter: float, length: float = LENGTH, n_modes: int = N_MODES) -> np.ndarray:
    """Free-free natural frequencies of the continuous Timoshenko beam.

    Equations (w deflection, psi section rotation, kGA = kappa G A):
        kGA (w'' - psi') + rho A w^2 w = 0,  E I psi'' + kGA (w' - psi) + rho I w^2 psi = 0.
    With w, psi ~ exp(s x): E I kGA s^4 + omega^2 (kGA rho I + E I rho A) s^2
    + rho A omega^2 (rho I omega^2 - kGA) = 0, which below the shear cut-off frequency has roots
    s = +-a (real) and s = +-i b. For each of the four solutions psi/w = (kGA s^2 + rho A omega^2)/(kGA s).
    Free ends: psi' = 0 (moment) and w' - psi = 0 (shear) at x = 0 and x = L; the natural
    frequencies are the omega > 0 where the 4x4 boundary-condition determinant vanishes.
    """
    area, inertia = section(diameter)
    e_i = YOUNGS_MODULUS * inertia
    k_ga = cowper_solid() * SHEAR_MODULUS * area
    rho_a, rho_i = DENSITY * area, DENSITY * inertia

    def determinant(omega: float) -> float:
        w2 = omega * omega
        c4, c2, c0 = e_i * k_ga, w2 * (k_ga * rho_i + e_i * rho_a), rho_a * w2 * (rho_i * w2 - k_ga)
        root = math.sqrt(c2 * c2 - 4.0 * c4 * c0)
        a = math.sqrt((-c2 + root) / (2.0 * c4))
        b = math.sqrt((c2 + root) / (2.0 * c4))
        ca = (k_ga * a * a + rho_a * w2) / k_ga
        cb = (rho_a * w2 - k_ga * b * b) / k_ga
        rows = []
        for x in (0.0, length):
            ch, sh, co, si = math.cosh(a * x), math.sinh(a * x), math.cos(b * x), math.sin(b * x)
            # basis w = cosh(ax), sinh(ax), cos(bx), sin(bx) and the matching psi
            dw = (a * sh, a * ch, -b * si, b * co)
            psi = (ca / a * sh, ca / a * ch, cb / b * si, -cb / b * co)
            dpsi = (ca * ch, ca * sh, cb * co, cb * si)
            rows.append(dpsi)
            rows.append(tuple(dw[i] - psi[i] for i in range(4)))
        matrix = np.array(rows)
        matrix /= np.abs(matrix).max(axis=0)  # column scaling: cosh(aL) is large
        return float(np.linalg.det(matrix))

    # Bracket the roots on a grid well below the first and above the n-th EB frequency, then bisect.
    eb = euler_bernoulli_hz(diameter, length, n_modes) * 2.0 * math.pi
    grid = np.linspace(0.3 * eb[0], 1.2 * eb[-1], 4000)
    values = [determinant(w) for w in grid]
    roots = []
    for lo, hi, f_lo, f_hi in zip(grid[:-1], grid[1:], values[:-1], values[1:]):
        if f_lo * f_hi > 0.0:
            continue
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            f_mid = determinant(mid)
            if f_lo * f_mid <= 0.0:
                hi = mid
            else:
                lo, f_lo = mid, f_mid
            if hi - lo <= 1e-15 * hi:
                break
        roots.append(0.5 * (lo + hi) / (2.0 * math.pi))
    assert len(roots) >= n_modes, f"found only {len(roots)} Timoshenko roots"
    return np.array(roots[:n_modes])


def beam_toml(diameter: float, n_elements: int, length: float = LENGTH) -> str:
    return f"""
name = "uniform-beam-d{diameter}-n{n_elements}"

[material]
youngs_modulus = {YOUNGS_MODULUS!r}
shear_modulus = {SHEAR_MODULUS!r}
density = {DENSITY!r}

[[shaft]]
length = {length / n_elements!r}
outer_diameter = {diameter!r}
count = {n_elements}

[damping]
rayleigh_alpha = 0.0
rayleigh_beta = 0.0
"""


def fe_hz(diameter: float, n_elements: int, n_modes: int = N_MODES) -> np.ndarray:
    rotor = Rotor.from_toml_str(beam_toml(diameter, n_elements), source=f"beam d={diameter} n={n_elements}")
    assert rotor.n_elements == n_elements
    assert rotor.node_positions[-1] == pytest.approx(LENGTH, rel=1e-12)
    result = rotor.undamped_modal(modes=2 * n_modes, include_supports=False)
    assert len(result.rigid_body_hz) == 4
    return pair_representatives(result.frequencies_hz)


# ----------------------------------------------------------------------------- references


def test_euler_bernoulli_formula_matches_reference(load_reference):
    eb = load_reference("uniform-beam")["euler_bernoulli_free_free"]
    area, inertia = section(0.05)
    assert YOUNGS_MODULUS * inertia == pytest.approx(eb["EI_Nm2"], rel=1e-12)
    assert DENSITY * area == pytest.approx(eb["rhoA_kg_per_m"], rel=1e-12)
    assert tuple(eb["beta_L_exact"]) == BETA_L
    for bl in BETA_L:  # free-free characteristic equation cos(bL) cosh(bL) = 1
        assert math.cos(bl) * math.cosh(bl) == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(euler_bernoulli_hz(0.05, n_modes=4), eb["frequencies_hz"], rtol=1e-12)


def test_exact_timoshenko_agrees_with_ross_fine_mesh(load_reference):
    """Validates the analytical helper: ROSS's 160-element beam lies just above it."""
    eb = load_reference("uniform-beam")["euler_bernoulli_free_free"]
    exact = timoshenko_exact_hz(0.05, n_modes=4)
    ross_fine = np.asarray(eb["ross_timoshenko_8x_finer_mesh_hz"])
    assert np.all(ross_fine > exact)
    assert np.all((ross_fine - exact) / exact < 5e-5)
    assert np.all(exact < euler_bernoulli_hz(0.05, n_modes=4))


# ----------------------------------------------------------------------------- the preset beam


def test_preset_below_euler_bernoulli(load_reference):
    eb = load_reference("uniform-beam")["euler_bernoulli_free_free"]
    result = Rotor.preset("uniform-beam").undamped_modal(modes=8, include_supports=False)
    frequencies = pair_representatives(result.frequencies_hz)
    ratio = frequencies / euler_bernoulli_hz(0.05, n_modes=4)
    assert np.all(ratio < 1.0)
    assert np.all(np.diff(ratio) < 0.0), "shear/rotary-inertia reduction must grow with mode number"
    np.testing.assert_allclose(ratio, eb["ratio_ross_timoshenko_to_euler_bernoulli"], rtol=1e-6)


# ----------------------------------------------------------------------------- slenderness


@pytest.fixture(scope="module")
def slenderness_study():
    rows = {}
    for d in DIAMETERS:
        fe = fe_hz(d, SLENDER_MESH)
        rows[d] = {
            "fe": fe,
            "exact": timoshenko_exact_hz(d),
            "eb": euler_bernoulli_hz(d),
        }
    return rows


def test_slender_beams_converge_to_euler_bernoulli(slenderness_study):
    ratios = np.array([slenderness_study[d]["fe"] / slenderness_study[d]["eb"] for d in DIAMETERS])
    # Below Euler-Bernoulli for every diameter and mode ...
    assert np.all(ratios < 1.0), ratios
    # ... rising monotonically towards 1 as the diameter decreases (rows: d = 0.1 ... 0.01) ...
    assert np.all(np.diff(ratios, axis=0) > 0.0), ratios
    # ... and at L/d = 100 the fundamental is within 1e-3 of Euler-Bernoulli (theory: 2.7e-4).
    assert 0.0 < 1.0 - ratios[-1, 0] < 1e-3
    # The reduction is larger for higher modes at every diameter (shorter wavelength).
    assert np.all(np.diff(ratios, axis=1) < 0.0), ratios


def test_slender_limit_rate_is_quadratic_in_diameter(slenderness_study):
    """Timoshenko correction ~ (d/L)^2: halving d divides 1 - ratio by ~4."""
    deficit = {d: 1.0 - slenderness_study[d]["fe"] / slenderness_study[d]["eb"] for d in DIAMETERS}
    scaled_02 = deficit[0.02] / 0.02**2
    scaled_01 = deficit[0.01] / 0.01**2
    np.testing.assert_allclose(scaled_01, scaled_02, rtol=0.05)


def test_fe_matches_exact_timoshenko(slenderness_study):
    for d in DIAMETERS:
        fe, exact = slenderness_study[d]["fe"], slenderness_study[d]["exact"]
        error = (fe - exact) / exact
        # FE (consistent mass) lies above the continuous beam, by a small discretisation error.
        assert np.all(error > -1e-9), (d, error)
        # 80 elements: <= 1.3e-4 for the stubby d = 0.1 m beam's 3rd mode, ~d^2 smaller for slender ones.
        assert np.all(error < 2e-4), (d, error)


# ----------------------------------------------------------------------------- mesh convergence


def test_mesh_convergence_from_above(load_reference):
    eb = load_reference("uniform-beam")["euler_bernoulli_free_free"]
    meshes = (5, 10, 20, 40, 80, 160)
    results = np.array([fe_hz(0.05, n, n_modes=4) for n in meshes])
    exact = timoshenko_exact_hz(0.05, n_modes=4)
    # Refining the mesh lowers every frequency, and all stay above the continuous beam.
    assert np.all(np.diff(results, axis=0) < 0.0), results
    assert np.all(results > exact), results
    # Once the mesh resolves the mode shapes (>= 10 elements), the error shrinks at least
    # quadratically with the element length: a factor >= ~4 per halving (ROSS's own 20- vs
    # 160-element meshes show the same O(h^2) rate: their difference is ~64x the 160-element error).
    error = (results - exact) / exact
    assert np.all(error[1:-1] / error[2:] > 3.5), error
    assert np.all(error[0] > error[1]), error
    # The 20- and 160-element meshes reproduce ROSS's two meshes.
    np.testing.assert_allclose(results[meshes.index(20)], load_reference("uniform-beam")["free_free_undamped_hz"][:4], rtol=1e-6)
    np.testing.assert_allclose(results[meshes.index(160)], eb["ross_timoshenko_8x_finer_mesh_hz"], rtol=1e-6)
