"""What the module's tests share: the `wallflow` binary of the same build
(WALLFLOW_EXE, set by ctest) run into a temporary folder, to compare with."""

import os
import subprocess

import pytest


@pytest.fixture(scope="session")
def wallflow_exe():
    exe = os.environ.get("WALLFLOW_EXE")
    assert exe and os.access(exe, os.X_OK), "WALLFLOW_EXE must name the wallflow binary (ctest sets it)"
    return exe


@pytest.fixture
def cli(wallflow_exe, tmp_path):
    """cli(*args) runs `wallflow ARGS` from the repository root; returns the CompletedProcess."""
    root = os.path.join(os.path.dirname(__file__), "..", "..")

    def run(*args, check=True):
        r = subprocess.run([wallflow_exe, *map(str, args)], cwd=root, capture_output=True, text=True,
                           stdin=subprocess.DEVNULL, timeout=600)
        if check:
            assert r.returncode == 0, f"wallflow {' '.join(map(str, args))}: {r.stderr}"
        return r

    return run


def cli_error(result):
    """The one line `wallflow` prints on bad input, without its 'wallflow: error: ' prefix."""
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    prefix = "wallflow: error: "
    assert lines[0].startswith(prefix), lines[0]
    return lines[0][len(prefix):]
