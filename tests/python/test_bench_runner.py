"""The benchmarks' runner (bench/deform_tradeoff.py `sh`) and the 10^4-sphere bench's arithmetic
(bench/large_triaxial.py). Runs go on two at a time in bench/adaptive_increments.py and
bench/large_triaxial.py, so each run's CPU time must be its own child's alone. The runs themselves
are `make bench`."""
import os
import sys
import threading
import time

import numpy as np
import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(REPO, "bench"))
from deform_tradeoff import sh  # noqa: E402
import large_triaxial as lt  # noqa: E402

BUSY = [sys.executable, "-c", "import time\nt = time.process_time()\nwhile time.process_time() - t < 0.6: pass"]
IDLE = [sys.executable, "-c", "import time; time.sleep(1.5)"]


def test_a_run_beside_a_busy_one_counts_its_own_cpu_alone():
    # The idle run starts first and ends last: the busy one ends within its window. Counted as the
    # difference of RUSAGE_CHILDREN, the idle run would carry the busy one's 0.6 s.
    out = {}
    idle = threading.Thread(target=lambda: out.setdefault("idle", sh(IDLE)))
    idle.start()
    time.sleep(0.1)
    out["busy"] = sh(BUSY)
    idle.join()
    _, wall_idle, cpu_idle = out["idle"]
    _, _, cpu_busy = out["busy"]
    assert wall_idle >= 1.5
    assert cpu_idle < 0.3
    assert cpu_busy >= 0.6


def test_exit_code_and_output_of_the_child():
    p, _, _ = sh(["/bin/sh", "-c", "echo out; echo err >&2; exit 3"])
    assert p.returncode == 3
    assert p.stdout == "out\n"
    assert p.stderr == "err\n"


def test_cpu_cap_stops_a_runaway_child():
    # (No core file from its SIGXCPU in the working directory.)
    spin = [sys.executable, "-c", "import resource\nresource.setrlimit(resource.RLIMIT_CORE, (0, 0))\nwhile True: pass"]
    p, _, cpu = sh(spin, cpu_cap=1)
    assert p.returncode != 0
    assert cpu == pytest.approx(1.0, abs=0.5)


def curve(q, z, ev=0.0, samples=101):
    s = np.linspace(0.0, 0.05, samples)
    return dict(strain=s, stress_ratio=q(s), coordination=z(s), volumetric_strain=np.full_like(s, ev))


def test_differences_of_a_curve_shifted_by_a_constant():
    x = np.linspace(0.05 / 200, 0.05, 200)
    a = curve(lambda s: 1.0 - np.exp(-s / 1e-3), lambda s: 4.0 + 0 * s)
    b = curve(lambda s: 0.97 - np.exp(-s / 1e-3), lambda s: 4.1 + 0 * s, ev=1e-3)
    d = lt.differences(a, b, x)
    assert d["rms_ratio"] == pytest.approx(0.03)
    assert d["rms_z"] == pytest.approx(0.1)
    assert d["rms_ev"] == pytest.approx(1e-3)
    assert lt.differences(a, a, x) == {"rms_ratio": 0.0, "rms_ev": 0.0, "rms_z": 0.0}


def test_bias_is_against_the_mean_of_the_reference_paths_and_keeps_its_sign():
    x = np.linspace(0.05 / 200, 0.05, 200)
    a = curve(lambda s: 1.0 + 0 * s, lambda s: 4.0 + 0 * s)
    # Two reference paths that drift apart as +-0.02 sin: their mean is 0.99 and 4.05 throughout.
    r1 = curve(lambda s: 0.99 + 0.02 * np.sin(400 * s), lambda s: 4.05 - 0.02 * np.sin(400 * s))
    r2 = curve(lambda s: 0.99 - 0.02 * np.sin(400 * s), lambda s: 4.05 + 0.02 * np.sin(400 * s))
    b = lt.biases(a, (r1, r2), x)
    assert b["bias_ratio"] == pytest.approx(0.01)  # a above the references: positive
    assert b["bias_z"] == pytest.approx(-0.05)
    assert b["bias_ratio_early"] == pytest.approx(0.01)
    assert b["bias_ev"] == pytest.approx(0.0)
    # Over the first 1 % alone: a curve off only there has its whole bias in the early figure
    # (sampled finely enough that no point of x falls on the interpolated step).
    c = curve(lambda s: 0.99 + 0.1 * (s <= lt.EARLY), lambda s: 4.05 + 0 * s, samples=10001)
    e = lt.biases(c, (r1, r2), x)
    assert e["bias_ratio_early"] == pytest.approx(0.1)
    assert e["bias_ratio"] == pytest.approx(0.1 * np.mean(x <= lt.EARLY))
