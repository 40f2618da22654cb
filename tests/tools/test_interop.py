"""Our state files in standard readers: h5py and MDAnalysis' H5MD reader (Debian's 2.4)."""
import shutil
import subprocess
import warnings

import h5py
import numpy as np
import pytest

from conftest import run


def mda_universe(path, n):
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    import MDAnalysis as mda

    u = mda.Universe.empty(n, trajectory=False)
    u.load_new(str(path), format="H5MD", convert_units=False)
    return u


def test_h5md_layout(tmp):
    run("pack", "--n", "40", "--phi", "0.2", "--out", tmp / "a.h5")
    with h5py.File(tmp / "a.h5") as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert f.attrs["granular_schema"] == 2
        assert f.attrs["granular_kind"] == "state"
        box = f["particles/trajectory/box"]
        assert box.attrs["dimension"] == 3
        assert list(box.attrs["boundary"]) == ["periodic"] * 3
        assert box["edges/value"].shape == (1, 3, 3)
        for name in ("step", "time", "value"):
            assert name in f["particles/trajectory/position"]
        prov = f["parameters/provenance"].attrs
        assert prov["tool"] == "pack" and "--phi 0.2" in prov["command_line"]
        assert "git_describe" in prov and "options" in prov
        assert f["parameters"].attrs["rng_state"]


@pytest.mark.parametrize("tool_args", [["pack", "--n", "90", "--phi", "0.27"],
                                       ["pack", "--phi", "0.3", "--radii", "0.8:27,1:14,1.25:7"]])
def test_mdanalysis_reads_box_and_positions(tmp, tool_args):
    run(*tool_args, "--out", tmp / "a.h5")
    with h5py.File(tmp / "a.h5") as f:
        pos = f["particles/trajectory/position/value"][0]
        edges = f["particles/trajectory/box/edges/value"][0]
    u = mda_universe(tmp / "a.h5", len(pos))
    assert u.trajectory.n_frames == 1
    np.testing.assert_allclose(u.atoms.positions, pos, rtol=1e-6, atol=1e-5)
    np.testing.assert_allclose(u.dimensions[:3], np.diag(edges), rtol=1e-6)
    np.testing.assert_allclose(u.dimensions[3:], 90.0)


def test_h5dump_shows_documented_groups(tmp):
    if shutil.which("h5dump") is None:
        pytest.fail("h5dump missing: scripts/install-deps.sh installs hdf5-tools")
    run("pack", "--n", "20", "--phi", "0.2", "--out", tmp / "a.h5")
    out = subprocess.run(["h5dump", "-H", str(tmp / "a.h5")], capture_output=True, text=True).stdout
    for group in ["h5md", "particles", "trajectory", "box", "edges", "position", "radius", "connectivity",
                  "contacts", "parameters", "provenance"]:
        assert f'GROUP "{group}"' in out or f'DATASET "{group}"' in out, group
