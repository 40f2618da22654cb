"""Numerical stability at the extremes. Every test asserts a physical property, checked
independently from what the file holds (tests/robustness/physics.py), and that no NaN or infinity
reached the file:
  friction mu = 0, 10, inf; power law lambda = 0, 1; pressure P R/k_n = 1e-7 and 1e-2;
  polydispersity 1:5; N = 1 (touching itself through the boundary), 2, 3; 2D and 3D;
  at jamming and just below it; a cell sheared to gamma = 1.
Where a run converged: force and torque balance, the Coulomb cone |f_t| <= mu f_n, f_t tangent,
the pressure target. Where it did not: the non-convergence is recorded in the file.

Sizes are chosen for make test (the whole file ~1-2 min on 2 cores): 2D bidisperse 16-disk
packings (radii 0.5 and 0.7, 8 each: monodisperse disks crystallise, see docs/robustness.md),
3D 24 spheres; friction and lambda runs 10 increments of 1e-4 (the default increment), the others
a few increments of 1e-3, except the rigid limit P = 1e-7, where the increment must be of the
order of the overlap (increment 1e-7: an increment of 1e-6 = 10 P already stalls, recorded), and
gamma = 1 (20 increments of 0.05). Measured results: docs/robustness.md."""
import h5py
import numpy as np
import pytest

import physics as ph
from conftest import all_finite, assert_refused, compact, fingerprint, run, series

BALANCE = 1e-4      # net force / mean normal force (tools converge to 1e-6 of the force scale)
PRESSURE = 1e-4     # relative pressure error of a converged, pressure-controlled row
CONE = 1 + 1e-9
P2 = 6e-5           # default confining pressure in 2D (deform, compact)
P3 = 4e-5           # ... in 3D


def deform(inp, out, *args, strain=0.005, increment=1e-3, every=1, mode="simple-shear"):
    # at the converged limit's tolerance (the balance checks here are at it); args may override it
    return run("deform", inp, "--mode", mode, "--strain", strain, "--increment", increment, "--tolerance", "1e-6",
               "--snapshot-every", every, "--threads", 1, "--log-level", "warn", *args, "--out", out,
               check=False)


def finished(r, out):
    """A deform run either succeeded (exit 0) or stopped with a non-convergence RECORDED in its
    file (exit 1, status 'failed: ...', a row with converged = 0). Returns True if every row
    converged."""
    assert r.returncode in (0, 1), f"exit {r.returncode}: {r.stderr}"
    assert out.exists(), "a run must keep what it did"
    with h5py.File(out) as f:
        status = str(f["parameters"].attrs["status"])
        conv = f["observables/converged/value"][()]
    if r.returncode == 1:
        assert status.startswith("failed"), status
        assert (conv == 0).any()
    else:
        assert status == "done", status
    return bool((conv == 1).all())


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
        osteps = f["observables/converged/step"][()]
    conv_at = dict(zip(osteps, conv))
    checked = 0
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
        checked += 1
    assert checked > 0, "no converged frame to check"
    return dict(conv=conv, p=p)


def check_jammed(path, P):
    """A compacted state: finite, in force balance, carrying P by the stress formula."""
    assert all_finite(path) == [], all_finite(path)
    fr = ph.frame(path)
    assert ph.balance(fr)[0] < BALANCE
    np.testing.assert_allclose(ph.stress(fr)[1], P, rtol=1e-3)
    return fr


# ---------------------------------------------------------------- inputs ----------------------

@pytest.fixture(scope="module")
def ext(tmp_path_factory):
    return tmp_path_factory.mktemp("extremes")


@pytest.fixture(scope="module")
def loose2(ext):
    out = ext / "loose2.h5"
    run("pack", "--dim", 2, "--radii", "0.5:8,0.7:8", "--phi", 0.5, "--seed", 3, "--out", out)
    return out


@pytest.fixture(scope="module")
def dense2(ext, loose2):
    """16 bidisperse disks jammed at P = 6e-5 (frictionless compaction to the pressure)."""
    out = ext / "dense2.h5"
    r = compact(loose2, out, 0.95, P2, "--stop-at-jamming")
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="module")
def dense3(ext):
    """24 spheres jammed at P = 4e-5."""
    loose, out = ext / "loose3.h5", ext / "dense3.h5"
    run("pack", "--dim", 3, "--n", 24, "--phi", 0.3, "--seed", 3, "--out", loose)
    r = compact(loose, out, 0.75, P3, "--stop-at-jamming")
    assert r.returncode == 0, r.stderr
    return out


# ---------------------------------------------------------------- friction --------------------

MUS = ["0", "0.3", "10", "inf"]
# The default increment (1e-4, of the order of the overlap / cell size): every increment converges
# by Newton. At 1e-3 (50x the overlap) the mu >= 10 runs need sub-steps, cuts and 1e4-1e5 FIRE
# relaxation steps per increment and lose half their contacts in the first increment.
# A frame at every increment (the rows are bit-identical to --snapshot-every 2, measured), so that
# every mu = 10 and mu = inf state can be checked from the file.
FRICTION_RUN = dict(strain=1e-3, increment=1e-4, every=1)


@pytest.fixture(scope="module")
def friction_runs(ext, dense2):
    out = {}
    for mu in MUS:
        path = ext / f"mu{mu}.h5"
        out[mu] = (path, finished(deform(dense2, path, "--mu", mu, **FRICTION_RUN), path))
    return out


@pytest.mark.parametrize("mu", MUS)
def test_friction_extremes(friction_runs, mu):
    path, ok = friction_runs[mu]
    check_run(path, float(mu), P2, require_converged=ok)
    _, _, slide = series(path, "sliding_fraction")
    with h5py.File(path) as f:
        ft = f["connectivity/contacts/tangential_force"][()]
        sl = f["connectivity/contacts/sliding"][()]
        fn = f["connectivity/contacts/normal_force"][()]
    if mu == "0":
        assert np.all(ft == 0.0) and np.all(sl == 0)  # frictionless: no tangential force at all
    if mu == "inf":
        assert np.all(slide == 0.0) and np.all(sl == 0)  # never slides, exactly
        assert np.abs(ft).max() > 0                       # but carries tangential force
    if mu == "0.3":
        # Friction is mobilised up to the cone: some contacts slide or stick exactly on it (checked
        # above: none beyond). Which of the two is path-dependent in 16 disks: with FIRE rounds that
        # restart from rest after 50 velocity resets, these runs end with contacts at
        # |f_t| / (mu f_n) = 1 - 1e-16, flagged sticking (in 3D the sliding fraction is unchanged).
        ratio = np.linalg.norm(ft.reshape(len(fn), -1), axis=1)[fn > 0] / (float(mu) * fn[fn > 0])
        assert slide.max() > 0 or ratio.max() > 1.0 - 1e-9, ratio.max()


def _same_run(a, b, rows):
    for name in ["stress", "volumetric_strain", "coordination"]:
        x, y = series(a, name)[2][rows], series(b, name)[2][rows]
        np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-15 * np.abs(y).max())


def test_high_friction_consolidation_is_mu_infinity(friction_runs):
    """mu = 10 and mu = inf from the same state: while no contact slides at mu = 10 the cone is
    never active and the problem is the same, so the consolidation to P I (row 0, with the run's
    friction) agrees to round-off (measured: bit-identical). The later rows are not
    compared: from increment 1 on the runs end in different equilibria (Z 3.625 vs 3.375 after
    increment 1), each a solution of both problems (next two tests, finding 11)."""
    (p10, ok10), (pinf, okinf) = friction_runs["10"], friction_runs["inf"]
    assert ok10 and okinf
    _, _, slide = series(p10, "sliding_fraction")
    assert slide[:1].max() == 0
    _same_run(p10, pinf, slice(0, 1))


EQUILIBRIUM = 2e-6  # net force and torque / mean normal force: the tools' tolerance (1e-6 of the force scale)


def _touching(fr):
    """Force-bearing contacts that overlap (not the smoothed first touch at a gap, see
    MechanicsOptions::touch_smoothing, whose forces are ~1e-7 of the mean)."""
    return (fr["fn"] > 0) & (ph.geometry(fr)[3] > 0)


def test_infinite_friction_never_slides_and_is_not_bounded_by_a_cone(friction_runs):
    """mu = inf is 'never slides', not 'a large cone': no contact of any frame is flagged sliding,
    the sliding fraction is exactly 0, and the tangential force of an overlapping contact exceeds
    f_n (measured: up to 3.6 f_n; 1.75e4 f_n on a contact at a gap), which no cone mu <= 1 would
    allow. Every frame is an equilibrium at the tools' tolerance and carries P (stress formula)."""
    path, ok = friction_runs["inf"]
    assert ok
    _, _, slide = series(path, "sliding_fraction")
    assert np.all(slide == 0.0)
    largest = 0.0
    for t in range(ph.frames(path)):
        fr = ph.frame(path, t)
        assert not fr["sliding"].any(), t
        fb, tb = ph.balance(fr)
        assert fb < EQUILIBRIUM and tb < EQUILIBRIUM, (t, fb, tb)
        np.testing.assert_allclose(ph.stress(fr)[1], P2, rtol=1e-6)
        touch = _touching(fr)
        largest = max(largest, (np.linalg.norm(fr["ft"][touch], axis=1) / fr["fn"][touch]).max())
    assert largest > 1.0, largest


def test_high_friction_states_are_infinite_friction_equilibria(friction_runs):
    """Finding 11 (was a strict xfail demanding the whole mu = 10 run equal the mu = inf run).
    A frictional quasi-static increment can have several equilibrium solutions (unilateral contact
    with friction is not unique), and the two runs do end increment 1 in different equilibria from
    the same row 0 (Z 3.625 vs 3.375), so path equality is not a physical requirement. What must
    hold: every converged mu = 10 state in which no overlapping contact slides is an equilibrium of
    the mu = inf problem as well. Checked from the file: force and torque balance at the tolerance,
    every overlapping contact sticking and inside the cone (there the mu = 10 contact law
    is the mu = inf law), the contacts that do sit on the cone (smoothed first touches at a gap)
    carrying forces below the tolerance, and p = P by the stress formula. Measured with Newton
    first: all 11 frames qualify; largest |f_t| / (10 f_n) on an overlapping contact 0.77; forces on
    the cone <= 4.8e-7 of the mean normal force; balance <= 4.8e-7. With relaxation first (deform's
    default with friction) a contact that slid on the way and then stuck ends just
    inside the cone (measured 0.99999977 of it): sticking, so the check is |f_t| < 10 f_n."""
    path, ok = friction_runs["10"]
    assert ok
    qualifying = 0
    for t in range(ph.frames(path)):
        fr = ph.frame(path, t)
        touch = _touching(fr)
        if fr["sliding"][touch].any():
            continue  # a real contact slides: a mu = 10 state only (none measured on this path)
        qualifying += 1
        mean_fn = fr["fn"][fr["fn"] > 0].mean()
        fb, tb = ph.balance(fr)
        assert fb < EQUILIBRIUM and tb < EQUILIBRIUM, (t, fb, tb)
        inside = np.linalg.norm(fr["ft"][touch], axis=1) / (10.0 * fr["fn"][touch])
        assert inside.max() < 1.0, (t, inside.max())
        on_cone = fr["sliding"].astype(bool)
        force = np.hypot(fr["fn"][on_cone], np.linalg.norm(fr["ft"][on_cone], axis=1))
        assert np.all(force < 1e-6 * mean_fn), (t, force.max() / mean_fn)
        np.testing.assert_allclose(ph.stress(fr)[1], P2, rtol=1e-6)
    assert qualifying >= 2, qualifying  # row 0 and at least one increment


def test_friction_raises_shear_strength(friction_runs):
    """The largest shear stress ratio of the run is lowest without friction (16 disks are too few
    for a strict order among the frictional runs; measured largest q/p 0.20, 0.51, 0.99, 1.55 for
    mu = 0, 0.3, 10, inf)."""
    q = {mu: series(p, "stress_ratio")[2].max() for mu, (p, _) in friction_runs.items()}
    assert all(q["0"] < q[mu] for mu in MUS[1:]), q


# ---------------------------------------------------------------- power law -------------------

def test_power_law_lambda_0_is_the_linear_law(ext, dense2, friction_runs):
    """k_n = C f^0 = 1: the same run as the linear law (mu = 0.3), to round-off."""
    out = ext / "lam0.h5"
    assert finished(deform(dense2, out, "--mu", "0.3", "--lambda", "0", **FRICTION_RUN), out)
    check_run(out, 0.3, P2)
    ref = friction_runs["0.3"][0]
    for name in ["stress", "volumetric_strain"]:
        np.testing.assert_allclose(series(out, name)[2], series(ref, name)[2], rtol=1e-8, atol=1e-14)


def test_power_law_lambda_1(ext, dense2):
    """k_n = C f: the exponential law F = f_floor exp(C (delta - delta_0)) above the floor. The file's
    forces follow it: ln F is affine in the overlap with ONE slope over all contacts (C = 1/f_ref)."""
    out = ext / "lam1.h5"
    assert finished(deform(dense2, out, "--mu", "0.3", "--lambda", "1", **FRICTION_RUN), out)
    check_run(out, 0.3, P2)
    fr = ph.frame(out)
    _, _, _, overlap = ph.geometry(fr)
    f_ref = np.pi / (2 * 0.84) * P2 * fr["radius"].mean()  # scale only: the slope is fitted
    ok = fr["fn"] > 0.05 * f_ref  # above the floor (1e-2 f_ref) and the touch zone
    assert ok.sum() >= 5
    A = np.vstack([overlap[ok], np.ones(ok.sum())]).T
    coef, *_ = np.linalg.lstsq(A, np.log(fr["fn"][ok]), rcond=None)
    np.testing.assert_allclose(A @ coef, np.log(fr["fn"][ok]), atol=1e-6)
    assert 0.2 < coef[0] * f_ref < 5, coef[0] * f_ref  # slope C ~ 1/f_ref


# ---------------------------------------------------------------- pressure --------------------

C2 = np.pi / (2 * 0.84)  # mean contact force / (P R) of an isostatic disk packing (contact_law.hpp)


@pytest.mark.parametrize("P", [1e-7, 1e-2])
def test_pressure_extremes(ext, loose2, P):
    """Very rigid (1e-7) and soft (1e-2) packings: the mean overlap follows the pressure (linear
    law, k_n = 1: delta = f_n ~ C2 P R), the carried pressure is the target, then a few sheared
    increments hold it. The increment scales with the overlap (min(P, 1e-3))."""
    dense = ext / f"dense-P{P:g}.h5"
    r = compact(loose2, dense, 0.95, P, "--stop-at-jamming")
    assert r.returncode == 0, r.stderr
    fr = check_jammed(dense, P)
    _, _, _, overlap = ph.geometry(fr)
    ok = fr["fn"] > 0
    ratio = overlap[ok].mean() / (C2 * P * fr["radius"].mean())
    assert 0.2 < ratio < 5, ratio
    np.testing.assert_allclose(fr["fn"][ok], overlap[ok], rtol=1e-6)  # linear law in the file
    out = ext / f"run-P{P:g}.h5"
    inc = min(P, 1e-3)
    assert finished(deform(dense, out, "--mu", "0.3", "--pressure", P, strain=3 * inc, increment=inc), out)
    check_run(out, 0.3, P)


def test_rigid_limit_with_a_large_increment_is_recorded(ext, loose2):
    """P = 1e-7 sheared in increments of 1e-6 (10x the overlap): the engine stalls; it must stop
    with the non-convergence recorded (exit 1, status failed, converged = 0), never a NaN."""
    dense = ext / "dense-P1e-07.h5"
    if not dense.exists():
        assert compact(loose2, dense, 0.95, 1e-7, "--stop-at-jamming").returncode == 0
    out = ext / "run-P1e-7-big.h5"
    r = deform(dense, out, "--mu", "0.3", "--pressure", 1e-7, strain=3e-6, increment=1e-6)
    ok = finished(r, out)
    check_run(out, 0.3, 1e-7, require_converged=ok)


# ---------------------------------------------------------------- polydispersity --------------

def test_polydispersity_1_to_5(ext):
    loose = ext / "poly-loose.h5"
    run("pack", "--dim", 2, "--radii", "0.2:40,1:12", "--phi", 0.45, "--seed", 5, "--out", loose)
    dense = ext / "poly-dense.h5"
    # 1:5 disks: compact to the pressure, phi only caps the approach.
    r = compact(loose, dense, 0.95, P2, "--stop-at-jamming")
    assert r.returncode == 0, r.stderr
    check_jammed(dense, P2)
    out = ext / "poly-run.h5"
    assert finished(deform(dense, out, "--mu", "0.3", strain=0.004), out)
    check_run(out, 0.3, P2)
    g = ext / "poly-g.h5"
    run("rdf", dense, "--rmax", 1.0, "--bins", 20, "--out", g)
    assert all_finite(g) == []
    k = ext / "poly-k.h5"
    run("conduct", dense, "--out", k)
    assert all_finite(k) == []
    assert series(k, "conductivity_exact")[2][-1][1, 1] > 0  # a jammed packing conducts


# ---------------------------------------------------------------- tiny systems ----------------

@pytest.mark.parametrize("dim, n", [(2, 1), (2, 2), (2, 3), (3, 1), (3, 2), (3, 3)])
def test_tiny_systems(tmp, dim, n):
    """N = 1 (its own images are its only neighbours), 2 and 3, compacted to the pressure: a jammed
    state in force balance carrying P, then sheared (mu = 0.3) in balance inside the cone; conduct
    and rdf finite (rdf refuses N = 1 with one line: no pair within rmax). N = 1 in a square (cubic)
    cell jams as the square (simple cubic) lattice: phi = pi/4 (pi/6) up to the overlap, contacts
    only with its own images, Z = 2D."""
    P = P2 if dim == 2 else P3
    loose = tmp / "loose.h5"
    run("pack", "--dim", dim, "--n", n, "--phi", 0.2, "--seed", 1, "--out", loose)
    dense = tmp / "dense.h5"
    r = compact(loose, dense, 0.95, P, "--stop-at-jamming")
    assert r.returncode == 0, r.stderr
    fr = check_jammed(dense, P)
    if n == 1:
        assert np.all(fr["i"] == fr["j"]) and (fr["fn"] > 0).sum() == dim
        phi = np.pi / 4 * fr["radius"][0] ** 2 * 4 / abs(np.linalg.det(fr["edges"])) if dim == 2 else \
            4 / 3 * np.pi * fr["radius"][0] ** 3 / abs(np.linalg.det(fr["edges"]))
        np.testing.assert_allclose(phi, np.pi / 4 if dim == 2 else np.pi / 6, rtol=1e-3)
    out = tmp / "run.h5"
    ok = finished(deform(dense, out, "--mu", "0.3", strain=0.002), out)
    check_run(out, 0.3, P, require_converged=ok)
    k = tmp / "k.h5"
    run("conduct", dense, "--out", k)
    assert all_finite(k) == []
    g = tmp / "g.h5"
    r = run("rdf", dense, "--rmax", 0.4, "--out", g, check=False)
    if n == 1:
        line = assert_refused(r, "rdf", 3, ["two particles"], g)
        assert line.startswith(f"rdf: {dense}: "), line  # names the file, one prefix
    else:
        assert r.returncode == 0, r.stderr
        assert all_finite(g) == []


# ---------------------------------------------------------------- 3D --------------------------

def test_3d_triaxial(ext, dense3):
    check_jammed(dense3, P3)
    out = ext / "tri.h5"
    assert finished(deform(dense3, out, "--mu", 0.3, mode="triaxial", strain=0.003), out)
    assert all_finite(out) == []
    _, _, s = series(out, "stress")
    # lateral stresses held at P, the axial one grows under compression
    np.testing.assert_allclose(s[:, 0, 0], P3, rtol=PRESSURE)
    np.testing.assert_allclose(s[:, 1, 1], P3, rtol=PRESSURE)
    assert s[-1, 2, 2] > 1.2 * s[0, 2, 2]
    for t in range(ph.frames(out)):
        f = ph.frame(out, t)
        fb, tb = ph.balance(f)
        assert fb < BALANCE and tb < BALANCE
        assert ph.cone_ratio(f, 0.3) <= CONE
        np.testing.assert_allclose(np.diag(ph.stress(f)[0])[:2], P3, rtol=10 * PRESSURE)


def test_3d_infinite_friction(ext, dense3):
    out = ext / "mu-inf-3d.h5"
    ok = finished(deform(dense3, out, "--mu", "inf", strain=0.002), out)
    check_run(out, np.inf, P3, require_converged=ok)
    _, _, slide = series(out, "sliding_fraction")
    assert np.all(slide == 0.0)


# ---------------------------------------------------------------- jamming ---------------------

def test_at_jamming_is_rigid_and_conducts(ext, loose2):
    """P = 1e-7: practically at jamming. The load-bearing network is rigid (at least the isostatic
    count D (N' - 1) + 1 of contacts, Z' close to 2D), and it spans: K* > 0."""
    dense = ext / "dense-P1e-07.h5"
    if not dense.exists():
        assert compact(loose2, dense, 0.95, 1e-7, "--stop-at-jamming").returncode == 0
    fr = check_jammed(dense, 1e-7)
    nprime, nc = ph.non_rattler_contacts(fr, 2)
    assert nprime > 0, "no load-bearing particle: not jammed"
    assert nc >= 2 * (nprime - 1) + 1, (nprime, nc)
    assert 2 * nc / nprime - 4 < 0.8, 2 * nc / nprime  # close to isostatic
    k = ext / "k-P1e-7.h5"
    run("conduct", dense, "--out", k)
    K = series(k, "conductivity_exact")[2][-1]
    assert K[0, 0] > 0 and K[1, 1] > 0


def test_below_jamming_carries_less_and_does_not_conduct(ext, loose2):
    """Target phi below jamming: compact stops there with a recorded carried pressure below the
    target, the state has no spanning network (K* = 0 exactly), and deform refuses it."""
    below = ext / "below.h5"
    r = compact(loose2, below, 0.70)
    assert r.returncode == 0, r.stderr
    assert all_finite(below) == []
    fr = ph.frame(below)
    _, p = ph.stress(fr)
    assert p < P2 * 0.2, p
    with h5py.File(below) as f:
        text = " ".join(f"{k}={v}" for k, v in f["parameters"].attrs.items())
    assert "below jamming" in text and "jammed=0" in text, text  # the file says it is not jammed
    k = ext / "k-below.h5"
    run("conduct", below, "--out", k)
    K = series(k, "conductivity_exact")[2][-1]
    assert np.all(K == 0.0), K
    fp = fingerprint(below)
    out = ext / "below-run.h5"
    r = run("deform", below, "--mode", "simple-shear", "--strain", 0.001, "--out", out, check=False)
    assert_refused(r, "deform", 3, ["jammed", "pressure"], out, {below: fp})


# ---------------------------------------------------------------- large shear -----------------

def test_shear_to_gamma_1(ext, dense2):
    """Simple shear to gamma = 1 (the cell leans 45 degrees) in 20 increments of 0.05: the cell's
    shear is gamma, pressure held, balance and cone in every snapshot, and f_n = k_n * overlap
    recomputed from positions, cell and image shifts for every contact (a minimum-image or
    neighbour-search error in the strongly sheared cell shows here)."""
    out = ext / "g1.h5"
    ok = finished(deform(dense2, out, "--mu", "0.3", strain=1.0, increment=0.05, every=5), out)
    res = check_run(out, 0.3, P2, require_converged=ok)
    assert res["conv"].mean() > 0.9
    with h5py.File(out) as f:
        e = f["particles/trajectory/box/edges/value"][()]
    # 2D: x moves with y, dE(0,1) = d gamma: the second cell vector leans by gamma
    g_final = e[-1, 1, 0] / e[-1, 1, 1] - e[0, 1, 0] / e[0, 1, 1]
    _, t, _ = series(out, "pressure")
    np.testing.assert_allclose(g_final, t[-1], rtol=1e-6)
    assert t[-1] == pytest.approx(1.0, abs=1e-9) or not ok
    assert ph.frames(out) == 5
    for tt in range(ph.frames(out)):
        fr = ph.frame(out, tt)
        _, _, _, overlap = ph.geometry(fr)
        on = fr["fn"] > 0
        # atol: contacts below touch_smoothing x f_ref (1e-3 x ~6e-5) carry the smoothed first-touch
        # force, which stays positive a hair past zero overlap (MechanicsOptions::touch_smoothing)
        np.testing.assert_allclose(fr["fn"][on], overlap[on], rtol=1e-6, atol=1e-7)
        assert (overlap[~on] <= 1e-12).all()  # a stored contact without force is not overlapping


# ---------------------------------------------------------------- a hair above jamming --------

def test_target_a_hair_above_jamming_is_reached_within_phi_tolerance(inputs, tmp):
    """40 monodisperse disks (seed 3) jam at phi 0.8322 at P = 6e-5 and shear cycles do not densify
    them further (with the paper's Newton approach; the FIRE approach jams this packing elsewhere).
    A target 0.833 (8e-4 above) is within CompactOptions::phi_tolerance (2e-3): the result is the
    jammed state at P (it used to fail with 'not reached: densest 0.8322')."""
    out = tmp / "d.h5"
    r = compact(inputs.loose(2), out, 0.833, None, "--approach", "newton")
    assert r.returncode == 0, r.stderr
    fr = check_jammed(out, P2)
    phi = np.pi * (fr["radius"] ** 2).sum() / abs(np.linalg.det(fr["edges"]))
    assert 0.833 - 2e-3 <= phi < 0.833, phi
    with h5py.File(out) as f:
        assert str(f["parameters"].attrs["jammed"]) == "1"


def test_target_beyond_reach_names_the_disk_jamming_density(inputs, tmp):
    """A target well beyond reach (0.86) fails with one line naming the density reached and the
    random close packing of DISKS (~0.84), not that of spheres (0.64)."""
    out = tmp / "d.h5"
    r = compact(inputs.loose(2), out, 0.86)
    line = assert_refused(r, "compact", 1, ["not reached"], out)
    assert "0.84" in line and "disks" in line and "0.64" not in line, line


def test_soft_packing_from_compact_is_readable(tmp):
    """P R/k_n = 1e-2 on the bench's 2D packing (bench/robustness_conditioning.py): what compact
    writes, deform must read."""
    loose, dense, out = tmp / "loose.h5", tmp / "dense.h5", tmp / "run.h5"
    run("pack", "--dim", 2, "--radii", "0.5:32,0.7:32", "--phi", 0.5, "--seed", 11, "--out", loose)
    assert compact(loose, dense, 0.95, 1e-2, "--stop-at-jamming").returncode == 0
    check_jammed(dense, 1e-2)
    r = deform(dense, out, "--pressure", 1e-2, strain=2e-4, increment=1e-4)
    assert r.returncode == 0, r.stderr
