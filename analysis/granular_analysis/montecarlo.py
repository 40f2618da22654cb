"""A small, correct hard-disk Metropolis Monte Carlo in a periodic square box: g(r) reference.

Units: disk diameter sigma = 1, area fraction phi = N pi/4 / L^2.  Moves: one disk at a time,
uniform displacement in a square of half-width `delta`, accepted iff it overlaps nobody (minimum
image).  Detailed balance holds (symmetric proposal, hard-core Boltzmann weight 0/1).

Dense states cannot be reached by random insertion, so `compress` starts from random sequential
insertion at phi_start and alternates MC sweeps with an affine shrink of the box by the largest
factor that keeps every pair at distance >= 1 (never beyond the target), until the target phi.
`run` then equilibrates (delta adapted towards acceptance ~0.4), freezes delta and samples g(r).

Hard disks freeze near phi ~ 0.70-0.72 (fluid, hexatic, solid): at phi = 0.80 the equilibrium
state of 132 disks is a (defective) solid, so the reference is "hard disks at phi, equilibrated
from a compressed random start", which the caption of Fig. 7 says.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class MCResult:
    r: np.ndarray
    g: np.ndarray
    g_stderr: np.ndarray
    n: int
    phi: float
    box: float
    seed: int
    sweeps_equilibrate: int
    sweeps_sample: int
    sample_every: int
    acceptance: float
    delta: float
    compress_sweeps: int
    min_distance: float
    positions: np.ndarray


def _min_image(d: np.ndarray, box: float) -> np.ndarray:
    return d - box * np.round(d / box)


def min_pair_distance(x: np.ndarray, box: float) -> float:
    d = _min_image(x[:, None, :] - x[None, :, :], box)
    r2 = (d ** 2).sum(-1)
    np.fill_diagonal(r2, np.inf)
    return float(np.sqrt(r2.min()))


def random_insertion(n: int, box: float, rng: np.random.Generator, max_tries: int = 1_000_000) -> np.ndarray:
    x = np.empty((n, 2))
    placed = 0
    tries = 0
    while placed < n:
        tries += 1
        if tries > max_tries:
            raise RuntimeError(f"random insertion of {n} disks in box {box} failed")
        p = rng.uniform(0, box, 2)
        if placed:
            d = _min_image(x[:placed] - p, box)
            if np.min((d ** 2).sum(-1)) < 1.0:
                continue
        x[placed] = p
        placed += 1
    return x


def sweep(x: np.ndarray, box: float, delta: float, rng: np.random.Generator) -> int:
    """One sweep of N single-disk trial moves in random order; returns accepted moves."""
    n = x.shape[0]
    acc = 0
    order = rng.permutation(n)
    steps = rng.uniform(-delta, delta, (n, 2))
    for k, i in enumerate(order):
        p = x[i] + steps[k]
        d = x - p
        d -= box * np.round(d / box)
        r2 = d[:, 0] ** 2 + d[:, 1] ** 2
        r2[i] = np.inf
        if r2.min() >= 1.0:
            x[i] = p - box * np.floor(p / box)
            acc += 1
    return acc


def compress(n: int, phi: float, rng: np.random.Generator, phi_start: float = 0.3,
             max_sweeps: int = 20000) -> tuple[np.ndarray, float, int]:
    """Random start at phi_start, then sweeps + affine shrink until phi; returns x, box, sweeps."""
    box_target = np.sqrt(n * np.pi / 4 / phi)
    box = np.sqrt(n * np.pi / 4 / phi_start)
    x = random_insertion(n, box, rng)
    delta = 0.3
    sweeps = 0
    while box > box_target * (1 + 1e-12):
        acc = sweep(x, box, delta, rng)
        sweeps += 1
        rate = acc / n
        delta *= 1.1 if rate > 0.4 else 0.9
        delta = min(max(delta, 1e-4), box / 4)
        dmin = min_pair_distance(x, box)
        factor = max(1.0 / dmin, box_target / box)  # shrink so the closest pair just touches
        x *= factor
        box *= factor
        if sweeps >= max_sweeps:
            raise RuntimeError(f"compression reached phi = {n * np.pi / 4 / box ** 2:.4f} only")
    return x, box_target, sweeps


def pair_histogram(x: np.ndarray, box: float, edges: np.ndarray) -> np.ndarray:
    iu = np.triu_indices(x.shape[0], 1)
    d = _min_image(x[:, None, :] - x[None, :, :], box)[iu]
    return np.histogram(np.sqrt((d ** 2).sum(-1)), bins=edges)[0]


def run(n: int = 132, phi: float = 0.80, seed: int = 1, sweeps_equilibrate: int = 2000,
        sweeps_sample: int = 10000, sample_every: int = 10, rmax: float = 3.0, bins: int = 120,
        blocks: int = 10) -> MCResult:
    """Compress, equilibrate and sample g(r) (stderr from `blocks` consecutive blocks)."""
    rng = np.random.default_rng(seed)
    x, box, n_compress = compress(n, phi, rng)
    if rmax > box / 2:
        raise ValueError(f"rmax {rmax} beyond half the box {box / 2:.3f}")
    delta = 0.1
    for s in range(sweeps_equilibrate):
        rate = sweep(x, box, delta, rng) / n
        if s < sweeps_equilibrate * 0.8:
            delta *= 1.05 if rate > 0.4 else 0.95
            delta = min(max(delta, 1e-4), box / 4)
    edges = np.linspace(0, rmax, bins + 1)
    centers = 0.5 * (edges[1:] + edges[:-1])
    shell = np.pi * (edges[1:] ** 2 - edges[:-1] ** 2)
    norm = 0.5 * n * (n / box ** 2) * shell  # ideal-gas pair count per shell
    samples = []
    accepted = 0
    for s in range(1, sweeps_sample + 1):
        accepted += sweep(x, box, delta, rng)
        if s % sample_every == 0:
            samples.append(pair_histogram(x, box, edges) / norm)
    samples = np.array(samples)
    g = samples.mean(0)
    nb = min(blocks, len(samples))
    block_means = np.array([b.mean(0) for b in np.array_split(samples, nb)])
    g_err = block_means.std(0, ddof=1) / np.sqrt(nb) if nb > 1 else np.full_like(g, np.nan)
    return MCResult(centers, g, g_err, n, phi, box, seed, sweeps_equilibrate, sweeps_sample,
                    sample_every, accepted / (n * sweeps_sample), delta, n_compress,
                    min_pair_distance(x, box), x.copy())


def contact_value(r: np.ndarray, g: np.ndarray, width: float = 0.12) -> float:
    """g(1+) by a quadratic fit of g over [1, 1 + width], evaluated at r = 1."""
    m = (r > 1.0) & (r < 1.0 + width)
    c = np.polyfit(r[m] - 1.0, g[m], 2)
    return float(c[-1])
