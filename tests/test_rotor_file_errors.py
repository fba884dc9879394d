"""Strict rotor-file parsing: every malformed-file class raises RotorFileError (a ValueError)
whose message names the file (source), the table, the entry index (0-based, array tables) and
the key, and says what was expected (docs/rotor-file.md).

Message shape (not asserted in full): "<source>: [[shaft]] entry 2: key 'outer_diameter':
expected a positive length in m, got -0.1".
"""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import pytest

import rotor_gym
from rotor_gym import Rotor, RotorFileError, RotorGymError

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.9/3.10: use the parsed entries instead
    tomllib = None

SOURCE = "bad-rotor.toml"
N_NODES = 11  # the base rotor has 10 elements, nodes 0..10


# ----------------------------------------------------------------------------- building rotor files


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"cannot write {value!r} as TOML")


def to_toml(data: dict) -> str:
    """Minimal TOML writer: top-level keys, [tables] and [[array tables]] of scalars."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, (dict, list))]
    for key, value in data.items():
        if isinstance(value, dict):
            lines += ["", f"[{key}]"] + [f"{k} = {_toml_value(v)}" for k, v in value.items()]
        elif isinstance(value, list):
            for entry in value:
                lines += ["", f"[[{key}]]"] + [f"{k} = {_toml_value(v)}" for k, v in entry.items()]
    return "\n".join(lines) + "\n"


def _paper_entries(table: str) -> list[dict]:
    """[[amb]] / [[tdb]] entries exactly as written in the shipped paper preset (so this test
    does not restate their many parameters)."""
    if tomllib is not None:
        path = Path(rotor_gym.__file__).parent / "presets" / "paper.toml"
        entries = tomllib.loads(path.read_text())[table]
    else:  # pragma: no cover - the parsed entries (defaults applied; unset optional keys are None)
        parsed = Rotor.preset("paper").ambs if table == "amb" else Rotor.preset("paper").tdbs
        entries = [{k: v for k, v in entry.items() if v is not None} for entry in parsed]
    assert len(entries) >= 2, f"paper preset has fewer than two [[{table}]] entries"
    return entries


def _with_nodes(entry: dict, node: int, other_node: int) -> dict:
    """Copy of a paper entry moved onto the small base rotor (keys 'node' and '*_node')."""
    moved = copy.deepcopy(entry)
    for key in moved:
        if key == "node":
            moved[key] = node
        elif key.endswith("_node"):
            moved[key] = other_node
    return moved


@pytest.fixture(scope="module")
def base() -> dict:
    """A valid rotor using every table; each test breaks one thing in a copy."""
    ambs = _paper_entries("amb")[:2]
    tdbs = _paper_entries("tdb")[:2]
    return {
        "name": "error-test",
        "material": {"youngs_modulus": 2.11e11, "shear_modulus": 8.12e10, "density": 7810.0},
        "shaft": [
            {"length": 0.1, "outer_diameter": 0.05, "count": 4},
            {"length": 0.1, "outer_diameter": 0.08, "inner_diameter": 0.02, "count": 2},
            {"length": 0.1, "outer_diameter": 0.05, "inner_diameter": 0.0, "count": 4},
        ],
        "disc": [
            {"node": 5, "mass": 10.0, "polar_inertia": 0.1, "diametral_inertia": 0.05},
            {"node": 9, "mass": 2.0, "polar_inertia": 0.01, "diametral_inertia": 0.006},
        ],
        "damping": {"rayleigh_alpha": 0.0, "rayleigh_beta": 1.0e-5},
        "support": [
            {"node": 1, "kxx": 1.0e7, "kyy": 1.0e7, "cxx": 1.0e3, "cyy": 1.0e3},
            {"node": 9, "kxx": 1.0e7, "kyy": 1.0e7},
        ],
        "amb": [_with_nodes(ambs[0], 3, 2), _with_nodes(ambs[1], 7, 8)],
        "tdb": [_with_nodes(tdbs[0], 1, 1), _with_nodes(tdbs[1], 9, 9)],
        "unbalance": {"node": 5, "magnitude": 5.0e-4, "phase": 0.0},
    }


def number_texts(value: float) -> set[str]:
    """How a number may be printed in a message (Python repr or Rust Display: 0.0 -> "0")."""
    return {repr(value), f"{value:g}"}


def broken(base: dict, edit) -> str:
    data = copy.deepcopy(base)
    edit(data)
    return to_toml(data)


def file_error(text: str, *fragments: str) -> str:
    """Parse ``text``; assert RotorFileError naming the source and every fragment."""
    with pytest.raises(RotorFileError) as excinfo:
        Rotor.from_toml_str(text, source=SOURCE)
    message = str(excinfo.value)
    assert isinstance(excinfo.value, ValueError)
    assert SOURCE in message, message
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    return message


# ----------------------------------------------------------------------------- sanity


def test_exception_hierarchy():
    assert issubclass(RotorFileError, RotorGymError)
    assert issubclass(RotorFileError, ValueError)


def test_base_rotor_is_valid(base):
    r = Rotor.from_toml_str(to_toml(base), source=SOURCE)
    assert r.n_elements == 10 and r.n_nodes == N_NODES
    assert [a["node"] for a in r.ambs] == [3, 7]
    assert [t["node"] for t in r.tdbs] == [1, 9]
    assert [d["node"] for d in r.discs] == [5, 9]


def test_integers_accepted_where_floats_expected(base):
    """`mass = 10` is a TOML integer; a float key takes it (like every TOML-reading engineer expects)."""

    def edit(d):
        d["disc"][0]["mass"] = 10
        d["material"]["density"] = 7810

    r = Rotor.from_toml_str(broken(base, edit), source=SOURCE)
    assert r.discs[0]["mass"] == 10.0


# ----------------------------------------------------------------------------- unknown keys


def test_unknown_top_level_key(base):
    file_error(broken(base, lambda d: d.update(colour="red")), "'colour'")


@pytest.mark.parametrize(
    ("table", "index", "label"),
    [
        ("shaft", 1, "[[shaft]]"),
        ("disc", 1, "[[disc]]"),
        ("support", 0, "[[support]]"),
        ("amb", 1, "[[amb]]"),
        ("tdb", 0, "[[tdb]]"),
    ],
)
def test_unknown_key_in_array_table(base, table, index, label):
    file_error(broken(base, lambda d: d[table][index].update(outer_diamter=0.05)), label, f"entry {index}", "'outer_diamter'")


@pytest.mark.parametrize(("table", "label"), [("material", "[material]"), ("damping", "[damping]"), ("unbalance", "[unbalance]")])
def test_unknown_key_in_table(base, table, label):
    file_error(broken(base, lambda d: d[table].update(poisson_ratio=0.3)), label, "'poisson_ratio'")


# ----------------------------------------------------------------------------- missing keys


@pytest.mark.parametrize(
    ("table", "index", "key"),
    [
        ("shaft", 1, "length"),
        ("shaft", 2, "outer_diameter"),
        ("disc", 0, "mass"),
        ("disc", 1, "node"),
        ("support", 1, "node"),
        ("amb", 1, "node"),
        ("tdb", 1, "node"),
    ],
)
def test_missing_required_key_in_entry(base, table, index, key):
    file_error(broken(base, lambda d: d[table][index].pop(key)), f"[[{table}]]", f"entry {index}", f"'{key}'")


def test_missing_material_density(base):
    message = file_error(broken(base, lambda d: d["material"].pop("density")), "'density'")
    # Reported either at the default table or at the first shaft entry that needs it.
    assert "[material]" in message or ("[[shaft]]" in message and "entry 0" in message), message


def test_no_shaft(base):
    message = file_error(broken(base, lambda d: d.pop("shaft")), "[[shaft]]")
    assert "shaft" in message


# ----------------------------------------------------------------------------- bad values


@pytest.mark.parametrize(
    ("index", "key", "value"),
    [
        (0, "length", 0.0),
        (1, "length", -0.05),
        (2, "outer_diameter", -0.1),
        (0, "outer_diameter", 0.0),
    ],
)
def test_non_positive_length_or_diameter(base, index, key, value):
    def edit(d):
        d["shaft"][index][key] = value

    message = file_error(broken(base, edit), "[[shaft]]", f"entry {index}", f"'{key}'", "expected")
    assert "positive" in message or "> 0" in message, message
    assert any(text in message for text in number_texts(value)), message


def test_negative_inner_diameter(base):
    def edit(d):
        d["shaft"][1]["inner_diameter"] = -0.01

    file_error(broken(base, edit), "[[shaft]]", "entry 1", "'inner_diameter'", "expected")


@pytest.mark.parametrize("inner", [0.08, 0.09], ids=["equal", "larger"])
def test_inner_not_below_outer_diameter(base, inner):
    def edit(d):
        d["shaft"][1]["inner_diameter"] = inner

    message = file_error(broken(base, edit), "[[shaft]]", "entry 1", "'inner_diameter'", "expected")
    assert "outer_diameter" in message or "0.08" in message, message


@pytest.mark.parametrize("count", [0, -3])
def test_bad_count(base, count):
    def edit(d):
        d["shaft"][2]["count"] = count

    file_error(broken(base, edit), "[[shaft]]", "entry 2", "'count'", "expected", str(count))


def test_fractional_count(base):
    def edit(d):
        d["shaft"][0]["count"] = 2.5

    file_error(broken(base, edit), "[[shaft]]", "entry 0", "'count'")


@pytest.mark.parametrize(
    ("table", "index", "key"),
    [
        ("shaft", 1, "length"),
        ("disc", 0, "mass"),
        ("support", 0, "kxx"),
    ],
)
def test_wrong_type_string_for_float(base, table, index, key):
    def edit(d):
        d[table][index][key] = "0.1"

    file_error(broken(base, edit), f"[[{table}]]", f"entry {index}", f"'{key}'", "expected")


def test_wrong_type_in_material(base):
    def edit(d):
        d["material"]["youngs_modulus"] = "steel"

    file_error(broken(base, edit), "[material]", "'youngs_modulus'", "expected")


# ----------------------------------------------------------------------------- nodes


@pytest.mark.parametrize(
    ("table", "index", "key", "node"),
    [
        ("disc", 1, "node", N_NODES),  # one past the last node (10)
        ("disc", 0, "node", -1),
        ("support", 1, "node", 99),
        ("amb", 1, "node", N_NODES),
        ("amb", 0, "sensor_node", N_NODES + 5),
        ("tdb", 1, "node", N_NODES),
    ],
)
def test_node_out_of_range(base, table, index, key, node):
    def edit(d):
        assert key in d[table][index], f"{table} entries have no key {key!r}"
        d[table][index][key] = node

    file_error(broken(base, edit), f"[[{table}]]", f"entry {index}", f"'{key}'", "expected", str(node))


def test_unbalance_node_out_of_range(base):
    def edit(d):
        d["unbalance"]["node"] = N_NODES

    file_error(broken(base, edit), "[unbalance]", "'node'", "expected", str(N_NODES))


def test_last_node_is_in_range(base):
    """Nodes run 0..n_elements inclusive: the last node is valid (no off-by-one)."""

    def edit(d):
        d["disc"][1]["node"] = N_NODES - 1
        d["unbalance"]["node"] = 0

    assert Rotor.from_toml_str(broken(base, edit), source=SOURCE).discs[1]["node"] == N_NODES - 1


# ----------------------------------------------------------------------------- duplicates


@pytest.mark.parametrize("table", ["amb", "tdb"])
def test_duplicate_names(base, table):
    def edit(d):
        d[table][1]["name"] = d[table][0]["name"]

    duplicated = base[table][0]["name"]
    file_error(broken(base, edit), f"[[{table}]]", "entry 1", "'name'", duplicated)


# ----------------------------------------------------------------------------- syntax, files, presets


def test_toml_syntax_error(base):
    text = to_toml(base).replace("[damping]", "[damping", 1)
    with pytest.raises(RotorFileError) as excinfo:
        Rotor.from_toml_str(text, source=SOURCE)
    message = str(excinfo.value)
    assert SOURCE in message
    assert re.search(r"line \d+", message) or "TOML" in message, message


def test_error_names_the_file_path(base, tmp_path):
    path = tmp_path / "broken-rotor.toml"
    path.write_text(broken(base, lambda d: d["shaft"][2].update(outer_diameter=-0.1)))
    with pytest.raises(RotorFileError) as excinfo:
        Rotor.from_toml(path)
    message = str(excinfo.value)
    assert "broken-rotor.toml" in message
    assert "[[shaft]]" in message and "entry 2" in message and "'outer_diameter'" in message


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError):
        Rotor.from_toml(tmp_path / "no-such-rotor.toml")
    with pytest.raises(FileNotFoundError):
        Rotor.load(str(tmp_path / "no-such-rotor.toml"))


def test_unknown_preset_lists_presets():
    with pytest.raises(ValueError) as excinfo:
        Rotor.preset("no-such-preset")
    message = str(excinfo.value)
    assert "no-such-preset" in message
    for name in ("paper", "ross-example", "uniform-beam"):
        assert name in message, message
