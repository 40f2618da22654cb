"""Fixtures for the visualisation tests: synthetic files in the tools' layout, and real tool output
when the tools exist (GRANULAR_BIN, default build/bin).  Run with /usr/bin/pytest tests/viz."""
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

import densify  # noqa: E402
import synthetic  # noqa: E402


def tool_path(name):
    for d in SEARCH:
        if (d / name).exists():
            return d / name
    return None


# Why a tool that exists produced no file for the fixtures (used in skip reasons).
TOOL_NOTES = {}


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
    """Real tool output for every tool that is built, small and quick: {key: path}.

    pack, shuffle, compact, deform, conduct: 3D; pack2d, dense2d, deform2d, conduct2d: 2D.
    Until `compact` exists, deform starts from densify.py's stand-in dense states ("dense3d",
    "dense2d": pack output squeezed and relaxed in Python, contacts from overlaps); until `deform`
    exists, conduct runs on synthetic lattice runs.  Missing tools leave their keys out."""
    d = tmp_path_factory.mktemp("tools")
    files = {}
    if not have_tool("pack"):
        return files
    run_tool("pack", "--dim", "3", "--n", "80", "--phi", "0.3", "--seed", "3", "--out", d / "loose.h5")
    files["pack"] = d / "loose.h5"
    run_tool("pack", "--dim", "2", "--n", "132", "--phi", "0.43", "--seed", "1", "--out", d / "loose2d.h5")
    files["pack2d"] = d / "loose2d.h5"
    if have_tool("shuffle"):
        run_tool("shuffle", files["pack"], "--seed", "4", "--out", d / "loose2.h5")
        files["shuffle"] = d / "loose2.h5"
    # dense inputs: the real compact, else the stand-in
    for dim, n, radii, phi_loose, phi_dense in ((3, 80, "0.8:40,1.1:40", 0.3, 0.66), (2, 60, "0.8:30,1.1:30", 0.5, 0.86)):
        key = "dense3d" if dim == 3 else "dense2d"
        loose = d / f"bi{dim}d.h5"
        run_tool("pack", "--dim", dim, "--n", n, "--radii", radii, "--phi", phi_loose, "--seed", 7, "--out", loose)
        out = None
        if have_tool("compact"):  # the real compact: its state is the dense input if it jammed
            c = d / f"compact{dim}d.h5"
            p = subprocess.run([str(tool_path("compact")), str(loose), "--phi", str(phi_dense - 0.04), "--pressure",
                                "1e-3", "--out", str(c)], capture_output=True, text=True, timeout=900)
            if p.returncode == 0 and c.exists():
                files["compact" if dim == 3 else "compact2d"] = c
                with h5py.File(c) as f:
                    if f["parameters"].attrs.get("jammed", "0") in ("1", b"1"):
                        out = c
            else:
                TOOL_NOTES["compact"] = f"compact failed ({p.returncode}): {p.stderr.strip().splitlines()[-1:]}"
        if out is None:  # compact missing, failed or not jammed: the Python stand-in
            out = d / f"{key}.h5"
            densify.main(str(loose), str(out), phi_dense, 1e-3)
        files[key] = out
    if have_tool("deform"):
        for key, src in (("deform", files["dense3d"]), ("deform2d", files["dense2d"])):
            run_tool("deform", src, "--mode", "simple-shear", "--strain", "0.002", "--increment", "1e-3",
                     "--mu", "0.3", "--pressure", "1e-3", "--snapshot-every", "1", "--out", d / f"{key}.h5")
            files[key] = d / f"{key}.h5"
    if have_tool("conduct"):
        if "deform" in files:
            inputs = (("conduct", files["deform"]), ("conduct2d", files["deform2d"]))
        else:  # no deform yet: real conduct output on synthetic lattice runs
            inputs = []
            for dim, n, key in ((3, 3, "conduct"), (2, 10, "conduct2d")):
                src = d / f"synthetic{dim}d.h5"
                synthetic.write(src, dim=dim, n=n, frames=3, conduction=False)
                inputs.append((key, src))
        for key, src in inputs:
            run_tool("conduct", src, "--out", d / f"{key}.h5")
            files[key] = d / f"{key}.h5"
    return files
