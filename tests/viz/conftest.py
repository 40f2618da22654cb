"""Fixtures for the visualisation tests: synthetic files in the tools' layout, and real tool output
when the tools exist (GRANULAR_BIN, default build/bin).  Run with /usr/bin/pytest tests/viz."""
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "analysis"))
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
BIN = pathlib.Path(os.environ.get("GRANULAR_BIN", ROOT / "build" / "bin"))
PYTHON = "/usr/bin/python3"
# Without GRANULAR_BIN, tools not yet in build/bin are also looked for in the other build*/bin
# folders (tools being written in parallel); GRANULAR_BIN set means exactly that folder.
SEARCH = [BIN] if "GRANULAR_BIN" in os.environ else [BIN] + sorted(p for p in ROOT.glob("build*/bin") if p != BIN)

import synthetic  # noqa: E402


def tool_path(name):
    for d in SEARCH:
        if (d / name).exists():
            return d / name
    return None


def have_tool(name):
    return tool_path(name) is not None


def run_tool(name, *args, timeout=900):
    if not have_tool(name):
        pytest.skip(f"{name} not built yet (looked in {', '.join(map(str, SEARCH))})")
    p = subprocess.run([str(tool_path(name)), *map(str, args)], capture_output=True, text=True, timeout=timeout)
    if p.returncode != 0:
        raise AssertionError(f"{name} {' '.join(map(str, args))} exited {p.returncode}:\n{p.stderr}")
    return p


def viz_cli(*args, check=True):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "analysis"))
    p = subprocess.run([PYTHON, "-m", "granular_viz", *map(str, args)], capture_output=True, text=True,
                       env=env, timeout=900)
    if check and p.returncode != 0:
        raise AssertionError(f"granular_viz {' '.join(map(str, args))} exited {p.returncode}:\n{p.stderr}")
    return p


def pvpython_or_skip():
    """The headless pvpython command; skip (with the reason) only when ParaView is absent."""
    pv = shutil.which("pvpython")
    if pv is None:
        pytest.skip("ParaView absent (pvpython not found): scripts/install-viz-deps.sh installs it; CI runs this")
    if shutil.which("xvfb-run") is None and not os.environ.get("DISPLAY"):
        pytest.skip("xvfb-run absent and no DISPLAY: scripts/install-viz-deps.sh installs xvfb; CI runs this")
    from granular_viz import pvrender

    return pvrender.pvpython_command()


@pytest.fixture(scope="session")
def synth(tmp_path_factory):
    """Synthetic files: 2D run (with conduction fields), 3D sheared run, 2D with an empty first frame,
    2D state without conduction fields.  Returns {name: (path, expected sizes)}."""
    d = tmp_path_factory.mktemp("synth")
    out = {}
    for name, kw in {
        "run2d": dict(dim=2, n=10, frames=5, gamma_max=0.06),
        "run3d": dict(dim=3, n=3, frames=3, gamma_max=0.06),
        "empty2d": dict(dim=2, n=6, frames=3, empty_frame=True),
        "state2d": dict(dim=2, n=8, frames=1, kind="state", conduction=False, polydisperse=True),
    }.items():
        p = d / f"{name}.h5"
        out[name] = (p, synthetic.write(p, **kw))
    return out


@pytest.fixture(scope="session")
def tool_files(tmp_path_factory):
    """Real tool output for every tool that is built, small and quick: {tool: path}.
    3D unless noted; missing tools are simply absent from the dict."""
    d = tmp_path_factory.mktemp("tools")
    files = {}
    if have_tool("pack"):
        run_tool("pack", "--dim", "3", "--n", "80", "--phi", "0.3", "--seed", "3", "--out", d / "loose.h5")
        files["pack"] = d / "loose.h5"
        run_tool("pack", "--dim", "2", "--n", "132", "--phi", "0.43", "--seed", "1", "--out", d / "loose2d.h5")
        files["pack2d"] = d / "loose2d.h5"
    if have_tool("shuffle") and "pack" in files:
        run_tool("shuffle", files["pack"], "--seed", "4", "--out", d / "loose2.h5")
        files["shuffle"] = d / "loose2.h5"
    if have_tool("compact") and "pack" in files:
        run_tool("compact", files["pack"], "--phi", "0.55", "--pressure", "4e-5", "--out", d / "dense.h5")
        files["compact"] = d / "dense.h5"
    if have_tool("deform") and "compact" in files:
        run_tool("deform", files["compact"], "--mode", "simple-shear", "--strain", "0.004", "--increment", "1e-3",
                 "--mu", "0.3", "--pressure", "4e-5", "--out", d / "run.h5")
        files["deform"] = d / "run.h5"
    if have_tool("conduct") and "deform" in files:
        run_tool("conduct", files["deform"], "--out", d / "run-k.h5")
        files["conduct"] = d / "run-k.h5"
    elif have_tool("conduct"):  # no deform yet: real conduct output on synthetic lattice runs
        for dim, n in ((3, 3), (2, 10)):
            src = d / f"synthetic{dim}d.h5"
            synthetic.write(src, dim=dim, n=n, frames=3, conduction=False)
            run_tool("conduct", src, "--out", d / f"synthetic{dim}d-k.h5")
        files["conduct"] = d / "synthetic3d-k.h5"
        files["conduct2d"] = d / "synthetic2d-k.h5"
    return files
