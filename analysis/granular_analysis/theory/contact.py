"""Contact resistance (Hertz, eqs. 15-16), unit scaling (Sec. VIII) and mean-field conductivity.

SI units throughout this module (m, N, Pa, ohm, S/m).  The material comes from config
(`steel_balls`, Table I as printed; its doubtful units are discussed in config/config.yaml).
"""
from __future__ import annotations

import csv
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Material:
    radius: float          # m
    youngs_modulus: float  # Pa
    poisson: float
    conductivity: float    # S/m (particle phase k_p)

    @classmethod
    def from_config(cls, m: dict) -> "Material":
        return cls(radius=0.5 * float(m["diameter_m"]), youngs_modulus=float(m["youngs_modulus_mpa"]) * 1e6,
                   poisson=float(m["poisson"]), conductivity=float(m["conductivity_s_per_m"]))


def hertz_contact_radius(force, r1: float, r2: float, e1: float, nu1: float,
                         e2: float | None = None, nu2: float | None = None) -> np.ndarray:
    """a = [3 f R* / (4 E*)]^(1/3), 1/R* = 1/R1 + 1/R2, 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2.
    For equal spheres this is eq. 15, a = [3 (1-nu^2) f R / (4 E)]^(1/3)."""
    e2 = e1 if e2 is None else e2
    nu2 = nu1 if nu2 is None else nu2
    r_star = 1.0 / (1.0 / r1 + 1.0 / r2)
    e_star = 1.0 / ((1 - nu1 ** 2) / e1 + (1 - nu2 ** 2) / e2)
    f = np.clip(np.asarray(force, dtype=float), 0.0, None)
    return np.cbrt(3.0 * f * r_star / (4.0 * e_star))


def hertz_resistance(force, mat: Material) -> np.ndarray:
    """Eq. 16, R_c = 1 / (2 a k_p), for two equal spheres of `mat` (inf at zero load)."""
    a = hertz_contact_radius(force, mat.radius, mat.radius, mat.youngs_modulus, mat.poisson)
    with np.errstate(divide="ignore"):
        return 1.0 / (2.0 * a * mat.conductivity)


def force_scale(pressure_pa: float, radius_m: float, pressure_nondim: float) -> float:
    """Newtons per nondimensional force unit (k_n R): f = f_nd * P R^2 / p_nd (Sec. VIII)."""
    return pressure_pa * radius_m ** 2 / pressure_nondim


def stress_scale(pressure_pa: float, pressure_nondim: float) -> float:
    """Pascals per nondimensional stress unit: sigma = sigma_nd * P / p_nd."""
    return pressure_pa / pressure_nondim


def read_load_resistance(path: str) -> tuple[np.ndarray, np.ndarray]:
    """A measured table: CSV with a header, columns load (N) and resistance (ohm)."""
    loads, res = [], []
    with open(path, newline="") as fh:
        rows = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
    for row in rows[1:]:
        loads.append(float(row[0]))
        res.append(float(row[1]))
    loads, res = np.array(loads), np.array(res)
    if np.any(loads <= 0) or np.any(res <= 0):
        raise ValueError(f"{path}: loads and resistances must be positive")
    order = np.argsort(loads)
    return loads[order], res[order]


def meanfield_conductivity(conductance: np.ndarray, branch: np.ndarray, volume: float) -> np.ndarray:
    """Batchelor–O'Brien mean field, K = (1/V) sum_c g_c l_c (x) l_c (potentials from the mean
    gradient only; an upper bound on the exact K*)."""
    g = np.asarray(conductance, dtype=float)
    l = np.asarray(branch, dtype=float)
    return np.einsum("c,ci,cj->ij", g, l, l) / volume


def fabric_tensor(branch: np.ndarray) -> np.ndarray:
    """F = <n (x) n> over contacts."""
    n = branch / np.linalg.norm(branch, axis=1, keepdims=True)
    return np.einsum("ci,cj->ij", n, n) / max(len(n), 1)
