"""Shipped rotor presets: they load, and the paper preset has the paper's node map
(the paper's model, docs/paper-reproduction.md: 75 Timoshenko elements, AMBs 14/32/70, sensors 11/29/68, TDBs 7/38/73,
impeller 10 kg, diameter 0.3 m, at node 75; Table 1 parameters)."""

from __future__ import annotations


import numpy as np
import pytest

from rotor_gym import Rotor

REQUIRED_PRESETS = ("paper", "ross-example", "uniform-beam")


#: Paper Table 1 contact parameters of every TDB, under the rotor file's key for each.
TABLE1_TDB = {
    "support_stiffness": 1.305e8,   # k_t (N/m)
    "support_damping": 3.27e3,      # c_t (N s/m)
    "contact_stiffness": 2.02e9,    # k_c (N/m^p)
    "contact_exponent": 10.0 / 9.0,  # p
    "damping_exponent": 1.0,        # q
    "contact_parameter": 0.08,      # lambda (Hunt-Crossley)
    "friction_dynamic": 0.1,        # mu_d
    "friction_static": 0.2,         # mu_s
    "switch_sharpness": 1e11,       # gamma_k (1/m)
}


def test_presets_listed():
    names = Rotor.presets()
    assert isinstance(names, list) and all(isinstance(n, str) for n in names)
    for name in REQUIRED_PRESETS:
        assert name in names


@pytest.mark.parametrize("name", REQUIRED_PRESETS)
def test_each_preset_loads(name):
    r = Rotor.preset(name)
    assert isinstance(r.name, str) and r.name
    if name != "paper":
        assert r.name == name
    assert r.n_nodes == r.n_elements + 1
    assert r.n_dof == 4 * r.n_nodes
    positions = np.asarray(r.node_positions)
    assert positions.shape == (r.n_nodes,)
    assert positions[0] == 0.0 and np.all(np.diff(positions) > 0.0)
    assert r.total_mass > 0.0
    mats = r.matrices()
    for key in ("M", "K", "K_shaft", "G", "C"):
        assert mats[key].shape == (r.n_dof, r.n_dof)
        assert np.all(np.isfinite(mats[key]))
    # Rotor.load takes a preset name too.
    assert Rotor.load(name).n_dof == r.n_dof


@pytest.mark.parametrize("name", ["ross-example", "uniform-beam"])
def test_test_rotor_presets_equal_reference_files(data_dir, name):
    """The shipped test rotors are the rotors of tests/data (the ROSS reference inputs)."""
    preset = Rotor.preset(name).matrices()
    from_file = Rotor.load(str(data_dir / name / "rotor.toml")).matrices()
    for key in ("M", "K", "K_shaft", "G", "C"):
        np.testing.assert_array_equal(preset[key], from_file[key], err_msg=key)


def test_paper_size(paper):
    assert paper.n_elements == 75
    assert paper.n_nodes == 76
    assert paper.n_dof == 304


def test_paper_ambs(paper):
    ambs = paper.ambs
    assert [a["node"] for a in ambs] == [14, 32, 70]
    assert [a["sensor_node"] for a in ambs] == [11, 29, 68]
    assert len({a["name"] for a in ambs}) == 3
    for amb in ambs:  # Table 1: displacement stiffness factor 7.5e6 N/m, current stiffness 735 N/A
        assert abs(amb["displacement_stiffness"]) == pytest.approx(7.5e6, rel=1e-12)
        assert amb["current_stiffness"] == pytest.approx(735.0, rel=1e-12)
        assert amb["max_current"] > 0.0


def test_paper_tdbs(paper):
    tdbs = paper.tdbs
    assert [t["node"] for t in tdbs] == [7, 38, 73]
    assert [t["name"] for t in tdbs] == ["TDB-CD1", "TDB-CD2", "TDB-ES"]
    for tdb in tdbs:
        assert tdb["clearance"] == pytest.approx(2.0e-4, rel=1e-12)  # 0.2 mm radial clearance
        # Table 1 contact parameters, each under its own key (a swap of mu_s / mu_d or k_t / k_c fails).
        for key, value in TABLE1_TDB.items():
            assert tdb[key] == pytest.approx(value, rel=1e-12), f"{tdb['name']}: {key} = {tdb[key]}, Table 1 {value}"


def test_paper_preset_file_is_the_compiled_preset_with_table_1(paper):
    """The shipped rotor_gym/presets/paper.toml (compiled into the core at build time) is the
    preset the core loads, and its [[tdb]] entries carry Table 1 under their own keys (checked on
    the file too, so an edit of the file fails here before the extension is rebuilt)."""
    path = Rotor.preset_path("paper")
    from_file = Rotor.from_toml(path)
    assert from_file.tdbs == paper.tdbs and from_file.ambs == paper.ambs
    np.testing.assert_array_equal(from_file.matrices()["M"], paper.matrices()["M"])
    for tdb in from_file.tdbs:
        for key, value in TABLE1_TDB.items():
            assert tdb[key] == pytest.approx(value, rel=1e-12), f"{path.name} {tdb['name']}: {key} = {tdb[key]}"


def test_paper_impeller(paper):
    impeller = [d for d in paper.discs if d["node"] == 75]
    assert len(impeller) == 1
    disc = impeller[0]
    assert disc["mass"] == pytest.approx(10.0, rel=1e-12)
    # Physical bounds for a 10 kg body of radius 0.15 m: Ip <= m R^2, and Id >= Ip / 2 for any body.
    assert 0.0 < disc["polar_inertia"] <= 10.0 * 0.15**2
    assert disc["diametral_inertia"] >= 0.5 * disc["polar_inertia"] * (1 - 1e-12)


def test_paper_total_mass_includes_the_impeller(paper):
    m = paper.matrices()["M"]
    u = np.zeros(paper.n_dof)
    u[1::4] = 1.0  # rigid translation in y
    assert u @ m @ u == pytest.approx(paper.total_mass, rel=1e-12)
    assert paper.total_mass > 10.0


def test_paper_free_free_has_four_rigid_body_modes(paper):
    result = paper.undamped_modal(modes=8, include_supports=False)
    assert len(result.rigid_body_hz) == 4
    frequencies = np.asarray(result.frequencies_hz)
    assert frequencies.shape == (8,)
    assert np.all(frequencies > 0.0) and np.all(np.diff(frequencies) >= 0.0)
    assert np.all(np.abs(result.rigid_body_hz) < 1e-3 * frequencies[0])
