"""compact --stop-at-jamming: the compaction "to a pressure" (issue 7's YADE comparison job).

Frictionless, so it does not need the frictional engine (not a `physics` test)."""
import json

import h5py
import pytest

from conftest import run


def attrs(path):
    with h5py.File(path, "r") as f:
        p = {k: (v.decode() if isinstance(v, bytes) else str(v)) for k, v in f["parameters"].attrs.items()}
        prov = {k: (v.decode() if isinstance(v, bytes) else str(v)) for k, v in f["parameters/provenance"].attrs.items()}
    return p, prov


def test_stop_at_jamming_writes_the_jammed_state_at_p(tmp):
    run("pack", "--dim", "3", "--n", "50", "--phi", "0.30", "--seed", "3", "--out", tmp / "loose.h5")
    # --phi above any jamming density only caps the approach: the result is the state balanced at P.
    run("compact", tmp / "loose.h5", "--phi", "0.70", "--stop-at-jamming", "--pressure", "4e-5", "--threads", "1",
        "--out", tmp / "dense.h5")
    p, prov = attrs(tmp / "dense.h5")
    assert p["jammed"] == "1" and p["converged"] == "1"
    assert p["cycles"] == "0"
    assert float(p["pressure_carried"]) == pytest.approx(4e-5, rel=1e-5)
    assert 0.55 < float(p["solid_fraction"]) < 0.66
    assert float(p["coordination_nonrattler"]) >= 5.5  # frictionless: isostatic Z = 6 (+ finite-size excess)
    # the approach relaxes (FIRE steps), so does the barostat that takes the jammed packing to P;
    # Newton only checks the balance (0 iterations here; a failed relaxation would leave it many)
    assert int(p["increments"]) > 0 and int(p["relaxation_steps"]) >= int(p["increments"])
    assert 0 <= int(p["iterations"]) < 10
    assert 0 <= float(p["solver_seconds"]) <= float(p["seconds"])
    assert json.loads(prov["options"])["stop_at_jamming"] is True


def test_without_stop_at_jamming_a_target_above_jamming_fails(tmp):
    run("pack", "--dim", "3", "--n", "50", "--phi", "0.30", "--seed", "3", "--out", tmp / "loose.h5")
    r = run("compact", tmp / "loose.h5", "--phi", "0.70", "--cycles", "0", "--pressure", "4e-5", "--threads", "1",
            "--out", tmp / "dense.h5", check=False)
    assert r.returncode == 1 and "not reached" in r.stderr
    assert not (tmp / "dense.h5").exists()


def test_an_unconverged_final_equilibrium_is_written_flagged_and_exits_1(tmp):
    """Issue 8: a sweep must not take an unbalanced packing for a result, and the hours spent on it
    are not thrown away. A tolerance below round-off (1e-16 of the mean force) cannot be met."""
    run("pack", "--dim", "3", "--n", "48", "--phi", "0.30", "--seed", "1", "--out", tmp / "loose.h5")
    r = run("compact", tmp / "loose.h5", "--phi", "0.70", "--stop-at-jamming", "--tolerance", "1e-16", "--threads", "1",
            "--out", tmp / "dense.h5", check=False)
    assert r.returncode == 1
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("compact: ") and "did not converge" in last and "dense.h5" in last
    p, _ = attrs(tmp / "dense.h5")
    assert p["converged"] == "0" and p["status"].startswith("failed: ")
    # the state itself is still the jammed packing at P (only the 1e-16 balance was missed)
    assert p["jammed"] == "1"
    assert float(p["pressure_carried"]) == pytest.approx(4e-5, rel=1e-3)
    # at a reachable tolerance the same job succeeds and says so
    run("compact", tmp / "loose.h5", "--phi", "0.70", "--stop-at-jamming", "--threads", "1", "--out", tmp / "ok.h5")
    p, _ = attrs(tmp / "ok.h5")
    assert p["converged"] == "1" and p["status"] == "done"
