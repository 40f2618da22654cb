"""Hard-disk Monte Carlo sanity: hard cores respected, g(r) normalized, contact value vs Henderson."""
import numpy as np
import pytest

from granular_analysis import montecarlo as mc
from granular_analysis.theory import percus_yevick as py


def test_compress_reaches_target_without_overlap():
    rng = np.random.default_rng(5)
    x, box, sweeps = mc.compress(30, 0.7, rng)
    assert 30 * np.pi / 4 / box ** 2 == pytest.approx(0.7)
    assert mc.min_pair_distance(x, box) >= 1.0 - 1e-12


def test_sweep_keeps_hard_cores():
    rng = np.random.default_rng(1)
    x, box, _ = mc.compress(20, 0.6, rng)
    for _ in range(20):
        mc.sweep(x, box, 0.2, rng)
    assert mc.min_pair_distance(x, box) >= 1.0


def test_fluid_g_contact_and_tail():
    """phi = 0.3 fluid: contact value within 10% of Henderson, g -> 1 at larger r."""
    res = mc.run(n=64, phi=0.3, seed=2, sweeps_equilibrate=100, sweeps_sample=600, sample_every=5,
                 rmax=3.5, bins=70)
    assert np.all(res.g[res.r < 0.95] == 0)
    g1 = mc.contact_value(res.r, res.g, width=0.15)
    assert g1 == pytest.approx(py.henderson_contact_2d(0.3), rel=0.10)
    assert np.mean(res.g[res.r > 2.5]) == pytest.approx(1.0, abs=0.05)
    assert 0.1 < res.acceptance < 0.9
