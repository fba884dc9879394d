"""README's "all tests" command and .ci/run stay identical (CI runs what users are told to run)."""

from __future__ import annotations

import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _readme_bash_blocks() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return [block.strip() for block in re.findall(r"```bash\n(.*?)```", text, flags=re.S)]


def test_readme_has_two_quick_start_commands():
    quick_start = (ROOT / "README.md").read_text().split("## Quick start (fresh machine)")[1].split("\n## ")[0]
    blocks = [b.strip() for b in re.findall(r"```bash\n(.*?)```", quick_start, flags=re.S)]
    assert len(blocks) == 2
    assert all("\n" not in b for b in blocks), "each quick-start command is one copy-paste line"
    # The main job: the shipped learned policy against the LQR baseline (issue 6).
    assert "agents/compare.py" in blocks[0] and '.[train]' in blocks[0]
    assert "cargo test" in blocks[1] and "python -m pytest" in blocks[1]


def test_ci_runs_the_readme_test_command():
    test_command = _readme_bash_blocks()[1]
    ci = ROOT / ".ci" / "run"
    commands = [
        line.strip() for line in ci.read_text().splitlines() if line.strip() and not line.lstrip().startswith("#")
    ]
    assert test_command in commands
    assert "set -euo pipefail" in commands
    assert os.access(ci, os.X_OK), ".ci/run must be executable"
