"""Percus–Yevick radial distribution functions of hard spheres (3D) and hard disks (2D).

Lengths in particle diameters (sigma = 1), packing fraction eta = rho * v1 with v1 = pi/6 (3D) or
pi/4 (2D).  Both routes solve the Ornstein–Zernike equation h = c + rho c*h with the PY closure for
hard cores, c(r) = -(1 + gamma(r)) inside the core (r < 1) and c = 0 outside, where
gamma = h - c is continuous at contact.  Working with gamma avoids Fourier-transforming the jump of
h at r = 1: gamma(k) = rho c(k)^2 / (1 - rho c(k)) is smooth and decays fast, and g = 1 + gamma
for r > 1 (g = 0 inside).

3D (`hard_spheres`): c(r) inside the core is Wertheim's (1963) exact cubic, so c(k) is analytic and
only the inverse transform of gamma(k) is numerical; the contact value equals
(1 + eta/2)/(1 - eta)^2 to the quadrature accuracy (tested).
2D (`hard_disks`): no closed form; gamma on the core grid is the unknown of a fixed-point problem
solved by Newton–Krylov with continuation in eta, with the 2D Hankel transform (J0 kernel) done
by Simpson quadrature on uniform r and k grids.  The same numerical solver run in 3D
(`solve_numeric(3, eta)`) reproduces the analytic 3D result, which checks the machinery.
PY for hard disks is known to lose accuracy (and eventually a solution) at high density; the
solver reports `converged` and the residual instead of raising.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, special


def _simpson_weights(n: int, h: float) -> np.ndarray:
    if n % 2 == 0:
        raise ValueError("Simpson needs an odd number of points")
    w = np.ones(n)
    w[1:-1:2] = 4.0
    w[2:-1:2] = 2.0
    return w * h / 3.0


def _kernel(dim: int, x: np.ndarray) -> np.ndarray:
    if dim == 3:
        return np.sinc(x / np.pi)  # sin(x)/x
    return special.j0(x)


def density(dim: int, eta: float) -> float:
    """Number density (per diameter^d) of packing fraction eta."""
    return eta / (np.pi / 6.0 if dim == 3 else np.pi / 4.0)


@dataclass
class Grids:
    """Quadrature grids: core r in [0, 1] and k in [0, kmax]."""
    dim: int
    n_core: int = 601
    kmax: float = 200.0
    n_k: int = 8001
    r_core: np.ndarray = field(init=False)
    k: np.ndarray = field(init=False)
    fwd: np.ndarray = field(init=False)   # c(k) = fwd @ c_core
    inv: np.ndarray = field(init=False)   # gamma_core = inv @ gamma(k)

    def __post_init__(self):
        self.r_core = np.linspace(0.0, 1.0, self.n_core)
        self.k = np.linspace(0.0, self.kmax, self.n_k)
        wr = _simpson_weights(self.n_core, self.r_core[1])
        self.wk = _simpson_weights(self.n_k, self.k[1])
        kr = np.outer(self.k, self.r_core)
        if self.dim == 3:
            self.fwd = 4 * np.pi * _kernel(3, kr) * (self.r_core ** 2 * wr)[None, :]
        else:
            self.fwd = 2 * np.pi * _kernel(2, kr) * (self.r_core * wr)[None, :]
        self.inv = self.inverse_matrix(self.r_core)

    def inverse_matrix(self, r: np.ndarray) -> np.ndarray:
        kr = np.outer(r, self.k)
        if self.dim == 3:
            return _kernel(3, kr) * (self.k ** 2 * self.wk)[None, :] / (2 * np.pi ** 2)
        return _kernel(2, kr) * (self.k * self.wk)[None, :] / (2 * np.pi)


def _gamma_k(ck: np.ndarray, rho: float) -> np.ndarray:
    return rho * ck ** 2 / (1.0 - rho * ck)


def wertheim_ck(eta: float, k: np.ndarray) -> np.ndarray:
    """Analytic Fourier transform of Wertheim's PY c(r) for hard spheres (sigma = 1).

    c(r) = -l1 - 6 eta l2 r - (eta/2) l1 r^3 for r < 1, l1 = (1+2eta)^2/(1-eta)^4,
    l2 = -(1+eta/2)^2/(1-eta)^4.  c(k) = (4 pi/k) int_0^1 r c(r) sin(kr) dr, with series at small k.
    """
    l1 = (1 + 2 * eta) ** 2 / (1 - eta) ** 4
    l2 = -(1 + eta / 2) ** 2 / (1 - eta) ** 4
    a, b, c3 = -l1, -6 * eta * l2, -0.5 * eta * l1  # c(r) = a + b r + c3 r^3
    k = np.asarray(k, dtype=float)
    out = np.empty_like(k)
    small = k < 1.0  # the closed form cancels catastrophically at small k: Taylor series there
    ks = k[~small]
    s, co = np.sin(ks), np.cos(ks)
    i1 = (s - ks * co) / ks ** 2                                   # int r sin
    i2 = (2 * ks * s - (ks ** 2 - 2) * co - 2) / ks ** 3           # int r^2 sin
    i4 = ((4 * ks ** 3 - 24 * ks) * s - (ks ** 4 - 12 * ks ** 2 + 24) * co + 24) / ks ** 5  # int r^4 sin
    out[~small] = 4 * np.pi / ks * (a * i1 + b * i2 + c3 * i4)
    kk = k[small]
    # 4 pi sum_m (-1)^m k^2m / (2m+1)! int_0^1 r^(2m+2) c(r) dr
    acc = np.zeros_like(kk)
    fact = 1.0
    for m in range(14):
        if m:
            fact *= (2 * m) * (2 * m + 1)
        mom = a / (2 * m + 3) + b / (2 * m + 4) + c3 / (2 * m + 6)
        acc += (-1) ** m * kk ** (2 * m) / fact * mom
    out[small] = 4 * np.pi * acc
    return out


@dataclass
class PYResult:
    dim: int
    eta: float
    r: np.ndarray
    g: np.ndarray
    contact: float
    converged: bool
    residual: float
    method: str
    eta_reached: float = float("nan")  # highest eta where the continuation still converged


def _g_from_gamma_k(grids: Grids, gk: np.ndarray, r: np.ndarray) -> np.ndarray:
    gamma = grids.inverse_matrix(r) @ gk
    return np.where(r >= 1.0, 1.0 + gamma, 0.0)


def hard_spheres(eta: float, r: np.ndarray | None = None, grids: Grids | None = None) -> PYResult:
    """PY g(r) of hard spheres from Wertheim's analytic c(k) (numerical inverse transform only)."""
    if not 0 < eta < 1:
        raise ValueError(f"eta must be in (0, 1), got {eta}")
    grids = grids or Grids(3)
    rho = density(3, eta)
    r = np.linspace(0, 5, 1001) if r is None else np.asarray(r, dtype=float)
    gk = _gamma_k(wertheim_ck(eta, grids.k), rho)
    g = _g_from_gamma_k(grids, gk, r)
    contact = 1.0 + float(grids.inverse_matrix(np.array([1.0])) @ gk)
    return PYResult(3, eta, r, g, contact, True, 0.0, "Wertheim analytic c(k) + numerical inverse", eta)


def contact_value_exact_3d(eta: float) -> float:
    """PY hard-sphere contact value (virial route), (1 + eta/2)/(1 - eta)^2."""
    return (1 + eta / 2) / (1 - eta) ** 2


def henderson_contact_2d(eta: float) -> float:
    """Hard-disk contact value from Henderson's equation of state Z = (1 + eta^2/8)/(1 - eta)^2,
    via Z = 1 + 2 eta g(sigma)."""
    z = (1 + eta ** 2 / 8) / (1 - eta) ** 2
    return (z - 1) / (2 * eta)


def _solve_core(grids: Grids, eta: float, guess: np.ndarray, tol: float, maxiter: int):
    rho = density(grids.dim, eta)

    def residual(gamma_core):
        c = -(1.0 + gamma_core)
        ck = grids.fwd @ c
        s_inv = 1.0 - rho * ck
        if np.any(s_inv <= 0):  # structure factor would be negative: push back
            return np.full_like(gamma_core, 1e3)
        return grids.inv @ _gamma_k(ck, rho) - gamma_core

    try:
        sol = optimize.newton_krylov(residual, guess, f_tol=tol, maxiter=maxiter, method="lgmres")
        res = float(np.max(np.abs(residual(sol))))
        return sol, res <= 10 * tol, res
    except (optimize.nonlin.NoConvergence, ValueError, FloatingPointError) as e:
        x = e.args[0] if isinstance(e, optimize.nonlin.NoConvergence) and e.args else guess
        res = float(np.max(np.abs(residual(x))))
        return x, False, res


def solve_numeric(dim: int, eta: float, r: np.ndarray | None = None, grids: Grids | None = None,
                  tol: float = 1e-9, maxiter: int = 200, eta_step: float = 0.05,
                  min_step: float = 1e-3) -> PYResult:
    """Numerical OZ + PY for hard cores in `dim` = 2 or 3, by continuation from eta ~ 0."""
    if not 0 < eta < 1:
        raise ValueError(f"eta must be in (0, 1), got {eta}")
    grids = grids or Grids(dim)
    r = np.linspace(0, 5, 1001) if r is None else np.asarray(r, dtype=float)
    gamma = np.zeros(grids.n_core)
    reached, step, ok, res = 0.0, eta_step, False, np.inf
    trial = gamma
    while True:  # continuation in eta with step halving on failure
        e = min(eta, reached + step)
        trial, ok, res = _solve_core(grids, float(e), gamma, tol, maxiter)
        if ok:
            gamma, reached = trial, float(e)
            if reached >= eta:
                break
            step = min(step * 1.5, eta_step)
        else:
            step /= 2
            if step < min_step:
                break
    if not ok:  # the best iterate at the failing eta; callers must check `converged`
        gamma = trial
    rho = density(dim, eta)
    gk = _gamma_k(grids.fwd @ (-(1.0 + gamma)), rho)
    g = _g_from_gamma_k(grids, gk, r)
    contact = 1.0 + float(gamma[-1])
    return PYResult(dim, eta, r, g, contact, bool(ok), res,
                    f"numerical OZ+PY ({'Hankel J0' if dim == 2 else 'sine'} transform, Newton-Krylov)",
                    reached)


def hard_disks(eta: float, r: np.ndarray | None = None, grids: Grids | None = None, **kw) -> PYResult:
    """PY g(r) of hard disks (numerical; check `converged`)."""
    return solve_numeric(2, eta, r, grids, **kw)


def g_of_r(dim: int, eta: float, r: np.ndarray | None = None) -> PYResult:
    """The reference curve a figure needs: analytic route in 3D, numerical in 2D."""
    return hard_spheres(eta, r) if dim == 3 else hard_disks(eta, r)
