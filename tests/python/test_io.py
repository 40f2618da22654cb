"""The loader (granular_analysis.io) on files in the tools' layout: synthetic round trip and real files."""
import json
import subprocess

import numpy as np
import pytest

from granular_analysis import io


def synthetic_run(dim=3, n=5, frames=3, m=4, seed=0):
    rng = np.random.default_rng(seed)
    fr = []
    for t in range(frames):
        fr.append({"step": 10 * t, "time": 0.01 * t, "edges": np.tril(rng.uniform(1, 2, (dim, dim))) + 5 * np.eye(dim),
                   "position": rng.uniform(0, 5, (n, dim)), "rotation": rng.normal(size=(n, 1 if dim == 2 else 3)),
                   "fields": {"potential": rng.normal(size=n)},
                   "contacts": {"i": rng.integers(0, n, m + t), "j": rng.integers(0, n, m + t),
                                "shift": rng.integers(-1, 2, (m + t, dim)), "normal_force": rng.uniform(0, 1, m + t),
                                "tangential_force": rng.normal(size=(m + t, dim)),
                                "sliding": rng.integers(0, 2, m + t).astype(np.uint8),
                                "resistance_ohm": rng.uniform(1, 2, m + t)}})
    T = 7
    steps = np.arange(T)
    obs = {"strain": (steps, steps * 1e-3, steps * 1e-3),
           "stress": (steps, steps * 1e-3, rng.normal(size=(T, dim, dim))),
           "coordination": (steps, steps * 1e-3, rng.uniform(4, 6, T)),
           "converged": (steps, steps * 1e-3, np.ones(T, np.uint8)),
           "rdf_like": (np.arange(2), np.zeros(2), np.ones(2))}
    return {"kind": "run", "dim": dim, "radius": rng.uniform(0.8, 1.25, n), "frames": fr, "observables": obs,
            "parameters": {"mu": 0.3, "mode": "triaxial"}, "provenance": {"tool": "deform", "parents": ["a.h5"]},
            "tables": {"rdf": {"r": np.linspace(0, 3, 4), "g": np.ones(4)}}}


@pytest.mark.parametrize("dim", [2, 3])
def test_round_trip(tmp_path, dim):
    model = synthetic_run(dim)
    path = tmp_path / "run.h5"
    io.write(path, model)
    ds = io.load(path)
    assert ds.attrs["kind"] == "run" and ds.attrs["dim"] == dim and ds.attrs["complete"] == 1
    assert ds.sizes["frame"] == 3 and ds.sizes["particle"] == 5
    for t, fr in enumerate(model["frames"]):
        np.testing.assert_array_equal(ds["edges"].values[t], fr["edges"])
        np.testing.assert_array_equal(ds["position"].values[t], fr["position"])
        np.testing.assert_array_equal(ds["rotation"].values[t], fr["rotation"])
        np.testing.assert_array_equal(ds["potential"].values[t], fr["fields"]["potential"])
        c = io.contacts_of_frame(ds, t)
        for key, var in (("i", "contact_i"), ("j", "contact_j"), ("shift", "contact_shift"),
                         ("normal_force", "normal_force"), ("tangential_force", "tangential_force"),
                         ("sliding", "sliding"), ("resistance_ohm", "contact_resistance_ohm")):
            np.testing.assert_array_equal(c[var].values, fr["contacts"][key])
        # branch vectors l = x_j + shift . H - x_i
        x, h = fr["position"], fr["edges"]
        cc = fr["contacts"]
        np.testing.assert_allclose(io.branch_vectors(ds, t), x[cc["j"]] + cc["shift"] @ h - x[cc["i"]])
    np.testing.assert_array_equal(ds["radius"].values, model["radius"])
    np.testing.assert_array_equal(ds["stress"].values, model["observables"]["stress"][2])
    assert ds["stress"].dims == ("row", "axis", "axis2")
    assert ds["rdf_like"].dims == ("rdf_like_row",)  # own step array -> own dimension
    assert io.observable(ds, "coordination").dims == ("row",)
    assert ds.attrs["param_mu"] == "0.3"
    assert json.loads(ds.attrs["provenance_parents"]) == ["a.h5"]
    np.testing.assert_array_equal(ds["rdf_g"].values, np.ones(4))


def test_incomplete_refused(tmp_path):
    model = synthetic_run()
    model["complete"] = 0
    io.write(tmp_path / "x.h5", model)
    with pytest.raises(io.LayoutError, match="incomplete"):
        io.load(tmp_path / "x.h5")
    assert io.load(tmp_path / "x.h5", require_complete=False).attrs["complete"] == 0


def test_not_ours(tmp_path):
    import h5py
    with h5py.File(tmp_path / "y.h5", "w") as f:
        f["a"] = 1
    with pytest.raises(io.LayoutError, match="granular_schema"):
        io.load(tmp_path / "y.h5")


@pytest.mark.parametrize("dim,radii", [(2, None), (3, "0.8:27,1:14,1.25:7")])
def test_real_pack_file(tmp_path, tool, dim, radii):
    pack = tool("pack")
    n = 48
    cmd = [pack, "--dim", str(dim), "--n", str(n), "--phi", "0.3", "--seed", "3", "--out", str(tmp_path / "p.h5")]
    if radii:
        cmd += ["--radii", radii]
    subprocess.run(cmd, check=True, capture_output=True)
    ds = io.load(tmp_path / "p.h5")
    assert ds.attrs["kind"] == "state" and ds.attrs["dim"] == dim
    assert ds.attrs["provenance_tool"] == "pack"
    x, r, h = ds["position"].values[-1], ds["radius"].values, ds["edges"].values[-1]
    assert x.shape == (n, dim) and np.all(np.isfinite(x))
    vol = np.sum(np.pi * r ** 2) if dim == 2 else np.sum(4 / 3 * np.pi * r ** 3)
    assert vol / abs(np.linalg.det(h)) == pytest.approx(0.3, rel=1e-6)
    assert np.allclose(h, np.tril(h))  # lower-triangular cell
    # no overlaps (minimum image)
    s = x @ np.linalg.inv(h)
    ds_ = s[:, None] - s[None]
    ds_ -= np.round(ds_)
    dist = np.linalg.norm(ds_ @ h, axis=-1) + np.eye(n) * 1e9
    assert np.all(dist >= (r[:, None] + r[None]) * (1 - 1e-9))
    # a shuffled realization keeps cell and sizes
    subprocess.run([tool("shuffle"), str(tmp_path / "p.h5"), "--seed", "4", "--out", str(tmp_path / "q.h5")],
                   check=True, capture_output=True)
    q = io.load(tmp_path / "q.h5")
    np.testing.assert_allclose(q["edges"].values[-1], h)
    np.testing.assert_allclose(np.sort(q["radius"].values), np.sort(r))
    assert not np.allclose(q["position"].values[-1], x)


def test_real_run_file(tmp_path, tool):
    """deform output through the loader and the per-realization table. The input is jammed at P by
    --stop-at-jamming (24 spheres compacted to a target phi 0.58 would carry no pressure, and deform
    refuses them); the frictional run takes about a second with relaxation first."""
    from granular_analysis import mechanics
    pack, compact, deform = tool("pack"), tool("compact"), tool("deform")
    subprocess.run([pack, "--dim", "3", "--n", "24", "--phi", "0.3", "--seed", "1", "--out", str(tmp_path / "l.h5")],
                   check=True, capture_output=True)
    subprocess.run([compact, str(tmp_path / "l.h5"), "--phi", "0.75", "--stop-at-jamming", "--pressure", "4e-5",
                    "--out", str(tmp_path / "d.h5")], check=True, capture_output=True)
    subprocess.run([deform, str(tmp_path / "d.h5"), "--mode", "triaxial", "--strain", "0.004", "--mu", "0.3",
                    "--pressure", "4e-5", "--out", str(tmp_path / "r.h5")], check=True, capture_output=True)
    t = mechanics.run_table(str(tmp_path / "r.h5"))
    for v in ("strain", "stress_ratio", "volumetric_strain", "coordination", "solid_fraction"):
        assert v in t and np.all(np.isfinite(t[v].values)), v


def test_real_rdf_and_conduct_files(tmp_path, tool):
    """rdf and conduct outputs through the loader (conduct on a state compact jammed)."""
    pack, shuffle, rdf = tool("pack"), tool("shuffle"), tool("rdf")
    subprocess.run([pack, "--dim", "3", "--n", "132", "--phi", "0.27", "--seed", "1", "--out", str(tmp_path / "a.h5")],
                   check=True, capture_output=True)
    subprocess.run([shuffle, str(tmp_path / "a.h5"), "--seed", "2", "--out", str(tmp_path / "b.h5")],
                   check=True, capture_output=True)
    subprocess.run([rdf, str(tmp_path / "a.h5"), str(tmp_path / "b.h5"), "--rmax", "3", "--bins", "60",
                    "--out", str(tmp_path / "r.h5")], check=True, capture_output=True)
    g = io.rdf(tmp_path / "r.h5")
    assert g.sizes["r"] == 60 and np.all(np.isfinite(g["g"].values))
    assert np.all(g["g"].values[g["r"].values < 0.95] == 0)
    assert abs(np.mean(g["g"].values[g["r"].values > 2]) - 1) < 0.1
    compact, conduct = tool("compact"), tool("conduct")
    subprocess.run([compact, str(tmp_path / "a.h5"), "--phi", "0.58", "--pressure", "4e-5", "--out",
                    str(tmp_path / "d.h5")], check=True, capture_output=True)
    subprocess.run([conduct, str(tmp_path / "d.h5"), "--law", "hertz", "--out", str(tmp_path / "k.h5")],
                   check=True, capture_output=True)
    k = io.load(tmp_path / "k.h5")
    kex = io.observable(k, "conductivity_exact").values[-1]
    kmf = io.observable(k, "conductivity_meanfield").values[-1]
    assert np.all(np.diag(kex) <= np.diag(kmf) * (1 + 1e-9))  # exact never exceeds the mean field
    # our own mean field from the file's conductances and branch vectors equals conduct's (SI units)
    from granular_analysis.theory import contact
    c = io.contacts_of_frame(k, -1)
    rm = float(k.attrs["param_radius_m"])  # the physical radius conduct used
    vol = abs(np.linalg.det(k["edges"].values[-1])) * rm ** 3
    g = np.nan_to_num(c["contact_conductance"].values, nan=0.0, posinf=0.0)
    ours = contact.meanfield_conductivity(g, io.branch_vectors(k, -1) * rm, vol)
    np.testing.assert_allclose(ours, kmf, rtol=1e-6)
