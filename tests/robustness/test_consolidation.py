"""deform's row 0, the consolidation to the hydrostatic stress P I (docs/deform.md, "Row 0"):
every normal stress held at P by its own normal strain and every shear stress at 0 by a shear of
the cell, so the cell changes shape as well as volume. docs/robustness.md, findings 6 and 12.

Finding 12: 40 monodisperse disks jammed by compact (fixed square cell) carry a deviator
(q/p = 0.66); removing it with a frictionless, shape-free consolidation lets them flow, and
monodisperse disks order when they flow: row 0 is a triangular crystal. Physics, not a bug (the
same consolidation leaves a bidisperse packing amorphous, and the run's friction keeps the
monodisperse one where it was); asserted as such below.

Finding 6: an input jammed at P = 1e-3 run at --pressure 1e-6 is consolidated in geometric pressure
stages (factor <= 10 each, DeformOptions::consolidation_factor): row 0 is hydrostatic at the new P,
in balance, and the first increment does not have to do the consolidation's work."""
import h5py
import numpy as np
import pytest

import physics as ph
from conftest import all_finite, compact, run, series

P2 = 6e-5
HEX = np.pi / (2 * np.sqrt(3))  # densest packing of equal disks (triangular lattice)


def deform(inp, out, *args, mode="simple-shear", strain=1e-4, increment=1e-4):
    # the converged limit (the balance checks below are at 2e-6), not the tool's standard preset
    r = run("deform", inp, "--mode", mode, "--strain", strain, "--increment", increment, "--tolerance", "1e-6",
            "--snapshot-every", 1, "--threads", 1, "--log-level", "warn", *args, "--out", out, check=False)
    assert r.returncode == 0, r.stderr
    assert all_finite(out) == [], all_finite(out)
    return r


def psi6(fr):
    """Global bond-orientational order |<exp(6 i theta)>| over the force-bearing contacts between
    distinct disks: 1 for a triangular crystal, ~0 for an amorphous packing."""
    _, _, n, _ = ph.geometry(fr)
    ok = (fr["fn"] > 0) & (fr["i"] != fr["j"])
    return float(np.abs(np.exp(6j * np.arctan2(n[ok, 1], n[ok, 0])).mean()))


def phi(fr):
    R = fr["radius"]
    V = abs(np.linalg.det(fr["edges"]))
    return (np.pi * (R ** 2).sum() if fr["dim"] == 2 else 4 / 3 * np.pi * (R ** 3).sum()) / V


def stress_ratio(fr):
    s, p = ph.stress(fr)
    w = np.linalg.eigvalsh(0.5 * (s + s.T))
    return (w.max() - w.min()) / p


def shape_change(fr0, fr1):
    """Distortion of the cell from fr0 to fr1 (rotation- and volume-free): s_max / s_min - 1 of the
    map between the cell matrices."""
    s = np.linalg.svd(np.linalg.solve(fr0["edges"], fr1["edges"]), compute_uv=False)
    return s[0] / s[-1] - 1


def check_hydrostatic(path, P, t=0):
    """Frame t is a consolidated state at P I: balanced at the tolerance, p = P and no deviator by
    the stress formula on the file, the run says `hydrostatic`."""
    fr = ph.frame(path, t)
    fb, tb = ph.balance(fr)
    assert fb < 2e-6 and tb < 2e-6, (fb, tb)
    s, p = ph.stress(fr)
    np.testing.assert_allclose(p, P, rtol=1e-6)
    assert stress_ratio(fr) < 1e-6, stress_ratio(fr)
    with h5py.File(path) as f:
        assert f["parameters"].attrs["initial_state"] == "hydrostatic"
        assert f["observables/converged/value"][0] == 1
    return fr


# ---------------------------------------------------------------- finding 12 ------------------

@pytest.fixture(scope="module")
def cons(tmp_path_factory):
    return tmp_path_factory.mktemp("consolidation")


def jammed(directory, name, pack_args, phi_cap, pressure, *compact_args):
    """pack PACK_ARGS (seed 3), then compact --stop-at-jamming at `pressure` (phi_cap only caps the
    approach): directory/NAME.h5."""
    loose, out = directory / f"loose_{name}.h5", directory / f"{name}.h5"
    run("pack", *pack_args, "--seed", 3, "--out", loose)
    r = compact(loose, out, phi_cap, pressure, "--stop-at-jamming", *compact_args)
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="module")
def mono40(cons):
    """40 equal disks jammed at P by compact (Newton approach, fixed square cell): phi 0.8322."""
    return jammed(cons, "mono40", ["--dim", 2, "--n", 40, "--phi", 0.5], 0.95, P2, "--approach", "newton")


@pytest.fixture(scope="module")
def bi40(cons):
    """40 bidisperse disks (radii 0.5 and 0.7), jammed the same way (default approach)."""
    return jammed(cons, "bi40", ["--dim", 2, "--radii", "0.5:20,0.7:20", "--phi", 0.5], 0.95, P2)


def test_monodisperse_disks_crystallise_in_the_shape_free_consolidation(cons, mono40):
    """Measured (seed 3): input phi 0.8322, q/p 0.66, psi6 0.63; row 0 phi 0.90696 = pi/(2 sqrt 3)
    to 1e-4, every disk 6 contacts, psi6 1.000, the cell distorted by 15 % (its vectors became
    lattice vectors). Asserted: hydrostatic and balanced, ordered (psi6 > 0.9), denser than any
    amorphous disk packing (phi > 0.86) yet not denser than the triangular lattice allows, and the
    cell changed shape (it must: the crystal does not fit the square input cell)."""
    fr_in = ph.frame(mono40)
    assert stress_ratio(fr_in) > 0.3  # the deviator the fixed-shape compaction left
    out = cons / "mono40_mu0.h5"
    deform(mono40, out, "--mu", 0)
    fr = check_hydrostatic(out, P2)
    assert psi6(fr) > 0.9, psi6(fr)
    assert 0.86 < phi(fr) <= HEX * (1 + 1e-3), phi(fr)
    assert shape_change(fr_in, fr) > 0.05, shape_change(fr_in, fr)


def test_friction_keeps_the_monodisperse_packing_amorphous(cons, mono40):
    """The same input and consolidation with the run's friction mu = 0.3 (docs/deform.md: with the
    input's contact history): the packing hardly moves. Measured phi 0.8322 -> 0.8323, psi6 0.63 ->
    0.61, cell distortion 5e-4."""
    fr_in = ph.frame(mono40)
    out = cons / "mono40_mu03.h5"
    deform(mono40, out, "--mu", 0.3)
    fr = check_hydrostatic(out, P2)
    assert abs(phi(fr) - phi(fr_in)) < 2e-3, (phi(fr_in), phi(fr))
    assert psi6(fr) < 0.8, psi6(fr)
    assert shape_change(fr_in, fr) < 0.01, shape_change(fr_in, fr)


def test_bidisperse_disks_stay_amorphous_in_the_same_consolidation(cons, bi40):
    """Frictionless, shape-free, as the crystallising case: a bidisperse packing stays amorphous:
    no bond order, and no densification towards an ordered packing (the monodisperse one reaches
    HEX = 0.9069). It may flow and densify a little as it sheds its deviator: over seeds 1-8 of this
    recipe phi rises by 0.0002-0.0205 (seed 6: 0.8167 -> 0.8371, the cell distorted by 15 %) to at
    most 0.841, with psi6 <= 0.31, with the barostat ladder of the compaction and without it; seed 3
    (this fixture): phi 0.8134 -> 0.8277 (without the ladder: -> 0.8167), psi6 0.07 -> 0.13, cell
    distortion 0.055."""
    fr_in = ph.frame(bi40)
    out = cons / "bi40_mu0.h5"
    deform(bi40, out, "--mu", 0)
    fr = check_hydrostatic(out, P2)
    assert abs(phi(fr) - phi(fr_in)) < 0.03, (phi(fr_in), phi(fr))
    assert phi(fr) < 0.86, phi(fr)  # the monodisperse test's bound: denser only when ordered
    assert psi6(fr) < 0.3, psi6(fr)


# ---------------------------------------------------------------- finding 6 -------------------

@pytest.fixture(scope="module")
def hard3(cons):
    """60 spheres jammed at P = 1e-3 (compact --stop-at-jamming): phi 0.6303, q/p 0.29."""
    return jammed(cons, "s60_1e-3", ["--dim", 3, "--n", 60, "--phi", 0.3], 0.75, 1e-3)


def test_deform_far_below_the_input_pressure_consolidates_in_stages(cons, hard3):
    """Input at P = 1e-3, run at 1e-6, frictionless (finding 6): row 0 is hydrostatic at 1e-6 and
    balanced, its sub-steps include the three pressure stages (1e-4, 1e-5, 1e-6), and the first
    (small) triaxial increments start from it: they converge with the lateral stresses at P and
    lateral strains of the order of the increment. Measured: 0.6 s, 242 Newton iterations, phi
    0.6303 -> 0.6313, lateral strains after two increments of 1e-7: -6e-8, 2.6e-7. Before the
    stages (straight to 1e-6): the hydrostatic consolidation failed after 8432 iterations (58 s),
    the run fell back to p = P at the input's cell shape (q/p = 0.37) and the first increment of
    1e-7 made lateral strains of -0.039 and +0.031. The compaction settles its input by FIRE; from
    it Newton and the stepped path stall at the stage 1e-4 (residual 9e-6, 600
    iterations, no contact change) and the barostat relaxation consolidates the stage
    (deform.cpp consolidate_by_relaxation): 7.6 s, q/p 0.006 after the two increments."""
    fr_in = ph.frame(hard3)
    np.testing.assert_allclose(ph.stress(fr_in)[1], 1e-3, rtol=1e-3)
    out = cons / "s60_at_1e-6.h5"
    deform(hard3, out, "--pressure", 1e-6, mode="triaxial", strain=2e-7, increment=1e-7)
    check_hydrostatic(out, 1e-6)
    _, _, sub = series(out, "substeps")
    assert sub[0] >= 3, sub[0]
    _, _, conv = series(out, "converged")
    assert conv.all()
    for t in range(1, ph.frames(out)):
        s, _ = ph.stress(ph.frame(out, t))
        np.testing.assert_allclose(np.diag(s)[:2], 1e-6, rtol=1e-5)
    _, _, strain = series(out, "strain")
    assert np.abs(strain[-1][:2, :2]).max() < 1e-5, strain[-1]
