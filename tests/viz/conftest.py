"""Fixtures for the visualisation tests: synthetic files in the tools' layout, and real output of
every tool (GRANULAR_BIN, default build/bin).  Run with /usr/bin/pytest tests/viz."""
import os
import pathlib
import shutil
import subprocess
import sys

import h5py
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "analysis"))
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
PYTHON = "/usr/bin/python3"
# GRANULAR_BIN (a folder, or a ':' search path) names exactly where the tools are.  Without it,
# build/bin first, then the other build*/bin folders (tools being written in parallel).
if os.environ.get("GRANULAR_BIN"):
    SEARCH = [pathlib.Path(p) for p in os.environ["GRANULAR_BIN"].split(":") if p]
else:
    SEARCH = [ROOT / "build" / "bin"] + sorted(p for p in ROOT.glob("build*/bin") if p != ROOT / "build" / "bin")

import synthetic  # noqa: E402


def tool_path(name):
    for d in SEARCH:
        if (d / name).exists():
            return d / name
    return None


def run_tool(name, *args, timeout=900):
    if tool_path(name) is None:
        pytest.fail(f"{name} is missing (looked in {', '.join(map(str, SEARCH))}): build the tools first (make)")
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


def pvpython():
    """The headless pvpython command. ParaView and xvfb are test dependencies (`make test` installs
    them through scripts/install-viz-deps.sh): without them the test fails and says so."""
    pv = shutil.which("pvpython")
    if pv is None:
        pytest.fail("ParaView is missing (pvpython not found): scripts/install-viz-deps.sh installs it")
    if shutil.which("xvfb-run") is None and not os.environ.get("DISPLAY"):
        pytest.fail("xvfb-run is missing and there is no DISPLAY: scripts/install-viz-deps.sh installs xvfb")
    from granular_viz import pvrender

    return pvrender.pvpython_command()


# scope "package": tests/viz is no Python package, so pytest keeps these for the whole run
@pytest.fixture(scope="package")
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


@pytest.fixture(scope="package")
def tool_files(tmp_path_factory):
    """Real output of every tool, small and quick: {key: path}.

    pack, shuffle, compact, deform, conduct: 3D; pack2d, compact2d, deform2d, conduct2d: 2D. The
    compactions jam bidisperse packings at P = 1e-3 (--stop-at-jamming), deform shears them and
    conduct reads the deform runs. A tool that is missing or fails fails every test that uses this."""
    d = tmp_path_factory.mktemp("tools")
    files = {}
    run_tool("pack", "--dim", "3", "--n", "80", "--phi", "0.3", "--seed", "3", "--out", d / "loose.h5")
    files["pack"] = d / "loose.h5"
    run_tool("pack", "--dim", "2", "--n", "132", "--phi", "0.43", "--seed", "1", "--out", d / "loose2d.h5")
    files["pack2d"] = d / "loose2d.h5"
    run_tool("shuffle", files["pack"], "--seed", "4", "--out", d / "loose2.h5")
    files["shuffle"] = d / "loose2.h5"
    for dim, n, radii, phi_loose, phi_cap in ((3, 80, "0.8:40,1.1:40", 0.3, 0.75), (2, 60, "0.8:30,1.1:30", 0.5, 0.95)):
        suffix = "" if dim == 3 else "2d"
        loose = d / f"bi{dim}d.h5"
        run_tool("pack", "--dim", dim, "--n", n, "--radii", radii, "--phi", phi_loose, "--seed", 7, "--out", loose)
        dense = d / f"compact{dim}d.h5"
        run_tool("compact", loose, "--phi", phi_cap, "--stop-at-jamming", "--pressure", "1e-3", "--out", dense)
        with h5py.File(dense) as f:
            jammed = f["parameters"].attrs.get("jammed", 0)  # an integer (schema 2) or "1"/"0" (schema 1)
            if int(jammed.decode() if isinstance(jammed, bytes) else jammed) != 1:
                pytest.fail(f"compact did not jam the {dim}D fixture {loose} at P = 1e-3")
        files["compact" + suffix] = dense
        run_tool("deform", dense, "--mode", "simple-shear", "--strain", "0.002", "--increment", "1e-3", "--tolerance", "1e-6",
                 "--mu", "0.3", "--pressure", "1e-3", "--snapshot-every", "1", "--out", d / f"deform{suffix}.h5")
        files["deform" + suffix] = d / f"deform{suffix}.h5"
        run_tool("conduct", files["deform" + suffix], "--out", d / f"conduct{suffix}.h5")
        files["conduct" + suffix] = d / f"conduct{suffix}.h5"
    return files
