"""XDMF sidecars: valid XML, every referenced dataset exists with the stated shape, the geometry is
what the state file says, periodic contacts never span the cell, and ParaView's legacy reader opens
them with the right points, cells and time steps."""
import json
import os
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest
from conftest import pvpython, viz_cli

from granular_analysis import io as gio
from granular_viz import network, xdmf

VTK_VERTEX, VTK_POLY_VERTEX, VTK_LINE, VTK_POLY_LINE = 1, 2, 3, 4


def _hdf_items(root):
    """All Format=HDF DataItems: (element, file, path, dims)."""
    out = []
    for el in root.iter("DataItem"):
        if el.get("Format") == "HDF":
            file, path = el.text.strip().split(":", 1)
            out.append((el, file, path, tuple(int(v) for v in el.get("Dimensions").split())))
    return out


def _eval(item, parent_of):
    """Read the array a DataItem (plain HDF or HyperSlab of HDF) describes."""
    if item.get("ItemType") == "HyperSlab":
        sel, src = list(item)
        nd = int(sel.get("Dimensions").split()[1])
        v = [int(x) for x in sel.text.split()]
        start, stride, count = v[:nd], v[nd:2 * nd], v[2 * nd:]
        a = _eval(src, parent_of)
        sl = tuple(slice(s, s + c * st, st) for s, st, c in zip(start, stride, count))
        dims = tuple(int(x) for x in item.get("Dimensions").split())
        return a[sl].reshape(dims)
    file, path = item.text.strip().split(":", 1)
    with h5py.File(file, "r") as f:
        return f[path][()].reshape(tuple(int(x) for x in item.get("Dimensions").split()))


def _grids(root):
    """[(time, {grid name: element})] of the temporal collection."""
    temporal = root.find("Domain/Grid")
    assert temporal.get("CollectionType") == "Temporal"
    out = []
    for g in temporal.findall("Grid"):
        out.append((float(g.find("Time").get("Value")), {c.get("Name"): c for c in g.findall("Grid")}))
    return out


@pytest.mark.parametrize("name", ["run2d", "run3d", "empty2d", "state2d"])
def test_sidecar_is_valid_and_consistent(synth, tmp_path, name):
    src, exp = synth[name]
    xmf = xdmf.write_xdmf(src, str(tmp_path / f"{name}.xmf"))
    root = ET.parse(xmf).getroot()  # valid XML
    assert root.tag == "Xdmf" and root.get("Version") == "2.0"
    # every heavy-data reference: absolute path, dataset present, Dimensions == its shape
    items = _hdf_items(root)
    assert items
    for el, file, path, dims in items:
        assert os.path.isabs(file), file
        with h5py.File(file, "r") as f:
            assert path in f, (file, path)
            assert int(np.prod(f[path].shape)) == int(np.prod(dims)), (path, f[path].shape, dims)
            assert f[path].shape == dims or f[path].shape == dims[:1], (path, f[path].shape, dims)
    # particle data comes from the state file itself (nothing copied)
    srcs = {file for _, file, path, _ in items if path.startswith("/particles/trajectory")}
    assert srcs == {str(src)}
    steps = _grids(root)
    assert len(steps) == exp["T"]
    times = [t for t, _ in steps]
    assert all(b > a for a, b in zip(times, times[1:])) or len(times) == 1
    with gio.StateFile(src) as sf:
        for t, (_, g) in enumerate(steps):
            fr = sf.frame(t)
            p = g["particles"]
            assert p.find("Topology").get("TopologyType") == "Polyvertex"
            assert int(p.find("Topology").get("NumberOfElements")) == exp["N"]
            pos = _eval(p.find("Geometry/DataItem"), None)
            np.testing.assert_array_equal(pos, fr.position)
            attrs = {a.get("Name"): a for a in p.findall("Attribute")}
            assert {"radius", "contact_count", "net_force"} <= set(attrs)
            if sf.has_rotation:
                np.testing.assert_array_equal(_eval(attrs["rotation"].find("DataItem"), None).reshape(exp["N"], -1),
                                              sf.h5[gio.ROTATION_VALUE][t].reshape(exp["N"], -1))
            np.testing.assert_array_equal(_eval(attrs["contact_count"].find("DataItem"), None),
                                          network.contact_count(fr))
            if "potential" in sf.particle_field_names:
                np.testing.assert_array_equal(_eval(attrs["potential"].find("DataItem"), None),
                                              fr.particle_fields["potential"])
            M, C = exp["M"][t], exp["crossing"][t]
            if M == 0:
                assert "contacts" not in g
                continue
            c = g["contacts"]
            assert c.find("Topology").get("TopologyType") == "Polyline"
            assert int(c.find("Topology").get("NumberOfElements")) == M + C
            cattrs = {a.get("Name"): a for a in c.findall("Attribute")}
            want = {"normal_force", "tangential_force", "sliding", "contact", "part"}
            if "current" in sf.contact_field_names:
                want.add("current")
            assert want <= set(cattrs)
            seg = _eval(c.find("Topology/DataItem"), None)
            pts = _eval(c.find("Geometry/DataItem"), None)
            row = _eval(cattrs["contact"].find("DataItem"), None)
            part = _eval(cattrs["part"].find("DataItem"), None)
            fn = _eval(cattrs["normal_force"].find("DataItem"), None)
            np.testing.assert_array_equal(fn, fr.normal_force[row])
            # each contact appears once whole or twice as two spokes; counted once with part <= 1
            assert sorted(row[part <= 1]) == list(range(M))
            a, b = pts[seg[:, 0]], pts[seg[:, 1]]
            # every segment starts at its particle's centre ...
            start_particle = np.where(part == 2, fr.j[row], fr.i[row])
            np.testing.assert_allclose(a, fr.position[start_particle], atol=1e-12)
            # ... and no segment spans the cell: length at most r_i + r_j (plus the synthetic
            # files' near-contact gap, 5% of a diameter)
            L = np.linalg.norm(b - a, axis=1)
            assert L.max() <= (fr.radius[fr.i[row]] + fr.radius[fr.j[row]]).max() * 1.06
            # spokes end at the contact point, inside their own particle
            sp = part > 0
            assert np.all(L[sp] <= np.where(part[sp] == 1, fr.radius[fr.i[row[sp]]], fr.radius[fr.j[row[sp]]]) * 1.06)
            # whole segments (shift 0) end at j's centre
            wh = part == 0
            np.testing.assert_allclose(b[wh], fr.position[fr.j[row[wh]]], atol=1e-12)
            cell = g["cell"]
            assert int(cell.find("Topology").get("NumberOfElements")) == (4 if exp["dim"] == 2 else 12)


def test_real_packing_sidecar(tool_files, tmp_path):
    for key in ("pack", "pack2d"):
        xmf = xdmf.write_xdmf(tool_files[key], str(tmp_path / f"{key}.xmf"))
        root = ET.parse(xmf).getroot()
        steps = _grids(root)
        assert len(steps) == 1 and "contacts" not in steps[0][1]  # loose packing: no contacts


def test_cli_refuses_to_overwrite(synth, tmp_path):
    src, _ = synth["state2d"]
    out = tmp_path / "s.xmf"
    assert viz_cli("xdmf", src, "--out", out).stdout.strip() == str(out)
    p = viz_cli("xdmf", src, "--out", out, check=False)
    assert p.returncode == 1 and "exists" in p.stderr and len(p.stderr.strip().splitlines()) == 1
    viz_cli("xdmf", src, "--out", out, "--force")


def test_default_sidecar_next_to_file(synth, tmp_path):
    src, _ = synth["state2d"]
    local = tmp_path / "copy.h5"
    local.write_bytes(src.read_bytes())
    viz_cli("xdmf", local)
    assert (tmp_path / "copy.xmf").exists() and (tmp_path / "copy.xmf.h5").exists()


def _probe(paths):
    pvpython()
    from granular_viz import pvrender

    p = pvrender.run_pvpython([os.path.join(os.path.dirname(__file__), "pv_probe.py"), *map(str, paths)], timeout=900)
    assert p.returncode == 0, p.stderr[-2000:]
    errors = [line for line in (p.stdout + p.stderr).splitlines() if "ERR|" in line]
    assert not errors, errors[:5]  # the legacy reader must not complain (e.g. about caching)
    out = {}
    for line in p.stdout.splitlines():
        if line.startswith("PROBE "):
            d = json.loads(line[6:])
            out[d["file"]] = d
    return out


def test_paraview_legacy_reader_opens_sidecars(synth, tool_files, tmp_path):
    cases = {}
    for name, (src, exp) in synth.items():
        cases[name] = (src, exp, xdmf.write_xdmf(src, str(tmp_path / f"{name}.xmf")))
    for key, src in tool_files.items():
        with gio.StateFile(src) as sf:
            M = [int(sf.offset[t + 1] - sf.offset[t]) for t in range(sf.n_frames)]
            C = [int(network.crosses_boundary(sf.frame(t)).sum()) for t in range(sf.n_frames)]
            exp = dict(T=sf.n_frames, N=sf.n_particles, M=M, crossing=C, dim=sf.dim)
        cases["tool-" + key] = (src, exp, xdmf.write_xdmf(src, str(tmp_path / f"tool-{key}.xmf")))
    res = _probe([c[2] for c in cases.values()])
    for name, (src, exp, xmf) in cases.items():
        r = res[xmf]
        assert len(r["steps"]) == exp["T"], name
        if exp["T"] > 1:
            assert len(r["times"]) == exp["T"], name
        with gio.StateFile(src) as sf:
            for t, g in enumerate(r["steps"]):
                p = g["particles"]
                assert p["points"] == exp["N"] and p["cells"] == exp["N"], name
                assert p["cell_types"] in ([VTK_POLY_VERTEX], [VTK_VERTEX]), p["cell_types"]
                assert {"radius", "contact_count", "net_force"} <= set(p["point_arrays"])
                assert ("rotation" in p["point_arrays"]) == sf.has_rotation
                x = sf.frame(t).position[:5]
                got = np.array(p["first_points"])
                np.testing.assert_allclose(got[:, :exp["dim"]], x, rtol=1e-12, atol=1e-12)  # not a cached frame
                if exp["dim"] == 2:
                    assert np.all(got[:, 2] == 0)
                if exp["M"][t]:
                    c = g["contacts"]
                    assert c["cells"] == exp["M"][t] + exp["crossing"][t], name
                    assert c["points"] == 2 * c["cells"]
                    assert c["cell_types"] in ([VTK_POLY_LINE], [VTK_LINE])
                    assert {"normal_force", "tangential_force", "sliding", "contact", "part"} <= set(c["cell_arrays"])
                    fr = sf.frame(t)
                    expected = fr.normal_force.sum() + fr.normal_force[network.crosses_boundary(fr)].sum()
                    assert c["normal_force_sum"] == pytest.approx(expected, rel=1e-9, abs=1e-12)
                else:
                    assert "contacts" not in g
                assert g["cell"]["cells"] == (4 if exp["dim"] == 2 else 12)


@pytest.mark.parametrize("key", ["deform", "deform2d"])
def test_net_force_balances_on_real_runs(tool_files, key):
    """The sidecar's net_force uses the file's convention (tangential force acts on j): on the
    converged frames of a real deform run every particle is in balance."""
    with gio.StateFile(tool_files[key]) as sf:
        conv = sf.observable_series("converged")
        for t in range(sf.n_frames):
            fr = sf.frame(t)
            if conv is not None and not np.all(conv[1][np.isclose(conv[0], fr.time)] == 1):
                continue
            mean = fr.normal_force[fr.normal_force > 0].mean()
            assert np.linalg.norm(network.net_force(fr), axis=1).max() < 1e-4 * mean
            assert np.abs(fr.tangential_force).max() > 1e-3 * mean or t == 0  # friction really present
