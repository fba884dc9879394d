"""Global FE matrices equal ROSS 2.3.0's for the same rotors (tests/data, exported by ROSS).

Reference layout: lateral DoFs, 4 per node [x, y, alpha, beta] node by node, ROSS signs
(dx/dz = +beta, dy/dz = -alpha) -- the same as ours ([x, y, theta_x, theta_y]).
"""

from __future__ import annotations

import numpy as np
import pytest
from reference_helpers import rel_frobenius

from rotor_gym import Rotor

MATRIX_RTOL = 1e-9  # relative Frobenius norm (issue 2)

ROTORS = ["ross-example", "uniform-beam"]

# (our key, reference file) per rotor; uniform-beam has no supports and no damping.
CASES = [
    ("ross-example", "M", "M.npy"),
    ("ross-example", "G", "G.npy"),
    ("ross-example", "K_shaft", "K.npy"),
    ("ross-example", "K", "K_supported.npy"),
    ("ross-example", "C", "C_supported.npy"),
    ("uniform-beam", "M", "M.npy"),
    ("uniform-beam", "G", "G.npy"),
    ("uniform-beam", "K_shaft", "K.npy"),
    ("uniform-beam", "K", "K.npy"),  # free-free: K = K_shaft
]


@pytest.fixture(scope="module")
def matrices(data_dir):
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = Rotor.from_toml(data_dir / name / "rotor.toml").matrices()
        return cache[name]

    return get


@pytest.mark.parametrize(("rotor", "key", "reference_file"), CASES, ids=[f"{r}-{k}" for r, k, _ in CASES])
def test_matrix_equals_ross(matrices, data_dir, rotor, key, reference_file):
    expected = np.load(data_dir / rotor / reference_file)
    actual = matrices(rotor)[key]
    assert isinstance(actual, np.ndarray)
    assert actual.dtype == np.float64
    assert actual.shape == expected.shape
    error = rel_frobenius(actual, expected)
    assert error <= MATRIX_RTOL, f"{rotor} {key} vs {reference_file}: relative Frobenius error {error:.3e}"


@pytest.mark.parametrize("rotor", ROTORS)
def test_matrices_have_the_reference_structure(matrices, data_dir, rotor):
    """Same zero pattern as ROSS (entry layout identical), M and K symmetric, G skew-symmetric."""
    mats = matrices(rotor)
    for key, reference_file in (("M", "M.npy"), ("K_shaft", "K.npy"), ("G", "G.npy")):
        expected = np.load(data_dir / rotor / reference_file)
        scale = np.abs(expected).max()
        # Entries that are zero in ROSS are zero (to round-off) here, and vice versa.
        np.testing.assert_array_equal(
            np.abs(mats[key]) > 1e-12 * scale, np.abs(expected) > 1e-12 * scale, err_msg=f"{rotor} {key}"
        )
    for key in ("M", "K", "K_shaft", "C"):
        a = mats[key]
        assert np.abs(a - a.T).max() <= 1e-12 * max(np.abs(a).max(), 1e-300), f"{rotor} {key} not symmetric"
    g = mats["G"]
    assert np.abs(g + g.T).max() <= 1e-12 * np.abs(g).max(), f"{rotor} G not skew-symmetric"


def test_uniform_beam_has_no_damping(matrices):
    """uniform-beam: rayleigh_alpha = rayleigh_beta = 0 and no supports, so C = 0."""
    c = matrices("uniform-beam")["C"]
    assert c.shape == (84, 84)
    assert not np.any(c)


@pytest.mark.parametrize("rotor", ROTORS)
def test_node_positions_and_total_mass(data_dir, load_reference, rotor):
    reference = load_reference(rotor)
    r = Rotor.from_toml(data_dir / rotor / "rotor.toml")
    assert r.n_nodes == reference["n_nodes"]
    assert r.n_elements == reference["n_elements"]
    assert r.n_dof == reference["lateral_dof"] == 4 * r.n_nodes
    positions = np.asarray(r.node_positions)
    assert positions.shape == (reference["n_nodes"],)
    np.testing.assert_allclose(positions, reference["node_positions_m"], rtol=1e-12, atol=1e-15)
    assert r.total_mass == pytest.approx(reference["total_mass_kg"], rel=1e-12)


@pytest.mark.parametrize("rotor", ROTORS)
def test_total_mass_is_rigid_translation_mass(matrices, load_reference, rotor):
    """u^T M u for a unit rigid translation in x (or y) is the total mass (ROSS cross-check)."""
    m = matrices(rotor)["M"]
    n_nodes = m.shape[0] // 4
    for axis in (0, 1):
        u = np.zeros(m.shape[0])
        u[axis::4] = 1.0
        assert u @ m @ u == pytest.approx(load_reference(rotor)["total_mass_kg"], rel=1e-12)
    assert n_nodes == load_reference(rotor)["n_nodes"]


def test_rayleigh_damping_composition(data_dir):
    """C = alpha*M + beta*K_shaft + supports' c, checked by changing alpha/beta in the file."""
    text = (data_dir / "ross-example" / "rotor.toml").read_text()
    assert "rayleigh_alpha = 0.0" in text and "rayleigh_beta = 2.0e-5" in text
    base = Rotor.from_toml_str(text, source="ross-example").matrices()
    modified = Rotor.from_toml_str(
        text.replace("rayleigh_alpha = 0.0", "rayleigh_alpha = 3.0").replace(
            "rayleigh_beta = 2.0e-5", "rayleigh_beta = 5.0e-5"
        ),
        source="ross-example-modified",
    ).matrices()
    supports_c = base["C"] - 2.0e-5 * base["K_shaft"]
    expected = 3.0 * base["M"] + 5.0e-5 * base["K_shaft"] + supports_c
    assert rel_frobenius(modified["C"], expected) <= 1e-12
    # The supports' damping is cxx = cyy = 2e3 N s/m on the x and y DoFs of nodes 1, 5 and 13 only.
    expected_supports_c = np.zeros_like(supports_c)
    for node in (1, 5, 13):
        expected_supports_c[4 * node, 4 * node] = expected_supports_c[4 * node + 1, 4 * node + 1] = 2.0e3
    round_off = 1e-12 * np.abs(2.0e-5 * base["K_shaft"]).max()
    np.testing.assert_allclose(supports_c, expected_supports_c, rtol=1e-12, atol=round_off)
