"""The C++ benchmark programs behind `make bench` run to a clean exit on small inputs, and every
bench script's --help prints.

`make bench` itself is not part of `make test`; this only checks the programs end as they should.
Both once fell off the end of `int run()`, which GCC at -O3 compiled into a second destruction of
their workspace: every row was printed, then "double free or corruption" and SIGABRT, so a
benchmark script under `set -e` stopped after its first table. The build now refuses that
(-Werror=return-type); these tests keep the programs' own exits honest."""
import csv
import io
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from conftest import run


@pytest.fixture(scope="module")
def jammed(tmp_path_factory):
    d = tmp_path_factory.mktemp("bench")
    run("pack", "--dim", "3", "--n", "60", "--phi", "0.30", "--seed", "2", "--out", d / "loose.h5")
    run("compact", d / "loose.h5", "--phi", "0.70", "--stop-at-jamming", "--pressure", "4e-5", "--threads", "1",
        "--out", d / "jammed.h5")
    return d / "jammed.h5"


def rows(text):
    return list(csv.DictReader(io.StringIO(text)))


def test_bench_threads_times_every_stage_at_every_thread_count_and_exits_0(jammed):
    p = run("bench_threads", jammed, "--tile", "2", "--threads", "1,2", "--steps", "5")
    r = rows(p.stdout)
    assert [(x["stage"], x["threads"]) for x in r] == [("fire_step", "1"), ("assemble_K", "1"),
                                                        ("fire_step", "2"), ("assemble_K", "2")]
    assert all(x["n"] == str(8 * 60) for x in r)  # tiled 2 x 2 x 2
    assert all(float(x["per_call_us"]) > 0 for x in r)


def test_bench_solvers_solves_with_each_solver_and_exits_0(jammed):
    # The iteration cap comes from a timed probe: a budget far above what this 180-unknown system needs
    # (Southwell relaxation: ~4 M relaxations, ~4 s) keeps a loaded machine from cutting it short.
    p = run("bench_solvers", jammed, "--tile", "1", "--budget", "60", "--solvers", "cholmod,cg,relaxation")
    r = rows(p.stdout)
    assert {x["solver"] for x in r} == {"cholmod", "cg", "relaxation"}
    # every solver reaches the direct solution's energy norm within the iterative tolerance
    assert all(x["ok"] == "1" for x in r), p.stdout


def test_bench_transport_times_every_kernel_and_exits_0():
    p = run("bench_transport", "--conduction-n", "300", "--rdf-n", "3000", "--rmax", "2,3")
    r = rows(p.stdout)
    assert [(x["kernel"], x["solver"], x["rmax"]) for x in r] == [
        ("conduction", "ldlt", ""), ("conduction", "cg", ""), ("rdf", "", "2.0"), ("rdf", "", "3.0")]
    assert all(float(x["cpu_s"]) >= 0 for x in r)
    for x in r[:2]:  # the same network: the exact conductivity never exceeds the mean field
        assert int(x["contacts"]) > 300 and float(x["exact_zz"]) <= float(x["meanfield_zz"])
    assert float(r[0]["exact_zz"]) == pytest.approx(float(r[1]["exact_zz"]), rel=1e-6)
    assert 0 < float(r[2]["pairs"]) < float(r[3]["pairs"])


def test_bench_transport_refuses_a_bad_option():
    p = run("bench_transport", "--conduction-n", "x", check=False)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "--conduction-n x" in p.stderr


def test_bench_increment_error_compares_one_increment_with_a_fine_path_and_exits_0(jammed):
    header = run("bench_increment_error", "--header").stdout.strip().split(",")
    p = run("bench_increment_error", jammed, "--strains", "2e-4", "--increments", "1e-4,2e-4", "--base", "1e-4")
    r = list(csv.DictReader(io.StringIO(",".join(header) + "\n" + p.stdout)))
    assert [float(x["h"]) for x in r] == [1e-4, 2e-4]
    assert [int(x["truth_increments"]) for x in r] == [4, 8]
    for x in r:
        for k in ("err_ratio", "turnover", "nonaffine_overlap", "dstress"):
            assert float(x[k]) >= 0 and np.isfinite(float(x[k])), k
    assert run("bench_increment_error", jammed, "--bogus", check=False).returncode == 2


BENCH_SCRIPTS = sorted(p for p in (pathlib.Path(__file__).resolve().parents[2] / "bench").glob("*.py")
                       if "argparse" in p.read_text())


@pytest.mark.parametrize("script", BENCH_SCRIPTS, ids=lambda p: p.name)
def test_bench_script_help_prints_and_exits_0(script):
    # argparse formats help strings with %: a bare "3 %" made --help raise instead of print.
    out = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-500:]
    assert "usage" in out.stdout.lower()
