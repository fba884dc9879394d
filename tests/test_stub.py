"""The type stub ``rotor_gym/_core.pyi`` matches the built extension: ``mypy.stubtest`` compares
every name, signature (pyo3's ``__text_signature__``), class and property of ``rotor_gym._core``
with the stub, so a binding added or changed without its stub update fails here. Only stubtest
runs: the package itself is not type-checked (``python -m mypy rotor_gym`` is not required)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import rotor_gym

ALLOWLIST = Path(__file__).with_name("stubtest-allowlist.txt")
STUB = Path(rotor_gym.__file__).with_name("_core.pyi")


def test_stub_matches_the_built_module(tmp_path):
    # run in tmp_path so that mypy's cache (.mypy_cache) lands there; the stub is found next to
    # the installed package (py.typed)
    proc = subprocess.run([sys.executable, "-m", "mypy.stubtest", "rotor_gym._core", "--allowlist", str(ALLOWLIST)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, (
        f"{STUB} differs from the built rotor_gym._core: fix the stub (or, for what stubtest cannot judge, "
        f"add a commented line to {ALLOWLIST}):\n{proc.stdout}\n{proc.stderr}")
    assert "Success: no issues found" in proc.stdout, proc.stdout
