"""Global Steinhardt Q6 (granular_analysis.structure) against the analytic lattice values.

References (Steinhardt, Nelson & Ronchetti 1983, nearest-neighbour bonds): FCC 0.57452, HCP (ideal
c/a) 0.48476, simple cubic 0.35355 (= 1/sqrt(8)); uncorrelated bonds ~1/sqrt(number of bonds).
Lattices are built with touching spheres (R = 1) in periodic cells of several unit cells, so the
bond search must find every neighbour across the cell faces; a missed or doubled image changes Q6.
"""
import time

import numpy as np
import pytest

from granular_analysis import io, structure

FCC, HCP, SC = 0.57452, 0.48476, 0.35355


def lattice(basis, cell, reps):
    """Positions of `basis` (fractions of the orthogonal unit cell `cell`) repeated reps times, and
    the periodic cell (rows = cell vectors)."""
    cell = np.asarray(cell, float)
    idx = np.array(np.meshgrid(*(np.arange(n) for n in reps), indexing="ij")).reshape(3, -1).T
    x = ((idx[:, None, :] + np.asarray(basis, float)[None]) * cell).reshape(-1, 3)
    return x, np.diag(cell * np.asarray(reps))


def fcc(reps=(3, 3, 3)):
    a = 2 * np.sqrt(2)  # nearest neighbours a / sqrt 2 = 2 = R_i + R_j
    return lattice([[0, 0, 0], [.5, .5, 0], [.5, 0, .5], [0, .5, .5]], [a, a, a], reps)


def hcp(reps=(4, 3, 3)):
    a, c = 2.0, 2.0 * np.sqrt(8 / 3)  # ideal c/a: 12 neighbours at 2
    basis = [[0, 0, 0], [.5, .5, 0], [.5, 1 / 6, .5], [0, 2 / 3, .5]]  # orthohexagonal cell
    return lattice(basis, [a, a * np.sqrt(3), c], reps)


def simple_cubic(reps=(4, 4, 4)):
    return lattice([[0, 0, 0]], [2.0, 2.0, 2.0], reps)


@pytest.mark.parametrize("make, want, z", [(fcc, FCC, 12), (hcp, HCP, 12), (simple_cubic, SC, 6)])
def test_lattice_values_and_neighbour_counts(make, want, z):
    x, h = make()
    r = np.ones(len(x))
    i, j, vec = structure.bonds(x, r, h)
    assert 2 * len(i) == z * len(x)  # every bond once: z/2 per particle
    np.testing.assert_allclose(np.linalg.norm(vec, axis=1), 2.0, rtol=1e-12)
    assert structure.q6(x, r, h) == pytest.approx(want, abs=1e-3)


def test_independent_of_wrapping_and_of_a_sheared_cell_description():
    # the same FCC crystal: positions shifted by whole cell vectors, and the cell described by
    # sheared vectors (a + b, b, c span the same lattice of images) must give the same bonds
    x, h = fcc()
    r = np.ones(len(x))
    rng = np.random.default_rng(3)
    shifted = x + rng.integers(-2, 3, size=(len(x), 3)) @ h
    sheared = np.array([h[0] + h[1], h[1], h[2] - h[0]])
    want = structure.q6(x, r, h)
    for xx, hh in ((shifted, h), (x, sheared)):
        assert len(structure.bonds(xx, r, hh)[0]) == 6 * len(x)
        assert structure.q6(xx, r, hh) == pytest.approx(want, abs=1e-9)


def test_rotation_invariant():
    # a rigid rotation of crystal and cell together
    x, h = hcp()
    q, _ = np.linalg.qr(np.random.default_rng(5).normal(size=(3, 3)))
    want = structure.q6(x, np.ones(len(x)), h)
    assert structure.q6(x @ q.T, np.ones(len(x)), h @ q.T) == pytest.approx(want, abs=1e-9)


def test_random_positions_give_the_uncorrelated_baseline():
    # uniform random centres: bond directions are uncorrelated, Q6 ~ 1/sqrt(bonds) (here ~7000 bonds)
    rng = np.random.default_rng(1)
    n, box = 2000, 20.0
    x = rng.uniform(0, box, (n, 3))
    r = np.full(n, 0.8)
    i, _, _ = structure.bonds(x, r, np.eye(3) * box)
    assert len(i) > 3000
    q = structure.q6(x, r, np.eye(3) * box)
    assert q < 0.1 and q < 4 / np.sqrt(len(i))


def test_sheared_cell_random_matches_brute_force():
    # a sheared (triangular) cell: the image search against an all-pairs, many-images brute force
    rng = np.random.default_rng(2)
    h = np.array([[6.0, 0, 0], [1.5, 5.5, 0], [-2.0, 1.0, 6.5]])
    x = rng.uniform(0, 1, (60, 3)) @ h
    r = rng.uniform(0.8, 1.25, 60)
    i, j, vec = structure.bonds(x, r, h)
    shifts = np.array(np.meshgrid(*[np.arange(-3, 4)] * 3, indexing="ij")).reshape(3, -1).T
    d = x[None, :, None, :] + (shifts @ h)[None, None] - x[:, None, None, :]
    dist = np.linalg.norm(d, axis=-1)
    within = (dist < structure.BOND_CUTOFF * (r[:, None] + r[None, :])[..., None]) & (dist > 0)
    assert 2 * len(i) == int(within.sum())  # brute force counts each bond in both directions
    assert structure.q6_of_bonds(vec) == pytest.approx(structure.q6_of_bonds(d[within]), abs=1e-12)


def test_2000_spheres_well_under_a_second():
    x, h = fcc((8, 8, 8))  # 2048 spheres
    x = x + np.random.default_rng(4).normal(scale=0.05, size=x.shape)
    t = time.perf_counter()
    q = structure.q6(x, np.ones(len(x)), h)
    assert time.perf_counter() - t < 0.5
    assert 0.45 < q < FCC  # thermal noise lowers Q6 a little


def test_q6_of_file_reads_the_requested_frame(tmp_path):
    x, h = fcc()
    rng = np.random.default_rng(6)
    noise = rng.uniform(0, 1, x.shape) @ h
    p = tmp_path / "run.h5"
    io.write(p, {"dim": 3, "radius": np.ones(len(x)),
                 "frames": [{"step": 0, "time": 0.0, "edges": h, "position": x},
                            {"step": 5, "time": 0.01, "edges": h, "position": noise}]})
    assert structure.q6_of_file(p, 0) == pytest.approx(FCC, abs=1e-4)
    assert structure.q6_of_file(p, -1) < 0.2


def triangular(nx=8, ny=6, spacing=2.0):
    """A triangular lattice of nx x ny disks (ny even) in its periodic rectangular cell."""
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    x = np.stack([(i + 0.5 * (j % 2)) * spacing, j * spacing * np.sqrt(3) / 2], axis=-1).reshape(-1, 2)
    return x, np.diag([nx * spacing, ny * spacing * np.sqrt(3) / 2])


def test_hexatic_of_a_triangular_lattice_is_one_in_any_orientation_and_cell_description():
    x, h = triangular()
    np.testing.assert_allclose(np.abs(structure.hexatic(x, h)), 1.0, atol=1e-9)
    # rotated by 10 degrees with its cell: |psi6| stays 1, the phase turns by 6 x 10 degrees
    a = np.radians(10.0)
    q = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    psi = structure.hexatic(x @ q.T, h @ q.T)
    np.testing.assert_allclose(np.abs(psi), 1.0, atol=1e-9)
    np.testing.assert_allclose(np.angle(psi), 6 * a, atol=1e-9)
    # the same crystal, positions shifted by whole cell vectors, the cell given by sheared vectors
    rng = np.random.default_rng(7)
    shifted = x + rng.integers(-2, 3, size=(len(x), 2)) @ h
    np.testing.assert_allclose(np.abs(structure.hexatic(shifted, np.array([h[0] + h[1], h[1]]))), 1.0, atol=1e-9)
    assert structure.hexatic_fraction(x, h) == 1.0


def test_hexatic_tells_a_noisy_crystal_from_random_disks():
    x, h = triangular(12, 12)
    rng = np.random.default_rng(8)
    # Gaussian noise of 2 % and 5 % of the spacing (at 5 % a Delaunay edge may flip, giving a disk
    # seven neighbours and |psi6| ~ 0.65)
    assert np.abs(structure.hexatic(x + rng.normal(scale=0.02 * 2.0, size=x.shape), h)).min() > 0.9
    assert structure.hexatic_fraction(x + rng.normal(scale=0.05 * 2.0, size=x.shape), h) > 0.95
    for _ in range(5):
        assert structure.hexatic_fraction(rng.uniform(0, 1, x.shape) @ h, h) < 0.15
    with pytest.raises(ValueError, match="2D"):
        structure.hexatic(np.zeros((4, 3)), np.eye(3))
