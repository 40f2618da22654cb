"""Our files in standard readers: MDAnalysis' H5MD reader (3D files of every tool and a
sheared multi-frame synthetic run), its InterRDF against our `rdf`, xarray through the analysis
loader, and `h5dump -H` against the documented layout (docs/file-format.md, io.cpp)."""
import re
import shutil
import subprocess
import warnings

import h5py
import numpy as np
import pytest
from conftest import run_tool


def mda_universe(path, n):
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    warnings.filterwarnings("ignore", category=UserWarning)
    import MDAnalysis as mda

    u = mda.Universe.empty(n, trajectory=False)
    u.load_new(str(path), format="H5MD", convert_units=False)
    return u


def _mda_matches(path):
    with h5py.File(path, "r") as f:
        pos = f["particles/trajectory/position/value"][()]
        edges = f["particles/trajectory/box/edges/value"][()]
    T, N, D = pos.shape
    assert D == 3
    u = mda_universe(path, N)
    assert u.trajectory.n_frames == T
    for t, ts in enumerate(u.trajectory):
        np.testing.assert_allclose(u.atoms.positions, pos[t], rtol=1e-6, atol=1e-5)
        np.testing.assert_allclose(ts.triclinic_dimensions, edges[t], rtol=1e-6, atol=1e-5)
    return T


THREE_D_TOOLS = ["pack", "shuffle", "compact", "deform", "conduct"]


@pytest.mark.parametrize("tool", THREE_D_TOOLS)
def test_mdanalysis_reads_tool_output(tool_files, tool):
    T = _mda_matches(tool_files[tool])
    if tool in ("deform", "conduct"):
        assert T > 1


def test_mdanalysis_reads_sheared_run(synth):
    """Triclinic (sheared x with height z, lower-triangular) cell over several frames."""
    src, exp = synth["run3d"]
    assert _mda_matches(src) == exp["T"]
    with h5py.File(src) as f:
        assert f["particles/trajectory/box/edges/value"][-1][2, 0] > 0  # really sheared


def test_interrdf_agrees_with_rdf_tool(tmp_path):
    import MDAnalysis.analysis.rdf as mrdf

    # an ensemble of loose 3D packings, larger than the other fixtures so g(r) is not all noise
    files = []
    for seed in (11, 12, 13):
        p = tmp_path / f"l{seed}.h5"
        run_tool("pack", "--dim", "3", "--n", "400", "--phi", "0.27", "--seed", seed, "--out", p)
        files.append(p)
    out = tmp_path / "rdf.h5"
    run_tool("rdf", *files, "--rmax", "3", "--bins", "30", "--out", out)
    with h5py.File(out) as f:
        r, g, gerr = (f[f"tables/rdf/{c}"][()] for c in ("r", "g", "g_stderr"))
    gs = []
    for p in files:
        with h5py.File(p) as f:
            N = f["particles/trajectory/radius"].shape[0]
            dmean = 2 * f["particles/trajectory/radius"][()].mean()
        u = mda_universe(p, N)
        dr = r[1] - r[0]
        lo, hi = (r[0] - dr / 2) * dmean, (r[-1] + dr / 2) * dmean
        a = mrdf.InterRDF(u.atoms, u.atoms, nbins=len(r), range=(lo, hi), exclusion_block=(1, 1))
        a.run()
        np.testing.assert_allclose(a.results.bins / dmean, r, rtol=1e-6, atol=1e-9)
        gs.append(a.results.rdf)
    gm = np.mean(gs, axis=0)
    # Same estimator and normalisation (pairs over N(N-1), shell volume, mean over realizations):
    # they agree to MDAnalysis' float32 positions, far inside the ensemble's standard error.
    assert gm[r > 1.1].max() > 1.1  # a real contact peak, not an empty comparison
    np.testing.assert_allclose(g, gm, rtol=1e-4, atol=1e-4)
    assert np.all(np.isfinite(gerr)) and gerr.max() > 0


def test_xarray_opens_observables_through_loader(synth):
    from granular_analysis import io as gio

    src, exp = synth["run2d"]
    ds = gio.load(src)
    assert ds.sizes["frame"] == exp["T"] and ds.sizes["particle"] == exp["N"]
    assert "stress_ratio" in ds and "strain" in ds


# ---------------------------------------------------------------- h5dump -H
def parse_h5dump(text):
    """{path: {"kind": GROUP|DATASET, "type": str, "dims": tuple}} plus {path@attr: ...} for attributes."""
    out, stack = {}, []
    for line in text.splitlines():
        s = line.strip()
        m = re.match(r'(GROUP|DATASET|ATTRIBUTE) "([^"]*)" \{$', s)
        if m:
            kind, name = m.groups()
            parent = stack[-1][1] if stack else ""
            if kind == "ATTRIBUTE":
                path = f"{parent}@{name}"
            elif name == "/":
                path = "/"
            else:
                path = f"{parent.rstrip('/')}/{name}"
            out[path] = {"kind": kind, "type": None, "dims": None}
            stack.append((kind, path))
            continue
        if s.startswith("DATATYPE") and stack:
            out[stack[-1][1]]["type"] = s.split()[1]
            if s.endswith("{"):
                stack.append(("TYPE", stack[-1][1]))
            continue
        if s.startswith("DATASPACE") and stack:
            m = re.search(r"SIMPLE \{ \( ([^)]*) \)", s)
            out[stack[-1][1]]["dims"] = tuple(int(v) for v in m.group(1).split(",")) if m else ()
            continue
        if s == "}" and stack:
            stack.pop()
    return out


def check_layout(path):
    """Assert the documented layout; return the parsed dump."""
    if shutil.which("h5dump") is None:
        pytest.fail("h5dump missing: scripts/install-deps.sh installs hdf5-tools")
    text = subprocess.run(["h5dump", "-H", str(path)], capture_output=True, text=True, check=True).stdout
    d = parse_h5dump(text)
    for a in ("granular_schema", "granular_kind", "complete"):
        assert f"/@{a}" in d, a
    for g in ("/h5md", "/parameters", "/parameters/provenance"):
        assert d[g]["kind"] == "GROUP", g
    assert "/h5md@version" in d and d["/h5md@version"]["dims"] == (2,)
    for a in ("tool", "version", "git_describe", "command_line", "options", "parents", "parent_provenance"):
        assert f"/parameters/provenance@{a}" in d, a
    tr = "/particles/trajectory"
    if tr not in d:
        return d  # e.g. an rdf file: tables only
    F64, I64, I32, U8 = "H5T_IEEE_F64LE", "H5T_STD_I64LE", "H5T_STD_I32LE", "H5T_STD_U8LE"
    assert f"{tr}/box@dimension" in d and f"{tr}/box@boundary" in d
    T, N, D = d[f"{tr}/position/value"]["dims"]
    assert D in (2, 3)
    want = {
        f"{tr}/box/edges/step": (I64, (T,)), f"{tr}/box/edges/time": (F64, (T,)),
        f"{tr}/box/edges/value": (F64, (T, D, D)),
        f"{tr}/position/step": (I64, (T,)), f"{tr}/position/time": (F64, (T,)),
        f"{tr}/position/value": (F64, (T, N, D)), f"{tr}/radius": (F64, (N,)),
    }
    c = "/connectivity/contacts"
    M = d[f"{c}/i"]["dims"][0]
    want.update({f"{c}/offset": (I64, (T + 1,)), f"{c}/step": (I64, (T,)), f"{c}/time": (F64, (T,)),
                 f"{c}/i": (I32, (M,)), f"{c}/j": (I32, (M,)), f"{c}/shift": (I32, (M, D)),
                 f"{c}/normal_force": (F64, (M,)), f"{c}/tangential_force": (F64, (M, D)),
                 f"{c}/sliding": (U8, (M,))})
    if f"{tr}/rotation/value" in d:
        want[f"{tr}/rotation/value"] = (F64, (T, N, 1 if D == 2 else 3))
    for p, (ty, dims) in want.items():
        assert p in d and d[p]["kind"] == "DATASET", p
        assert d[p]["type"] == ty and d[p]["dims"] == dims, (p, d[p], ty, dims)
    core = {"box", "position", "rotation", "radius"}
    for p, v in d.items():
        parts = p.split("/")
        # per-particle fields: /particles/trajectory/<field>/value [T][N]
        if p.startswith(tr + "/") and len(parts) == 5 and parts[4] == "value" and parts[3] not in core:
            assert v["dims"] == (T, N) and v["type"] == F64, p
        # extra per-contact fields: [M] doubles
        if p.startswith(c + "/") and "@" not in p and p.split("/")[-1] not in (
                "offset", "step", "time", "i", "j", "shift", "normal_force", "tangential_force", "sliding"):
            assert v["dims"] == (M,) and v["type"] == F64, p
        # observables: step/time/value with a common leading length
        if p.startswith("/observables/") and p.endswith("/value"):
            base = p[: -len("/value")]
            K = d[base + "/step"]["dims"][0]
            assert v["dims"][0] == K and d[base + "/time"]["dims"] == (K,), p
    return d


def test_h5dump_layout_synthetic(synth):
    for src, _ in synth.values():
        check_layout(src)


@pytest.mark.parametrize("tool", ["pack", "pack2d", "shuffle", "compact", "compact2d", "deform", "deform2d", "conduct",
                                  "conduct2d"])
def test_h5dump_layout_tool_output(tool_files, tool):
    d = check_layout(tool_files[tool])
    if tool.startswith("conduct"):
        assert "/connectivity/contacts/current" in d
        assert "/particles/trajectory/potential/value" in d


def test_h5dump_layout_rdf(tool_files, tmp_path):
    out = tmp_path / "rdf.h5"
    run_tool("rdf", tool_files["pack"], tool_files["shuffle"], "--rmax", "2", "--bins", "20", "--out", out)
    d = check_layout(out)
    for col in ("r", "g", "g_stderr"):
        assert d[f"/tables/rdf/{col}"]["dims"] == (20,)
