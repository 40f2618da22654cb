"""The triaxial YADE comparison's arithmetic (bench/yade_triaxial_compare.py): the curve errors on
synthetic curves with a known offset, and the choice of our cheapest run at equal or better accuracy
(the speed ratio of docs/performance.md). The runs themselves are `make bench`, not `make test`."""
import os
import sys

import numpy as np
import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(REPO, "bench"))
import yade_triaxial_compare as ytc  # noqa: E402


def run(code, cpu, strain, ratio, ev):
    return dict(code=code, cpu_s=cpu, curves=dict(strain=np.asarray(strain), ratio=np.asarray(ratio),
                                                  ev=np.asarray(ev)))


def test_errors_of_a_constant_offset_and_of_a_sampled_line():
    x = np.linspace(0.0, 0.1, 201)
    ref = run("ours", 10, x, 0.9 + 0 * x, 0.5 * x)
    # Offset 0.05 in q/p everywhere, eps_v sampled on another grid (exact for a line).
    other = run("yade", 1, np.linspace(0, 0.1, 37), 0.95 + 0 * np.linspace(0, 0.1, 37), 0.5 * np.linspace(0, 0.1, 37))
    e = ytc.errors(other, ref, x)
    assert e["err_ratio_rms"] == pytest.approx(0.05)
    assert e["err_ratio_max"] == pytest.approx(0.05)
    assert e["ratio_mean_diff"] == pytest.approx(0.05)
    assert e["err_ev_rms"] == pytest.approx(0.0, abs=1e-15)
    # A sine of amplitude a has RMS a / sqrt(2) and mean 0 over whole periods.
    wav = run("yade", 1, x, 0.9 + 0.1 * np.sin(2 * np.pi * x / 0.05), 0.5 * x)
    e = ytc.errors(wav, ref, x)
    assert e["err_ratio_rms"] == pytest.approx(0.1 / np.sqrt(2), rel=1e-2)
    assert e["ratio_mean_diff"] == pytest.approx(0.0, abs=1e-12)


def test_cheapest_run_at_equal_or_better_accuracy():
    runs = [dict(code="ours", cpu_s=3000, err_ratio_rms=0.0, err_ev_rms=0.0),    # reference
            dict(code="ours", cpu_s=1200, err_ratio_rms=0.05, err_ev_rms=9e-4),
            dict(code="ours", cpu_s=400, err_ratio_rms=0.13, err_ev_rms=1e-3),
            dict(code="ours", cpu_s=300, err_ratio_rms=0.05, err_ev_rms=5e-3)]    # cheap but bad in eps_v
    yade = dict(code="yade", cpu_s=50, err_ratio_rms=0.09, err_ev_rms=1e-3)
    assert ytc.cheapest_as_accurate(yade, runs + [yade])["cpu_s"] == 1200
    # Nothing of ours but the reference is as good: the reference is the answer.
    better = dict(code="yade", cpu_s=50, err_ratio_rms=0.01, err_ev_rms=1e-4)
    assert ytc.cheapest_as_accurate(better, runs)["cpu_s"] == 3000


def test_stress_tolerance_rule_is_deforms():
    """The script names and labels runs by deform's default stress tolerance, max(1e-6, tol / 10)
    (tests/tools/test_deform.py checks deform's own: 1e-3 at tolerance 1e-2, 1e-6 at 1e-6)."""
    assert ytc.default_stress_tolerance(1e-2) == pytest.approx(1e-3)
    assert ytc.default_stress_tolerance(1e-6) == pytest.approx(1e-6)
    assert ytc.default_stress_tolerance(1e-8) == pytest.approx(1e-6)
