"""Reference theory: Percus-Yevick (3D analytic route, 2D numerical OZ), Hertz, mean field."""
import numpy as np
import pytest

from granular_analysis.theory import contact, percus_yevick as py


@pytest.mark.parametrize("eta", [0.1, 0.27, 0.43, 0.58])
def test_py_spheres_contact_value(eta):
    res = py.hard_spheres(eta)
    assert res.contact == pytest.approx(py.contact_value_exact_3d(eta), rel=1e-5)
    assert np.all(res.g[res.r < 1] == 0)


def test_py_spheres_large_r():
    r = np.linspace(0, 12, 2401)
    res = py.hard_spheres(0.27, r)
    assert np.abs(res.g[r > 8] - 1).max() < 2e-3


def test_wertheim_ck_small_k_continuous():
    k = np.array([0.0, 0.99999999, 1.00000001, 2.0])
    c = py.wertheim_ck(0.4, k)
    assert abs(c[1] - c[2]) < 1e-6 * abs(c[1])
    eta = 0.4  # compressibility route: S(0) = 1/(1 - rho c(0)) = (1-eta)^4/(1+2 eta)^2
    assert 1 - py.density(3, eta) * c[0] == pytest.approx((1 + 2 * eta) ** 2 / (1 - eta) ** 4, rel=1e-10)


def test_numerical_oz_reproduces_analytic_3d():
    """The numerical solver used for disks, run in 3D, equals Wertheim's exact PY solution."""
    r = np.linspace(0, 4, 401)
    num = py.solve_numeric(3, 0.43, r)
    ana = py.hard_spheres(0.43, r)
    assert num.converged
    assert num.contact == pytest.approx(ana.contact, rel=1e-5)
    assert np.abs(num.g - ana.g).max() < 1e-4


@pytest.mark.parametrize("eta,tol", [(0.27, 0.03), (0.43, 0.06)])
def test_py_disks_contact_vs_henderson(eta, tol):
    """PY underestimates the hard-disk contact value slightly; Henderson's EOS is accurate in the fluid."""
    res = py.hard_disks(eta)
    assert res.converged
    hend = py.henderson_contact_2d(eta)
    assert res.contact < hend
    assert res.contact == pytest.approx(hend, rel=tol)
    assert abs(res.g[-1] - 1) < 0.01  # r = 5


def test_hertz_hand_calculation():
    # eq. 15 for two equal steel balls, f = 1 N: a = [3 (1 - nu^2) f R / (4 E)]^(1/3)
    mat = contact.Material(radius=1.39e-3, youngs_modulus=1.999e10, poisson=0.29, conductivity=166.7)
    a = (3 * (1 - 0.29 ** 2) * 1.0 * 1.39e-3 / (4 * 1.999e10)) ** (1 / 3)
    assert contact.hertz_contact_radius(1.0, mat.radius, mat.radius, mat.youngs_modulus, mat.poisson) == pytest.approx(a)
    assert contact.hertz_resistance(1.0, mat) == pytest.approx(1 / (2 * a * 166.7))
    assert np.isinf(contact.hertz_resistance(0.0, mat))
    # R_c ~ f^(-1/3)
    assert contact.hertz_resistance(8.0, mat) == pytest.approx(contact.hertz_resistance(1.0, mat) / 2)


def test_meanfield_simple_cubic():
    # simple cubic lattice of spheres R = 1 (spacing 2), one particle per cell of volume 8:
    # 3 contacts per particle, K = (1/V) sum g l l = g * 4 / 8 * I = g/2 I
    l = np.array([[2.0, 0, 0], [0, 2.0, 0], [0, 0, 2.0]])
    K = contact.meanfield_conductivity(np.ones(3), l, 8.0)
    np.testing.assert_allclose(K, 0.5 * np.eye(3))
    np.testing.assert_allclose(contact.fabric_tensor(l), np.eye(3) / 3)
