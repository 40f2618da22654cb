"""The ensemble comparison's arithmetic (bench/yade_triaxial_ensemble.py) on synthetic ensembles whose
scatter and offset are known: the scatter is the packings' sample standard deviation, the difference
the offset of the mean curves, and "agrees" is difference <= scatter in both curves. The runs
themselves are `make bench`, not `make test`."""
import os
import sys

import numpy as np
import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(REPO, "bench"))
import yade_triaxial_ensemble as yte  # noqa: E402

X = np.linspace(0.0, 0.1, 201)[1:]
# Four packings whose curves differ by a constant: sample standard deviation 0.04 in q/p, 1e-3 in eps_v.
SHIFTS = np.array([-1.5, -0.5, 0.5, 1.5]) / np.std([-1.5, -0.5, 0.5, 1.5], ddof=1)


def run(ratio, ev, strain=X):
    return dict(curves=dict(strain=np.asarray(strain), ratio=np.asarray(ratio), ev=np.asarray(ev)))


def ensemble(dq=0.0, dv=0.0, grid=X):
    return [run(0.6 + 2 * grid + 0.04 * c + dq + 0 * grid, 0.3 * grid + 1e-3 * c + dv, grid) for c in SHIFTS]


def test_scatter_difference_and_paired_of_offset_ensembles():
    # Ours on another strain grid (exact for these lines): the interpolation must not matter.
    r = yte.compare(ensemble(0.03, -5e-4, np.linspace(0.0, 0.1, 37)), ensemble(), X)
    assert r["ratio_scatter"] == pytest.approx(0.04)
    assert r["ev_scatter"] == pytest.approx(1e-3)
    assert r["ratio_difference"] == pytest.approx(0.03)
    assert r["ratio_mean_difference"] == pytest.approx(0.03)
    assert r["ev_difference"] == pytest.approx(5e-4)
    assert r["ev_mean_difference"] == pytest.approx(-5e-4)
    # The same offset on every packing: paired = offset, and the mean difference is exact.
    assert r["ratio_paired"] == pytest.approx(0.03)
    assert r["ratio_stderr"] == pytest.approx(0.0, abs=1e-12)
    assert r["agrees"]


def test_agreement_needs_both_curves_within_the_scatter():
    assert not yte.compare(ensemble(0.05, 0.0), ensemble(), X)["agrees"]     # q/p off by more than 0.04
    assert not yte.compare(ensemble(0.0, 1.5e-3), ensemble(), X)["agrees"]   # eps_v off by more than 1e-3
    assert yte.compare(ensemble(-0.039, 9e-4), ensemble(), X)["agrees"]


def test_paired_noise_shows_in_the_standard_error_not_in_the_mean():
    # Ours = YADE + a per-packing offset of mean 0: mean curves equal, paired RMS and stderr not 0.
    noise = np.array([0.02, -0.02, 0.02, -0.02])
    ours = [run(r["curves"]["ratio"] + e, r["curves"]["ev"]) for r, e in zip(ensemble(), noise)]
    r = yte.compare(ours, ensemble(), X)
    assert r["ratio_difference"] == pytest.approx(0.0, abs=1e-12)
    assert r["ratio_paired"] == pytest.approx(0.02)
    assert r["ratio_stderr"] == pytest.approx(np.std(noise, ddof=1) / 2)


def test_an_ensemble_needs_the_same_packings_and_at_least_two():
    with pytest.raises(ValueError):
        yte.compare(ensemble()[:3], ensemble(), X)
    with pytest.raises(ValueError):
        yte.compare(ensemble()[:1], ensemble()[:1], X)


def row(setting, yade_setting, cpu, yade_cpu, agrees):
    code = "yade" if setting.startswith("YADE") else "ours"
    return dict(code=code, setting=setting, yade_setting=yade_setting, cpu_s=cpu, yade_cpu_s=yade_cpu, agrees=agrees)


def test_goal_pairing_takes_yades_cheapest_agreeing_setting_then_ours():
    rows = [row("Δε 1e-3", "YADE I = 0.001", 30, 160, False),     # YADE's cheapest agrees with nothing of ours
            row("Δε 3e-4", "YADE I = 0.001", 150, 160, False),
            row("Δε 1e-3", "YADE I = 0.0003", 30, 500, False),
            row("Δε 3e-4", "YADE I = 0.0003", 150, 500, True),
            row("Δε 3e-4 loose", "YADE I = 0.0003", 90, 500, True),
            row("Δε 1e-3", "YADE I = 0.0001", 30, 1500, True)]   # a larger ratio, but not YADE's cheapest
    best = yte.goal_pairing(rows)
    assert (best["setting"], best["yade_setting"]) == ("Δε 3e-4 loose", "YADE I = 0.0003")
    assert yte.goal_pairing([dict(r, agrees=False) for r in rows]) is None


def test_reference_pairing_is_each_codes_cheapest_setting_that_matches_the_reference():
    ref = "ours Δε 1e-4 (reference)"
    rows = [row("ours Δε 1e-3", ref, 30, 400, False),
            row("ours Δε 3e-4", ref, 150, 400, True),
            row("YADE I = 0.001", ref, 160, 400, False),
            row("YADE I = 0.0003", ref, 500, 400, True),
            row("YADE I = 0.0001", ref, 1500, 400, True),
            row(ref, ref, 400, 400, True)]
    ours, yade = yte.reference_pairing(rows)
    assert ours["setting"] == "ours Δε 3e-4" and yade["setting"] == "YADE I = 0.0003"
    # Nothing of ours but the reference agrees with it, and no YADE setting does.
    ours, yade = yte.reference_pairing([dict(r, agrees=r["setting"] == ref) for r in rows])
    assert ours["setting"] == ref and yade is None


def test_our_setting_syntax_is_the_comparison_scripts_own():
    """INC[:TOL[:STRESS_TOL]] with deform's default stress tolerance, tol / 10 (yade_triaxial_compare)."""
    assert yte.ytc.parse_setting("3e-4", 1e-2) == (3e-4, 1e-2, pytest.approx(1e-3))
    assert yte.ytc.parse_setting("1e-3:1e-1", 1e-2) == (1e-3, 1e-1, pytest.approx(1e-2))
    assert yte.ytc.parse_setting("1e-3:1e-2:5e-3", 1e-6) == (1e-3, 1e-2, 5e-3)
    assert yte.ytc.parse_setting("1e-4", 1e-6, 1e-4) == (1e-4, 1e-6, 1e-4)


def test_settings_that_differ_only_in_the_stress_tolerance_have_different_names():
    """Two such settings must not share one name: the runs would be filed under the wrong settings
    (and the reference under another's)."""
    a = yte.setting_label(*yte.ytc.parse_setting("5e-4:1e-1", 1e-2))
    b = yte.setting_label(*yte.ytc.parse_setting("5e-4:1e-1:1e-3", 1e-2))
    assert a == "Δε 0.0005 tol 0.1" and b == "Δε 0.0005 tol 0.1 stress 0.001"
