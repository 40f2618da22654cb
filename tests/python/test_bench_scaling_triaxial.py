"""The triaxial scaling benchmark's arithmetic (bench/scaling_triaxial.py): the cost per increment
of the test itself (after the consolidation) and the wall time over the increments the 2-thread run
covered, from the (increment, strain, wall, CPU) records of the runs' log lines. The runs are
`make bench`."""
import os
import sys

import numpy as np
import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(REPO, "bench"))
import scaling_triaxial as st  # noqa: E402


def records(start_wall, start_cpu, per_wall, per_cpu, k_end):
    """Consolidation up to the `increment 0` line, then a constant cost per increment."""
    return [(str(k), 3e-4 * k, start_wall + per_wall * k, start_cpu + per_cpu * k) for k in range(k_end + 1)]


def test_cost_per_increment_leaves_out_the_consolidation():
    prog = records(50.0, 40.0, 2.0, 1.5, 10)
    k, cpu, wall = st.per_increment(prog, wall=50.0 + 20.0, cpu=40.0 + 15.0)
    assert k == 10
    assert cpu == pytest.approx(1.5)
    assert wall == pytest.approx(2.0)
    # A run without its `increment 0` line (killed during the consolidation) has no per-increment cost.
    assert np.isnan(st.per_increment(prog[1:], 70.0, 55.0)[1])


def test_wall_between_the_first_and_kth_increment():
    prog = records(50.0, 40.0, 2.0, 1.5, 10)
    assert st.wall_between(prog, 4) == pytest.approx(8.0)
    assert np.isnan(st.wall_between(prog, 11))


def test_fit_recovers_a_power_law():
    ns = [100, 1000, 10000]
    b, _ = st.fit(ns, [3e-3 * n ** 1.3 for n in ns])
    assert b == pytest.approx(1.3)
