"""Shared fixtures for the analysis and workflow tests (run with /usr/bin/pytest tests/python)."""
import os
import sys

import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(REPO, "analysis"))
sys.path.insert(0, os.path.join(REPO, "workflow", "lib"))
TOOLS = ("pack", "shuffle", "compact", "deform", "conduct", "rdf")


def real_bin() -> str:
    """The built tools: $GRANULAR_BIN (set by `make test`; may be a ':' search path) or build/bin."""
    raw = os.environ.get("GRANULAR_BIN", os.path.join(REPO, "build", "bin"))
    return ":".join(os.path.abspath(d) for d in raw.split(":"))


def tool_path(name: str) -> str | None:
    for d in real_bin().split(":"):
        p = os.path.join(d, name)
        if os.access(p, os.X_OK):
            return p
    return None


def have_tool(name: str) -> bool:
    return tool_path(name) is not None


@pytest.fixture(scope="package")
def repo():
    return REPO


@pytest.fixture
def tool():
    """tool('pack') -> path; a tool that is not built fails the test that needs it."""
    def get(name):
        p = tool_path(name)
        if p is None:
            pytest.fail(f"{name} is missing in {real_bin()}: build the tools first (make)")
        return p
    return get
