"""Ensemble aggregation: many realizations of a run onto one strain grid, then mean and spread.

`stack_runs` interpolates each realization's observables onto a common strain grid (linear, no
extrapolation: a realization that stopped early is NaN beyond its last strain) and stacks them
along `realization`.  `summarize` reduces that dimension to mean, standard deviation (ddof=1),
standard error of the mean and count, ignoring NaN, and optionally leaving out realizations
(`keep`; `left_out` decides which: flagged ones, unless that would empty a case).  `combine_cases`
puts several parameter cases (mu, lambda, phi0, N, ...) on their own dimensions, giving one Dataset
per study.
"""
from __future__ import annotations

from typing import Iterable, Mapping, Sequence

import numpy as np
import xarray as xr


def _interp_rows(x: np.ndarray, y: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Interpolate y[row, ...] given at x[row] onto grid; NaN outside [x.min, x.max]."""
    order = np.argsort(x, kind="stable")
    x = x[order]
    y = y[order]
    # drop repeated x (a cut increment can repeat a strain): keep the last sample
    keep = np.ones(x.size, dtype=bool)
    keep[:-1] = np.diff(x) > 0
    x, y = x[keep], y[keep]
    flat = y.reshape(y.shape[0], -1).astype(float)
    out = np.full((grid.size, flat.shape[1]), np.nan)
    if x.size == 0:
        return out.reshape((grid.size,) + y.shape[1:])
    inside = (grid >= x[0] - 1e-12) & (grid <= x[-1] + 1e-12)
    for c in range(flat.shape[1]):
        if x.size == 1:
            out[inside, c] = flat[0, c]
        else:
            out[inside, c] = np.interp(grid[inside], x, flat[:, c])
    return out.reshape((grid.size,) + y.shape[1:])


def stack_runs(runs: Sequence[xr.Dataset], x: str = "strain", grid: np.ndarray | None = None,
               variables: Iterable[str] | None = None, n_grid: int = 101) -> xr.Dataset:
    """Stack realizations (Datasets over `row` with a variable or coordinate `x`) onto a grid.

    The grid defaults to n_grid points from the smallest first |strain| to the largest final
    |strain|, so a realization that stopped early shows up as a smaller count `n` at large
    strain instead of truncating the whole ensemble.
    """
    if not runs:
        raise ValueError("stack_runs: no realizations")
    xs = [np.abs(np.asarray(r[x].values, dtype=float)) for r in runs]
    if grid is None:
        lo = min(float(v.min()) for v in xs)
        hi = max(float(v.max()) for v in xs)
        grid = np.linspace(lo, hi, n_grid)
    grid = np.asarray(grid, dtype=float)
    if variables is None:
        common = set(runs[0].data_vars)
        for r in runs[1:]:
            common &= set(r.data_vars)
        variables = sorted(v for v in common if v != x and runs[0][v].dims[:1] == ("row",))
    out = {}
    for v in variables:
        rows = []
        for r, xv in zip(runs, xs):
            rows.append(_interp_rows(xv, np.asarray(r[v].values), grid))
        dims = ("realization", x) + runs[0][v].dims[1:]
        out[v] = (dims, np.stack(rows))
    coords = {x: grid, "realization": np.arange(len(runs))}
    for c in ("axis", "axis2"):
        if c in runs[0].coords:
            coords[c] = runs[0].coords[c].values
    return xr.Dataset(out, coords=coords)


def left_out(flagged: Sequence[bool]) -> np.ndarray:
    """Which realizations of one case to leave out of its statistics: the flagged ones (e.g.
    crystallized starts), unless every one is flagged. Then all are kept: a case drawn from
    atypical states says so in its caption, which NaN means would not."""
    f = np.asarray(flagged, dtype=bool)
    return f if not f.all() else np.zeros_like(f)


def summarize(ds: xr.Dataset, dim: str = "realization", keep: xr.DataArray | None = None) -> xr.Dataset:
    """<v>_mean, <v>_std (ddof 1), <v>_sem, <v>_min, <v>_max and n (count) over `dim`; with `keep`
    (boolean over dim and any case dims) only over the realizations where it is True."""
    out = {}
    for v, da in ds.data_vars.items():
        if dim not in da.dims or da.dtype.kind not in "fiu":
            continue
        da = da.astype(float)
        if keep is not None:
            da = da.where(keep.astype(bool))
        n = da.notnull().sum(dim)
        mean = da.mean(dim, skipna=True)
        std = da.std(dim, ddof=1, skipna=True).where(n > 1)
        out[f"{v}_mean"] = mean
        out[f"{v}_std"] = std
        out[f"{v}_sem"] = std / np.sqrt(n.where(n > 0))
        out[f"{v}_min"] = da.min(dim, skipna=True)
        out[f"{v}_max"] = da.max(dim, skipna=True)
        out[f"{v}_n"] = n
    return xr.Dataset(out, attrs=ds.attrs)


def with_summary(ds: xr.Dataset, dim: str = "realization", keep: xr.DataArray | None = None) -> xr.Dataset:
    """The stacked data (every realization) plus its summary variables (only those in `keep`) in
    one Dataset (what results/<profile>/data/*.nc hold)."""
    return xr.merge([ds, summarize(ds, dim, keep)], combine_attrs="override")


def combine_cases(cases: Mapping[tuple, xr.Dataset], names: Sequence[str]) -> xr.Dataset:
    """Datasets keyed by parameter tuples (one value per name) → one Dataset with those dims.

    Realization counts may differ between cases (padded with NaN)."""
    keys = list(cases)
    pieces = []
    for k in keys:
        d = cases[k]
        for name, val in zip(names, k):
            d = d.expand_dims({name: [val]})
        pieces.append(d)
    return xr.combine_by_coords(pieces, combine_attrs="drop_conflicts", join="outer")
