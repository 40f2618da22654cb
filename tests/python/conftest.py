"""Shared fixtures for the analysis and workflow tests (run with /usr/bin/pytest tests/python)."""
import os
import sys

import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(REPO, "analysis"))
sys.path.insert(0, os.path.join(REPO, "workflow", "lib"))
TOOLS = ("pack", "shuffle", "compact", "deform", "conduct", "rdf")


def real_bin() -> str:
    """The built tools: $GRANULAR_BIN (set by `make test`) or build/bin."""
    return os.path.abspath(os.environ.get("GRANULAR_BIN", os.path.join(REPO, "build", "bin")))


def have_tool(name: str) -> bool:
    return os.access(os.path.join(real_bin(), name), os.X_OK)


@pytest.fixture(scope="session")
def repo():
    return REPO


@pytest.fixture
def tool():
    """tool('pack') -> path, or skip with the reason that the binary is not built yet."""
    def get(name):
        p = os.path.join(real_bin(), name)
        if not os.access(p, os.X_OK):
            pytest.skip(f"{name} not built in {real_bin()} (tool still being written)")
        return p
    return get
