"""Shared fixtures for the end-to-end tests of the real binaries."""
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = pathlib.Path(os.environ.get("GRANULAR_BIN", ROOT / "build" / "bin"))


def tool(name):
    path = BIN / name
    if not path.exists():
        pytest.fail(f"{path} is missing: build first (make)")
    return str(path)


def run(name, *args, check=True, cwd=None):
    """Run a tool; return the CompletedProcess (text mode)."""
    p = subprocess.run([tool(name), *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=600)
    if check and p.returncode != 0:
        raise AssertionError(f"{name} {' '.join(map(str, args))} exited {p.returncode}:\n{p.stderr}")
    return p


@pytest.fixture
def tmp(tmp_path):
    return tmp_path
