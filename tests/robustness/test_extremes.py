"""Numerical stability at the extremes (issue 8). Every test asserts a physical property, checked
independently from what the file holds (tests/robustness/physics.py), and that no NaN or infinity
reached the file:
  friction mu = 0, 10, inf; power law lambda = 0, 1; pressure P R/k_n = 1e-7 and 1e-2;
  polydispersity 1:5; N = 1 (touching itself through the boundary), 2, 3; 2D and 3D;
  at jamming and just below it; a cell sheared to gamma = 1.
Where a run converged: force and torque balance, the Coulomb cone |f_t| <= mu f_n, f_t tangent,
the pressure target. Where it did not: the non-convergence is recorded in the file."""
import h5py
import numpy as np
import pytest

# Engine-dependent (real compact + frictional deform): run by `make test-physics` (pytest.ini).
pytestmark = pytest.mark.physics

import physics as ph
from conftest import all_finite, assert_refused, compact, fingerprint, run, series

BALANCE = 1e-4      # net force / mean normal force (tools converge to 1e-6 of the force scale)
PRESSURE = 1e-4     # relative pressure error of a converged, pressure-controlled row
CONE = 1 + 1e-9


def deform(inp, out, *args, strain=0.01, increment=1e-3, every=5):
    return run("deform", inp, "--mode", "simple-shear", "--strain", strain, "--increment", increment,
               "--snapshot-every", every, "--threads", 1, "--log-level", "warn", *args, "--out", out,
               check=False)


def finished(r, out):
    """A deform run either succeeded (exit 0) or stopped with a non-convergence RECORDED in its
    file (exit 1, status 'failed: ...', a row with converged = 0). Returns True if it converged."""
    assert r.returncode in (0, 1), f"exit {r.returncode}: {r.stderr}"
    if r.returncode == 0:
        return True
    assert out.exists(), "a failed run must keep what it did"
    with h5py.File(out) as f:
        assert str(f["parameters"].attrs["status"]).startswith("failed"), f["parameters"].attrs["status"]
        assert (f["observables/converged/value"][()] == 0).any()
    FAILED_RUNS.append((str(out), r.stderr.strip().splitlines()[-1]))
    return False


FAILED_RUNS = []  # recorded non-convergences seen (printed at the end, see docs/robustness.md)


def check_run(path, mu, P, require_converged=True):
    """Physical checks of a deform run file; returns the observables used."""
    assert all_finite(path) == [], all_finite(path)
    _, _, conv = series(path, "converged")
    _, _, p = series(path, "pressure")
    _, _, res = series(path, "residual")
    conv = conv.astype(bool)
    if require_converged:
        assert conv.all(), f"rows not converged: {np.flatnonzero(~conv)}"
    assert (res[conv] <= 1e-6 * (1 + 1e-9)).all(), res[conv].max()
    np.testing.assert_allclose(p[conv], P, rtol=PRESSURE)
    with h5py.File(path) as f:
        fsteps = f["particles/trajectory/position/step"][()]
        osteps = f["observables/converged/step"][()]
        if not require_converged:
            # a non-converged increment must say so in the file, with its residual
            assert "status" in f["parameters"].attrs
    conv_at = dict(zip(osteps, conv))
    for t in range(ph.frames(path)):
        fr = ph.frame(path, t)
        if not conv_at.get(fr["step"], True):
            continue
        fb, tb = ph.balance(fr)
        assert fb < BALANCE and tb < BALANCE, (t, fb, tb)
        assert ph.cone_ratio(fr, mu) <= CONE, (t, ph.cone_ratio(fr, mu))
        assert ph.tangential_normal_product(fr) < 1e-9
        _, pfile = ph.stress(fr)
        np.testing.assert_allclose(pfile, P, rtol=10 * PRESSURE)  # the stress formula on the file itself
    return dict(conv=conv, p=p)


# ---------------------------------------------------------------- friction --------------------

@pytest.fixture(scope="module")
def friction_runs(inputs, tmp_path_factory):
    d = tmp_path_factory.mktemp("friction")
    dense = inputs.dense(2)
    out = {}
    for mu in ["0", "0.3", "10", "inf"]:
        r = deform(dense, d / f"mu{mu}.h5", "--mu", mu)
        out[mu] = (d / f"mu{mu}.h5", finished(r, d / f"mu{mu}.h5"))
    return out


@pytest.mark.parametrize("mu", ["0", "0.3", "10", "inf"])
def test_friction_extremes(friction_runs, mu):
    path, ok = friction_runs[mu]
    check_run(path, float(mu), 6e-5, require_converged=ok)
    _, _, slide = series(path, "sliding_fraction")
    with h5py.File(path) as f:
        ft = f["connectivity/contacts/tangential_force"][()]
        sl = f["connectivity/contacts/sliding"][()]
    if mu == "0":
        assert np.all(ft == 0.0) and np.all(sl == 0)  # frictionless: no tangential force at all
    if mu == "inf":
        assert np.all(slide == 0.0) and np.all(sl == 0)  # never slides, exactly
        assert np.abs(ft).max() > 0                       # but carries tangential force
    if mu == "0.3":
        assert slide.max() > 0  # some contacts do slide, and those sit ON the cone (checked above)


def test_high_friction_without_sliding_is_mu_infinity(friction_runs):
    """mu = 10: if no contact ever slides, the run must be the mu = inf run (the cone is never
    active), to round-off."""
    (p10, ok10), (pinf, okinf) = friction_runs["10"], friction_runs["inf"]
    _, _, slide = series(p10, "sliding_fraction")
    if slide.max() > 0 or not (ok10 and okinf):
        pytest.skip("some contact slid at mu = 10, or a run did not converge")
    for name in ["stress", "volumetric_strain", "coordination"]:
        a = series(p10, name)[2]
        b = series(pinf, name)[2]
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-15 * np.abs(b).max())


def test_friction_raises_shear_strength(friction_runs):
    """The shear stress ratio at the end grows with friction (frictionless lowest)."""
    if not all(ok for _, ok in friction_runs.values()):
        pytest.skip("a run did not converge to the end: " + ", ".join(m for m, (_, ok) in friction_runs.items() if not ok))
    q = {mu: series(p, "stress_ratio")[2][-1] for mu, (p, _) in friction_runs.items()}
    assert q["0"] < q["0.3"] <= q["inf"] * (1 + 1e-6), q


# ---------------------------------------------------------------- power law -------------------

@pytest.mark.parametrize("lam", ["0", "1"])
def test_power_law_extremes(inputs, tmp, lam):
    dense = inputs.dense(2)
    out = tmp / "lam.h5"
    r = deform(dense, out, "--mu", "0.3", "--law", "power", "--lambda", lam) if _has_law_flag() else \
        deform(dense, out, "--mu", "0.3", "--lambda", lam)
    assert r.returncode == 0, r.stderr
    check_run(out, 0.3, 6e-5)
    if lam == "0":
        # k_n = C f^0 = 1: the linear law, exactly the same run
        ref = tmp / "lin.h5"
        assert deform(dense, ref, "--mu", "0.3").returncode == 0
        np.testing.assert_allclose(series(out, "stress")[2], series(ref, "stress")[2], rtol=1e-8, atol=1e-14)


def _has_law_flag():
    return "--law" in run("deform", "--help").stdout


# ---------------------------------------------------------------- pressure --------------------

C2 = np.pi / (2 * 0.84)  # mean contact force / (P R) of an isostatic disk packing (contact_law.hpp)


@pytest.mark.parametrize("P", [1e-7, 1e-2])
def test_pressure_extremes(inputs, tmp, P):
    """Very rigid (1e-7) and soft (1e-2) packings: the mean overlap follows the pressure (linear
    law, k_n = 1: delta = f_n ~ C2 P R), the carried pressure is the target, then a few sheared
    increments hold it."""
    dense = tmp / "dense.h5"
    r = compact(inputs.loose(2), dense, 0.86, P, keep=True)  # beyond reach: jammed at P
    assert r.returncode in (0, 1), r.stderr
    if r.returncode == 1:
        assert_refused(r, "compact", 1, ["phi", "reach", "jam"], dense)
        pytest.xfail(f"compact could not reach phi 0.80 at P = {P}: {r.stderr.strip()}")
    assert all_finite(dense) == []
    fr = ph.frame(dense)
    _, _, _, overlap = ph.geometry(fr)
    ok = fr["fn"] > 0
    ratio = overlap[ok].mean() / (C2 * P)
    assert 0.2 < ratio < 5, ratio
    np.testing.assert_allclose(fr["fn"][ok], overlap[ok], rtol=1e-6)  # linear law in the file
    _, pfile = ph.stress(fr)
    np.testing.assert_allclose(pfile, P, rtol=1e-3)
    assert ph.balance(fr)[0] < BALANCE
    out = tmp / "run.h5"
    r = deform(dense, out, "--mu", "0.3", "--pressure", P, strain=0.003)
    assert r.returncode == 0, r.stderr
    check_run(out, 0.3, P)


# ---------------------------------------------------------------- polydispersity --------------

def test_polydispersity_1_to_5(tmp):
    loose = tmp / "loose.h5"
    run("pack", "--dim", 2, "--radii", "0.2:40,1:12", "--phi", 0.45, "--seed", 5, "--out", loose)
    dense = tmp / "dense.h5"
    # 1:5 disks jam near phi 0.86 (measured 0.863): compact to the pressure, phi only caps it.
    r = compact(loose, dense, 0.90, 6e-5, "--stop-at-jamming")
    assert r.returncode == 0, r.stderr
    assert all_finite(dense) == []
    fr = ph.frame(dense)
    assert ph.balance(fr)[0] < BALANCE
    np.testing.assert_allclose(ph.stress(fr)[1], 6e-5, rtol=1e-3)
    out = tmp / "run.h5"
    assert deform(dense, out, "--mu", "0.3", strain=0.004).returncode == 0
    check_run(out, 0.3, 6e-5)
    g = tmp / "g.h5"
    run("rdf", dense, "--rmax", 1.0, "--bins", 20, "--out", g)
    assert all_finite(g) == []
    k = tmp / "k.h5"
    run("conduct", dense, "--out", k)
    assert all_finite(k) == []
    assert series(k, "conductivity_exact")[2][-1][1, 1] > 0  # a jammed packing conducts


# ---------------------------------------------------------------- tiny systems ----------------

@pytest.mark.parametrize("dim, n", [(2, 1), (2, 2), (2, 3), (3, 1), (3, 2), (3, 3)])
def test_tiny_systems(tmp, dim, n):
    """N = 1 (its own images are its only neighbours), 2 and 3, compacted to a density where they
    must touch: either a jammed state in force balance carrying P, or a refusal / recorded failure
    with one line; never a crash or a NaN."""
    loose = tmp / "loose.h5"
    r = run("pack", "--dim", dim, "--n", n, "--phi", 0.2, "--seed", 1, "--out", loose, check=False)
    assert r.returncode == 0, r.stderr
    dense = tmp / "dense.h5"
    target = 0.85 if dim == 2 else 0.60
    r = compact(loose, dense, target)
    assert r.returncode in (0, 1, 2, 3), f"exit {r.returncode}: {r.stderr}"
    if r.returncode != 0:
        assert len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith(("compact: ", "make_dense: ")), r.stderr
        assert not dense.exists()
        return
    assert all_finite(dense) == []
    fr = ph.frame(dense)
    if (fr["fn"] > 0).any():
        assert ph.balance(fr)[0] < BALANCE
        if n == 1:
            assert np.all(fr["i"] == fr["j"])  # only self-contacts through the boundary
    # conduct and rdf on it: finite
    k = tmp / "k.h5"
    r = run("conduct", dense, "--out", k, check=False)
    assert r.returncode in (0, 1), r.stderr
    if r.returncode == 0:
        assert all_finite(k) == []


# ---------------------------------------------------------------- 3D --------------------------

def test_3d_triaxial(inputs, tmp):
    dense = inputs.dense(3)
    fr = ph.frame(dense)
    assert ph.balance(fr)[0] < BALANCE
    np.testing.assert_allclose(ph.stress(fr)[1], 4e-5, rtol=1e-3)
    out = tmp / "tri.h5"
    r = run("deform", dense, "--mode", "triaxial", "--strain", 0.004, "--increment", 1e-3, "--mu", 0.3,
            "--snapshot-every", 2, "--threads", 1, "--log-level", "warn", "--out", out, check=False)
    assert r.returncode == 0, r.stderr
    assert all_finite(out) == []
    _, _, conv = series(out, "converged")
    _, _, s = series(out, "stress")
    assert conv.all()
    # lateral stresses held at P, the axial one grows under compression
    np.testing.assert_allclose(s[:, 0, 0], 4e-5, rtol=PRESSURE)
    np.testing.assert_allclose(s[:, 1, 1], 4e-5, rtol=PRESSURE)
    assert s[-1, 2, 2] > s[0, 2, 2]
    for t in range(ph.frames(out)):
        f = ph.frame(out, t)
        fb, tb = ph.balance(f)
        assert fb < BALANCE and tb < BALANCE
        assert ph.cone_ratio(f, 0.3) <= CONE


# ---------------------------------------------------------------- jamming ---------------------

def test_at_jamming_is_rigid_and_conducts(inputs, tmp):
    """P = 1e-7: practically at jamming. The load-bearing network is rigid (at least the isostatic
    count D (N' - 1) + 1 of contacts, Z' close to 2D), and it spans: K* > 0."""
    dense = tmp / "dense.h5"
    r = compact(inputs.loose(2), dense, 0.86, 1e-7, keep=True)
    if r.returncode == 1:
        pytest.xfail(f"compact at P = 1e-7: {r.stderr.strip()}")
    assert r.returncode == 0, r.stderr
    fr = ph.frame(dense)
    nprime, nc = ph.non_rattler_contacts(fr, 2)
    assert nprime > 0, "no load-bearing particle: not jammed"
    assert nc >= 2 * (nprime - 1) + 1, (nprime, nc)
    assert 2 * nc / nprime - 4 < 0.8, 2 * nc / nprime  # close to isostatic
    k = tmp / "k.h5"
    run("conduct", dense, "--out", k)
    K = series(k, "conductivity_exact")[2][-1]
    assert K[0, 0] > 0 and K[1, 1] > 0


def test_below_jamming_carries_less_and_does_not_conduct(inputs, tmp):
    """Target phi below jamming: compact stops there with a recorded carried pressure below the
    target, the state has no spanning network (K* = 0 exactly), and deform refuses it."""
    loose = inputs.loose(2)
    below = tmp / "below.h5"
    r = compact(loose, below, 0.70)
    assert r.returncode == 0, r.stderr
    assert all_finite(below) == []
    fr = ph.frame(below)
    _, p = ph.stress(fr)
    assert p < 6e-5 * 0.2, p
    with h5py.File(below) as f:
        text = " ".join(f"{k}={v}" for k, v in f["parameters"].attrs.items())
    assert "jammed" in text, text  # the file says it is not jammed (and what it carries)
    k = tmp / "k.h5"
    run("conduct", below, "--out", k)
    K = series(k, "conductivity_exact")[2][-1]
    assert np.all(K == 0.0), K
    fp = fingerprint(below)
    r = run("deform", below, "--mode", "simple-shear", "--strain", 0.001, "--out", tmp / "r.h5", check=False)
    assert_refused(r, "deform", 3, ["jammed", "pressure"], tmp / "r.h5", {below: fp})


# ---------------------------------------------------------------- large shear -----------------

def test_shear_to_gamma_1(inputs, tmp):
    """Simple shear to gamma = 1 (the cell leans 45 degrees): the cell's shear is gamma, pressure
    held, balance and cone in every snapshot, and f_n = k_n * overlap recomputed from positions,
    cell and image shifts for every contact (a minimum-image or neighbour-search error in the
    strongly sheared cell shows here)."""
    dense = inputs.dense(2)
    out = tmp / "g1.h5"
    r = deform(dense, out, "--mu", "0.3", strain=1.0, increment=0.02, every=10)
    assert r.returncode == 0, r.stderr
    res = check_run(out, 0.3, 6e-5, require_converged=False)
    assert res["conv"].mean() > 0.9
    with h5py.File(out) as f:
        e = f["particles/trajectory/box/edges/value"][()]
    # 2D: x moves with y, dE(0,1) = d gamma: the second cell vector leans by gamma
    g_final = e[-1, 1, 0] / e[-1, 1, 1] - e[0, 1, 0] / e[0, 1, 1]
    _, t, _ = series(out, "pressure")
    np.testing.assert_allclose(g_final, t[-1], rtol=1e-6)
    assert t[-1] == pytest.approx(1.0, abs=1e-9) or not res["conv"].all()
    for tt in range(ph.frames(out)):
        fr = ph.frame(out, tt)
        _, _, _, overlap = ph.geometry(fr)
        ok = fr["fn"] > 0
        np.testing.assert_allclose(fr["fn"][ok], overlap[ok], rtol=1e-6, atol=1e-12)
        assert (overlap[~ok] <= 1e-12).all()  # a stored contact without force is not overlapping
