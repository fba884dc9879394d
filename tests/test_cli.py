"""The rotor-gym CLI (rotor_gym.cli.main), checked against the ROSS reference data."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from reference_helpers import pair_representatives

from rotor_gym import Rotor
from rotor_gym.cli import MATPLOTLIB_HINT, main

DAMPED_RTOL = 1e-5


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


# ----------------------------------------------------------------------------- modal


def test_modal_json_matches_ross(capsys, load_reference):
    code, out, err = run(capsys, "modal", "ross-example", "--json")
    assert code == 0, err
    data = json.loads(out)
    assert set(data) == {"speed_hz", "modes", "rigid_body", "overdamped"}
    assert data["speed_hz"] == 0.0
    assert len(data["modes"]) == 8
    assert data["rigid_body"] == []
    for mode in data["modes"]:
        assert {"frequency_hz", "damped_frequency_hz", "damping_ratio", "whirl"} <= set(mode)
        assert mode["whirl"] == "none"
    # Supported, damped, at 0 Hz: ROSS's campbell row 0 (each x/y pair listed once there).
    reference = load_reference("ross-example")["campbell"]
    damped = [m["damped_frequency_hz"] for m in data["modes"]]
    np.testing.assert_allclose(pair_representatives(damped), reference["forward_hz"][0], rtol=DAMPED_RTOL)
    zeta = [m["damping_ratio"] for m in data["modes"]][0::2]
    np.testing.assert_allclose(zeta, reference["damping_ratio_forward"][0], atol=1e-5, rtol=0)


def test_modal_json_is_exactly_to_dict(capsys):
    code, out, _ = run(capsys, "modal", "ross-example", "--speed-hz", "100", "--modes", "6", "--json")
    assert code == 0
    expected = Rotor.preset("ross-example").modal(speed_hz=100.0, modes=6).to_dict()
    assert json.loads(out) == json.loads(json.dumps(expected))
    assert out.strip() == json.dumps(expected, indent=2)


def _table_rows(out: str) -> list[list[str]]:
    """Rows of the main modal table (before the rigid-body/overdamped sections): lines whose
    first field is the mode number."""
    main_table = out.split("rigid-body modes")[0]
    return [line.split() for line in main_table.splitlines() if line.split() and line.split()[0].isdigit()]


def test_modal_table(capsys, load_reference):
    code, out, err = run(capsys, "modal", "ross-example", "--speed-hz", "50")
    assert code == 0, err
    assert "damping ratio" in out and "whirl" in out
    assert "rigid-body modes" in out and "overdamped modes" in out
    rows = _table_rows(out)
    assert [int(row[0]) for row in rows] == list(range(1, 9))
    reference = load_reference("ross-example")["campbell"]
    for whirl, key, zeta_key in (
        ("forward", "forward_hz", "damping_ratio_forward"),
        ("backward", "backward_hz", "damping_ratio_backward"),
    ):
        selected = [row for row in rows if row[4] == whirl]
        damped = [float(row[2]) for row in selected]
        zeta = [float(row[3]) for row in selected]
        # ROSS at 50 Hz; the table prints 4 decimals (Hz) and 6 decimals (damping ratio).
        np.testing.assert_allclose(damped, reference[key][1], rtol=DAMPED_RTOL, atol=1e-4)
        np.testing.assert_allclose(zeta, reference[zeta_key][1], rtol=0, atol=1e-5)


def test_modal_free_free_lists_rigid_body_modes_apart(capsys, data_dir, tmp_path):
    text = (data_dir / "uniform-beam" / "rotor.toml").read_text()
    path = tmp_path / "beam.toml"
    path.write_text(text)
    code, out, err = run(capsys, "modal", str(path), "--json")
    assert code == 0, err
    data = json.loads(out)
    # 4 rigid-body DoFs (2 translations, 2 tilts); in the first-order (state-space) problem each
    # has two eigenvalues (a double zero for this undamped free rotor): 4 or 8 entries, all ~0 Hz.
    # 4 rigid-body DoFs, two state-space eigenvalues each (both listed)
    assert len(data["rigid_body"]) == 8, data["rigid_body"]
    assert all(m["frequency_hz"] < 1e-2 for m in data["rigid_body"])
    # ... and none of them is mixed into the flexible modes (first one 229.8 Hz, ROSS).
    assert len(data["modes"]) == 8
    assert all(m["damped_frequency_hz"] > 200.0 for m in data["modes"])


# ----------------------------------------------------------------------------- campbell


def test_campbell_json_from_file(capsys, data_dir, load_reference):
    path = data_dir / "ross-example" / "rotor.toml"
    code, out, err = run(capsys, "campbell", str(path), "--speeds-hz", "0,50", "--json")
    assert code == 0, err
    data = json.loads(out)
    assert set(data) == {"speeds_hz", "results"}
    assert data["speeds_hz"] == [0.0, 50.0]
    assert [res["speed_hz"] for res in data["results"]] == [0.0, 50.0]
    reference = load_reference("ross-example")["campbell"]
    at_50 = data["results"][1]["modes"]
    forward = [m["damped_frequency_hz"] for m in at_50 if m["whirl"] == "forward"]
    backward = [m["damped_frequency_hz"] for m in at_50 if m["whirl"] == "backward"]
    np.testing.assert_allclose(forward, reference["forward_hz"][1], rtol=DAMPED_RTOL)
    np.testing.assert_allclose(backward, reference["backward_hz"][1], rtol=DAMPED_RTOL)


def test_campbell_speed_range(capsys):
    code, out, err = run(capsys, "campbell", "ross-example", "--max-speed-hz", "150", "--n-speeds", "4", "--json")
    assert code == 0, err
    assert json.loads(out)["speeds_hz"] == [0.0, 50.0, 100.0, 150.0]


def test_campbell_table(capsys, load_reference):
    code, out, err = run(capsys, "campbell", "ross-example", "--modes", "8")
    assert code == 0, err
    reference = load_reference("ross-example")["campbell"]
    rows = {}
    for line in out.splitlines():
        fields = line.split()
        try:
            speed = float(fields[0])
        except (IndexError, ValueError):
            continue
        # cells: "<damped frequency> <whirl letter>"
        rows[speed] = list(zip([float(x) for x in fields[1::2]], fields[2::2]))
    assert sorted(rows) == reference["speeds_hz"]
    for i, speed in enumerate(reference["speeds_hz"]):
        cells = rows[speed]
        assert len(cells) == 8
        if speed == 0.0:
            assert {letter for _, letter in cells} == {"-"}
            np.testing.assert_allclose([f for f, _ in cells][0::2], reference["forward_hz"][0], rtol=DAMPED_RTOL, atol=1e-3)
            continue
        forward = [f for f, letter in cells if letter == "F"]
        backward = [f for f, letter in cells if letter == "B"]
        np.testing.assert_allclose(forward, reference["forward_hz"][i], rtol=DAMPED_RTOL, atol=1e-3)
        np.testing.assert_allclose(backward, reference["backward_hz"][i], rtol=DAMPED_RTOL, atol=1e-3)


def test_campbell_plot(capsys, tmp_path):
    pytest.importorskip("matplotlib")
    target = tmp_path / "campbell.png"
    code, _, err = run(capsys, "campbell", "ross-example", "--max-speed-hz", "150", "--n-speeds", "7", "--plot", str(target))
    assert code == 0, err
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert target.stat().st_size > 10_000


def test_campbell_plot_without_matplotlib(capsys, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # makes `import matplotlib` fail
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    target = tmp_path / "campbell.png"
    code, _, err = run(capsys, "campbell", "ross-example", "--plot", str(target))
    assert code != 0
    assert MATPLOTLIB_HINT in err
    assert "pip install 'rotor_gym[plot]'" in err
    assert not target.exists()


# ----------------------------------------------------------------------------- errors


def test_bad_rotor_file(capsys, data_dir, tmp_path):
    text = (data_dir / "ross-example" / "rotor.toml").read_text()
    bad = text.replace("outer_diameter = 0.09", "outer_diameter = -0.09", 1)
    assert bad != text
    path = tmp_path / "bad-rotor.toml"
    path.write_text(bad)
    code, out, err = run(capsys, "modal", str(path))
    assert code == 2
    assert out == ""
    assert "bad-rotor.toml" in err and "'outer_diameter'" in err and "[[shaft]]" in err and "entry 2" in err
    assert "Traceback" not in err


def test_missing_file(capsys, tmp_path):
    code, _, err = run(capsys, "campbell", str(tmp_path / "missing.toml"))
    assert code == 2
    assert "missing.toml" in err and "Traceback" not in err


def test_unknown_preset(capsys):
    code, _, err = run(capsys, "modal", "no-such-rotor")
    assert code == 2
    assert "paper" in err and "ross-example" in err and "uniform-beam" in err


def test_bad_arguments(capsys):
    assert run(capsys, "campbell", "ross-example", "--speeds-hz", "0,fast")[0] == 2
    assert run(capsys, "modal", "ross-example", "--modes", "0")[0] == 2
    assert run(capsys, "campbell", "ross-example", "--n-speeds", "5")[0] == 2
    assert run(capsys, "campbell", "ross-example", "--speeds-hz", "0,50", "--max-speed-hz", "100")[0] == 2
    assert run(capsys)[0] == 2  # no subcommand
    assert run(capsys, "--help")[0] == 0


def test_python_dash_m(tmp_path):
    """`python -m rotor_gym` runs the same CLI."""
    completed = subprocess.run(
        [sys.executable, "-m", "rotor_gym", "modal", "ross-example", "--modes", "2", "--json"],
        capture_output=True,
        text=True,
        check=False,
        cwd=tmp_path,
    )
    assert completed.returncode == 0, completed.stderr
    assert len(json.loads(completed.stdout)["modes"]) == 2


def test_drop_integrator_flag_selects_the_modal_integrator(capsys):
    """``drop --integrator modal`` runs the modal contact integrator (the result equals the API
    call with integrator="modal" bit for bit, and differs from HHT's in the last digits)."""
    import rotor_gym as rg

    argv = ["drop", "paper", "--speed-hz", "150", "--unbalance-gmm", "500", "--duration", "0.02", "--json"]
    code, out, _ = run(capsys, *argv, "--integrator", "modal")
    assert code == 0
    cli = json.loads(out)["tdb"]
    rotor = rg.Rotor.preset("paper")
    modal = rg.drop(rotor, 150.0, 500.0, 0.0, duration=0.02, integrator="modal").tdb
    hht = rg.drop(rotor, 150.0, 500.0, 0.0, duration=0.02).tdb
    assert {k: v["peak_force_n"] for k, v in cli.items()} == {k: v["peak_force_n"] for k, v in modal.items()}
    assert all(0 < abs(modal[k]["peak_force_n"] / hht[k]["peak_force_n"] - 1) < 2e-3 for k in modal)
    code, _, err = run(capsys, *argv, "--integrator", "euler")
    assert code == 2 and "--integrator" in err
