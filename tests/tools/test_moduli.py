"""End-to-end tests of `compact --moduli` and `deform --moduli`: the elastic moduli of the load-bearing
network as observables (docs/file-format.md, "Elastic moduli"), their symmetries and isotropic parts,
the tools' own linear response they predict, one row per deform snapshot, exact resume, and the
errors of combinations a resume cannot honour. Small packings (64 spheres, 40 disks): ~20 s."""
import csv
import io
import os
import warnings

import h5py
import numpy as np
import pytest

from conftest import BIN, run

MODULI = ["stiffness_tensor", "affine_stiffness_tensor", "bulk_modulus", "shear_modulus", "affine_bulk_modulus",
          "affine_shear_modulus", "moduli_pressure", "moduli_min_eigenvalue", "moduli_asymmetry",
          "moduli_force_residual", "moduli_excluded_force", "moduli_solve_residual", "moduli_particles",
          "moduli_contacts"]
T1 = ["--threads", "1", "--log-level", "warn"]


@pytest.fixture(scope="module")
def packs(tmp_path_factory):
    """Jammed packings at the default pressures (3D 4e-5, 2D 6e-5), with and without --moduli."""
    d = tmp_path_factory.mktemp("moduli")
    run("pack", "--dim", "3", "--n", "64", "--phi", "0.3", "--seed", "1", "--out", d / "loose3.h5")
    run("pack", "--dim", "2", "--n", "40", "--phi", "0.5", "--seed", "3", "--out", d / "loose2.h5")
    run("compact", d / "loose3.h5", *T1, "--out", d / "plain3.h5")
    run("compact", d / "loose3.h5", "--moduli", *T1, "--out", d / "mod3.h5")
    run("compact", d / "loose3.h5", "--mu", "0.3", "--moduli", *T1, "--out", d / "mod3_mu.h5")
    run("compact", d / "loose2.h5", "--moduli", *T1, "--out", d / "mod2.h5")
    return d


def series(path, names=None):
    with h5py.File(path) as f:
        return {n: {k: f[f"observables/{n}/{k}"][()] for k in ("step", "time", "value")}
                for n in (names or f["observables"])}


def voigt(c):
    """The symmetric Voigt matrix of C_ijkl (3D order 00, 11, 22, 01, 02, 12; 2D 00, 11, 01)."""
    d = c.shape[0]
    pairs = [(a, a) for a in range(d)] + [(a, b) for a in range(d) for b in range(a + 1, d)]
    return np.array([[c[a, b, k, l] for (k, l) in pairs] for (a, b) in pairs]), pairs


def isotropic_parts(c):
    d = c.shape[0]
    iijj = sum(c[i, i, j, j] for i in range(d) for j in range(d))
    ijij = sum(c[i, j, i, j] for i in range(d) for j in range(d))
    return iijj / d ** 2, (ijij - iijj / d) / ((d - 1) * (d + 2))


def test_compact_writes_the_moduli_of_its_final_state(packs):
    for name, d in (("mod3.h5", 3), ("mod2.h5", 2), ("mod3_mu.h5", 3)):
        obs = series(packs / name, MODULI)
        with h5py.File(packs / name) as f:
            frame_step = f["particles/trajectory/position/step"][()]
            frame_time = f["particles/trajectory/position/time"][()]
            par = f["parameters"].attrs
            assert par["moduli_unit"] == "k_n/R" and par["status"] == "done"
            n = f["particles/trajectory/radius"].shape[0]
            assert '"moduli":true' in par["compact_options"].replace(" ", "")
        for m in MODULI:  # one row, the step and time of the file's one frame
            assert np.array_equal(obs[m]["step"], frame_step) and np.array_equal(obs[m]["time"], frame_time), m
            assert np.all(np.isfinite(obs[m]["value"])), m
        assert obs["stiffness_tensor"]["value"].shape == (1, d, d, d, d)
        assert obs["affine_stiffness_tensor"]["value"].shape == (1, d, d, d, d)
        for m in MODULI[2:]:
            assert obs[m]["value"].shape == (1,), m
        assert 0 < obs["moduli_particles"]["value"][0] <= n
        assert obs["moduli_pressure"]["value"][0] == pytest.approx(4e-5 if d == 3 else 6e-5, rel=1e-3)
        assert obs["moduli_force_residual"]["value"][0] < 1e-4  # the compaction's balance
        assert obs["moduli_solve_residual"]["value"][0] < 1e-10


def test_the_moduli_leave_the_compacted_state_alone(packs):
    """--moduli only adds its series and the unit: every other dataset is the same bits."""
    with h5py.File(packs / "plain3.h5") as a, h5py.File(packs / "mod3.h5") as b:
        def datasets(f):
            out = {}
            f.visititems(lambda k, v: out.__setitem__(k, v[()]) if isinstance(v, h5py.Dataset) else None)
            return out

        da, db = datasets(a), datasets(b)
        extra = {k for k in db if k not in da}
        assert extra == {f"observables/{m}/{x}" for m in MODULI for x in ("step", "time", "value")}
        for k, v in da.items():
            assert np.array_equal(v, db[k]), k
        assert "moduli_unit" not in a["parameters"].attrs and "observables/bulk_modulus" not in a


def test_the_tensor_has_its_symmetries_and_its_isotropic_parts_are_b_and_g(packs):
    for name in ("mod3.h5", "mod2.h5", "mod3_mu.h5"):
        obs = series(packs / name, MODULI)
        for kind in ("", "affine_"):
            c = obs[kind + "stiffness_tensor"]["value"][0]
            scale = np.abs(c).max()
            assert scale > 0
            np.testing.assert_array_equal(c, np.swapaxes(c, 0, 1))  # minor: C_ijkl = C_jikl
            np.testing.assert_array_equal(c, np.swapaxes(c, 2, 3))  # minor: C_ijkl = C_ijlk
            np.testing.assert_array_equal(c, np.transpose(c, (2, 3, 0, 1)))  # major: C_ijkl = C_klij
            b, g = isotropic_parts(c)
            assert obs[kind + "bulk_modulus"]["value"][0] == pytest.approx(b, rel=1e-12, abs=1e-15 * scale)
            assert obs[kind + "shear_modulus"]["value"][0] == pytest.approx(g, rel=1e-12, abs=1e-15 * scale)
        # relaxation only lowers the moduli of a stable packing
        b, g = obs["bulk_modulus"]["value"][0], obs["shear_modulus"]["value"][0]
        assert 0 < b <= obs["affine_bulk_modulus"]["value"][0], name
        assert g <= obs["affine_shear_modulus"]["value"][0], name
        m, _ = voigt(obs["stiffness_tensor"]["value"][0])
        assert np.linalg.eigvalsh(m)[0] == pytest.approx(obs["moduli_min_eigenvalue"]["value"][0], rel=1e-9)
    # frictionless near jamming: G << B (tens of spheres: G/B of a few 1e-2); sticking contacts: G ~ B
    frictionless, frictional = series(packs / "mod3.h5"), series(packs / "mod3_mu.h5")
    assert frictionless["shear_modulus"]["value"][0] < 0.2 * frictionless["bulk_modulus"]["value"][0]
    assert frictional["shear_modulus"]["value"][0] > 0.2 * frictional["bulk_modulus"]["value"][0]


@pytest.mark.parametrize("mode", ["triaxial", "simple-shear"])
def test_the_tensor_predicts_the_tools_own_response(packs, tmp, mode):
    """The moduli of deform's row 0 (--moduli) predict its first increment of 1e-8, by the modes'
    definition d(sigma V : S_r) = -V sum_c M_rc de_c (docs/moduli.md), at the Newton balance to 1e-9:
    triaxial (axial compression, lateral stresses held) and simple shear (p held by a volumetric
    strain) test the normal and the xz columns. Measured 2e-6 and 8e-6 of the largest component."""
    out = tmp / "resp.h5"
    run("deform", packs / "mod3.h5", "--mode", mode, "--mu", "0", "--strain", "1e-8", "--increment", "1e-8",
        "--tolerance", "1e-9", "--stress-tolerance", "1e-9", "--equilibrate", "newton", "--moduli",
        "--snapshot-every", "1", *T1, "--out", out)
    obs = series(out)
    with h5py.File(out) as f:
        vol = [abs(np.linalg.det(h)) for h in f["particles/trajectory/box/edges/value"][()]]
    assert list(obs["bulk_modulus"]["step"]) == [0, 1] and np.all(obs["converged"]["value"] == 1)
    m, pairs = voigt(obs["stiffness_tensor"]["value"][0])
    de_full = obs["strain"]["value"][1] - obs["strain"]["value"][0]
    de = np.array([de_full[a, b] for a, b in pairs])
    s = obs["stress"]["value"]
    sigma_v = [np.array([0.5 * (s[t][a, b] + s[t][b, a]) * vol[t] for a, b in pairs]) for t in (0, 1)]
    measured = -(sigma_v[1] - sigma_v[0]) / vol[0]
    predicted = m @ de
    assert np.abs(predicted).max() > 1e-12
    assert np.abs(measured - predicted).max() < 1e-4 * np.abs(predicted).max(), (measured, predicted)


def test_the_cli_gives_the_library_numbers(packs):
    """bench_moduli calls elastic_moduli on the same state with the compaction's options (P = 4e-5, one
    thread) and prints six digits."""
    if not (BIN / "bench_moduli").exists():
        pytest.skip(f"{BIN}/bench_moduli not built (make bench's programs)")
    p = run("bench_moduli", packs / "mod3.h5")
    header = run("bench_moduli", "--header").stdout
    row = next(csv.DictReader(io.StringIO(header + p.stdout)))
    obs = series(packs / "mod3.h5", MODULI)
    for col, name in (("B", "bulk_modulus"), ("G", "shear_modulus"), ("B_affine", "affine_bulk_modulus"),
                      ("G_affine", "affine_shear_modulus"), ("p", "moduli_pressure")):
        assert float(row[col]) == pytest.approx(obs[name]["value"][0], rel=6e-6), col  # six digits
    assert int(row["particles_used"]) == obs["moduli_particles"]["value"][0]


DEFORM = ["--mode", "triaxial", "--increment", "1e-3", "--snapshot-every", "2", *T1]


def check_snapshot_series(path):
    """One row of every moduli series per trajectory frame, at the frames' steps; the per-increment
    series share their own rows. Returns the frame steps."""
    with h5py.File(path) as f:
        frames = f["particles/trajectory/position/step"][()]
        rows = {n: f[f"observables/{n}/step"][()] for n in f["observables"]}
        assert f["parameters"].attrs["moduli_unit"] == "k_n/R" and int(f["parameters"].attrs["moduli"]) == 1
    for n in MODULI:
        assert np.array_equal(rows.pop(n), frames), n
    steps = rows.pop("pressure")
    assert all(np.array_equal(v, steps) for v in rows.values())
    assert set(frames) <= set(steps)
    return frames


def test_deform_writes_the_moduli_of_every_snapshot(packs, tmp):
    run("deform", packs / "mod3_mu.h5", *DEFORM, "--mu", "0.3", "--strain", "0.005", "--moduli", "--out", tmp / "m.h5")
    run("deform", packs / "mod3_mu.h5", *DEFORM, "--mu", "0.3", "--strain", "0.005", "--out", tmp / "p.h5")
    assert list(check_snapshot_series(tmp / "m.h5")) == [0, 2, 4, 5]  # initial, periodic, final
    a, b = series(tmp / "m.h5"), series(tmp / "p.h5")
    assert set(a) - set(b) == set(MODULI)
    for n in b:  # the run itself is the same bits with and without --moduli
        for k in ("step", "time", "value"):
            assert np.array_equal(a[n][k], b[n][k]), (n, k)
    assert a["stiffness_tensor"]["value"].shape == (4, 3, 3, 3, 3)
    with h5py.File(tmp / "p.h5") as f:
        assert int(f["parameters"].attrs["moduli"]) == 0 and "moduli_unit" not in f["parameters"].attrs
    # the stiffness at row 0 is that of the compacted packing, up to deform's consolidation to P I: at
    # the compaction's friction it keeps every contact (measured: affine 7e-5, relaxed 1-3 %)
    c = series(packs / "mod3_mu.h5", MODULI)
    for name, rel in (("affine_bulk_modulus", 1e-3), ("affine_shear_modulus", 1e-3), ("bulk_modulus", 0.05),
                      ("shear_modulus", 0.1)):
        assert a[name]["value"][0] == pytest.approx(c[name]["value"][0], rel=rel), name
    # frictionless, the consolidation rearranges more (one contact gained on 64 spheres: B +7 %, G +40 %,
    # the affine moduli +0.5 %)
    run("deform", packs / "mod3.h5", *DEFORM, "--mu", "0", "--strain", "0.002", "--moduli", "--out", tmp / "f.h5")
    f, c = series(tmp / "f.h5", MODULI), series(packs / "mod3.h5", MODULI)
    for name, rel in (("affine_bulk_modulus", 0.02), ("affine_shear_modulus", 0.02), ("bulk_modulus", 0.2)):
        assert f[name]["value"][0] == pytest.approx(c[name]["value"][0], rel=rel), name


def mark_interrupted(path):
    """What a run killed after a snapshot leaves (as tests/golden/golden.py)."""
    with h5py.File(path, "r+") as f:
        f.attrs["complete"] = np.int32(0)
        f["parameters"].attrs["status"] = "running"


def test_a_resumed_moduli_run_is_the_uninterrupted_one(packs, tmp):
    args = [packs / "mod2.h5", *DEFORM, "--mu", "0.3", "--moduli"]
    run("deform", *args, "--strain", "0.008", "--out", tmp / "ref.h5")
    run("deform", *args, "--strain", "0.004", "--out", tmp / "cut.h5")
    mark_interrupted(tmp / "cut.h5")
    run("deform", *args, "--strain", "0.008", "--resume", "--out", tmp / "cut.h5")
    check_snapshot_series(tmp / "cut.h5")
    a, b = series(tmp / "ref.h5"), series(tmp / "cut.h5")
    assert a.keys() == b.keys()
    for n in a:
        for k in ("step", "time", "value"):
            assert np.array_equal(a[n][k], b[n][k]), (n, k)


def test_combinations_a_resume_cannot_honour_fail_with_one_line(packs, tmp):
    base = [packs / "mod2.h5", *DEFORM, "--mu", "0.3", "--strain", "0.004"]
    for first, second in ((["--moduli"], []), ([], ["--moduli"])):
        out = tmp / f"r{len(first)}.h5"
        run("deform", *base, *first, "--out", out)
        mark_interrupted(out)
        before = out.read_bytes()
        r = run("deform", *base, *second, "--resume", "--out", out, check=False)
        assert r.returncode == 2 and "--moduli" in r.stderr and r.stderr.strip().count("\n") == 0, r.stderr
        assert out.read_bytes() == before
    # compact: a file written without --moduli is not the run --moduli asks for, and the reverse
    for made, asked in (("plain3.h5", ["--moduli"]), ("mod3.h5", [])):
        r = run("compact", packs / "loose3.h5", *asked, *T1, "--resume", "--out", packs / made, check=False)
        assert r.returncode == 2 and "options differ" in r.stderr and r.stderr.strip().count("\n") == 0, r.stderr


def test_mdanalysis_reads_a_moduli_run_frame_by_frame(packs, tmp):
    """MDAnalysis' H5MD reader reads every observable at the frame's index: the moduli series, one row
    per frame, line up with the trajectory."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import MDAnalysis as mda
    out = tmp / "m.h5"
    run("deform", packs / "mod3_mu.h5", *DEFORM, "--mu", "0.3", "--strain", "0.004", "--moduli", "--out", out)
    b = series(out, ["bulk_modulus"])["bulk_modulus"]["value"]
    u = mda.Universe.empty(64, trajectory=False)
    u.load_new(os.fspath(out), format="H5MD", convert_units=False)
    assert len(u.trajectory) == len(b) == 3
    for k, ts in enumerate(u.trajectory):
        assert ts.data["bulk_modulus"] == b[k]
        assert ts.data["stiffness_tensor"].shape == (3, 3, 3, 3)
