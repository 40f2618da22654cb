"""Ensemble aggregation on synthetic realizations with known mean and spread."""
import numpy as np
import pytest
import xarray as xr

from granular_analysis import ensemble


def realization(x, y, **extra):
    data = {"strain": (("row",), x), "y": (("row",), y)}
    data.update({k: (("row",) + tuple(f"d{i}" for i in range(np.ndim(v) - 1)), v) for k, v in extra.items()})
    return xr.Dataset(data)


def test_mean_std_sem_known():
    x = np.linspace(0, 0.2, 21)
    offsets = np.array([-1.0, 0.0, 1.0, 2.0])  # mean 0.5, s.d. (ddof 1) = sqrt(5/3)
    runs = [realization(x, 3 * x + o) for o in offsets]
    st = ensemble.stack_runs(runs, grid=x)
    s = ensemble.summarize(st)
    np.testing.assert_allclose(s["y_mean"], 3 * x + 0.5)
    np.testing.assert_allclose(s["y_std"], np.sqrt(5 / 3))
    np.testing.assert_allclose(s["y_sem"], np.sqrt(5 / 3) / 2)
    np.testing.assert_allclose(s["y_min"], 3 * x - 1)
    assert int(s["y_n"].min()) == 4


def test_interpolation_onto_common_grid_and_early_stop():
    # different (adaptive) strain points, linear data -> exact interpolation; one run stops early
    a = realization(np.array([0, 0.05, 0.2]), np.array([0, 0.05, 0.2]) * 2)
    b = realization(np.array([0, 0.01, 0.02, 0.1]), np.array([0, 0.01, 0.02, 0.1]) * 2 + 1)
    grid = np.linspace(0, 0.2, 5)
    st = ensemble.stack_runs([a, b], grid=grid)
    np.testing.assert_allclose(st["y"].values[0], 2 * grid)
    assert np.isnan(st["y"].values[1, -1]) and np.isfinite(st["y"].values[1, 2])
    s = ensemble.summarize(st)
    assert list(s["y_n"].values) == [2, 2, 2, 1, 1]
    assert s["y_mean"].values[-1] == pytest.approx(0.4)
    assert np.isnan(s["y_std"].values[-1])  # one realization: no spread


def test_negative_strain_and_tensors():
    x = -np.linspace(0, 0.1, 6)  # compression written negative
    t = np.tile(np.eye(3), (6, 1, 1)) * (1 + np.abs(x))[:, None, None]
    st = ensemble.stack_runs([realization(x, x, T=t), realization(x, x, T=2 * t)], grid=np.abs(x))
    assert st["T"].dims == ("realization", "strain", "d0", "d1")
    s = ensemble.summarize(st)
    np.testing.assert_allclose(s["T_mean"].values[:, 2, 2], 1.5 * (1 + np.abs(x)))


def test_combine_cases():
    x = np.linspace(0, 0.1, 3)
    cases = {}
    for mu in (0.0, 0.3):
        for disp in ("mono", "poly"):
            n = 2 if disp == "mono" else 3
            cases[(disp, mu)] = ensemble.stack_runs([realization(x, x + mu + k) for k in range(n)], grid=x)
    ds = ensemble.with_summary(ensemble.combine_cases(cases, ["dispersity", "mu"]))
    assert ds.sizes["dispersity"] == 2 and ds.sizes["mu"] == 2 and ds.sizes["realization"] == 3
    np.testing.assert_allclose(ds["y_mean"].sel(dispersity="poly", mu=0.3), x + 0.3 + 1)
    np.testing.assert_allclose(ds["y_mean"].sel(dispersity="mono", mu=0.0), x + 0.5)
    assert int(ds["y_n"].sel(dispersity="mono", mu=0.0).max()) == 2


def test_left_out_never_empties_a_case():
    assert list(ensemble.left_out([False, True, False])) == [False, True, False]
    assert list(ensemble.left_out([True, True])) == [False, False]  # all crystallized: all kept
    assert list(ensemble.left_out([False, False])) == [False, False]


def test_summary_over_kept_realizations_only():
    # mu 0: realization 2 (a crystal) is left out of mean, std, n; mu 0.3 keeps both. The stacked
    # data keep every realization.
    x = np.linspace(0, 0.1, 3)
    cases = {(0.0,): ensemble.stack_runs([realization(x, x), realization(x, x + 1), realization(x, x + 10)], grid=x),
             (0.3,): ensemble.stack_runs([realization(x, x + 2), realization(x, x + 4)], grid=x)}
    ds = ensemble.combine_cases(cases, ["mu"])
    keep = xr.DataArray([[True, True, False], [True, True, True]], dims=("mu", "realization"),
                        coords={"mu": ds["mu"], "realization": ds["realization"]})
    s = ensemble.with_summary(ds, keep=keep)
    np.testing.assert_allclose(s["y_mean"].sel(mu=0.0), x + 0.5)
    np.testing.assert_allclose(s["y_std"].sel(mu=0.0), np.sqrt(0.5))
    assert int(s["y_n"].sel(mu=0.0).max()) == 2 and int(s["y_n"].sel(mu=0.3).max()) == 2
    np.testing.assert_allclose(s["y_max"].sel(mu=0.0), x + 1)
    np.testing.assert_allclose(s["y"].sel(mu=0.0, realization=2), x + 10)  # still in the data
