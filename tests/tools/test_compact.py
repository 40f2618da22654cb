"""compact --stop-at-jamming: the compaction "to a pressure" (the job of the YADE comparison).

Frictionless, so it does not need the frictional engine (not a `physics` test)."""
import json
import os
import signal
import subprocess

import h5py
import numpy as np
import pytest

from conftest import run, tool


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
    assert json.loads(prov["options"])["command_line_options"]["stop-at-jamming"] is True


def test_without_phi_compact_jams_at_p_as_stop_at_jamming_does(tmp):
    """No --phi: compressed to jamming at P and written there; the same state, bit for bit, as the
    older spelling --phi CAP --stop-at-jamming with the cap at close packing."""
    run("pack", "--dim", "3", "--n", "50", "--phi", "0.30", "--seed", "3", "--out", tmp / "loose.h5")
    common = ["--pressure", "4e-5", "--threads", "1", "--log-level", "warn"]
    run("compact", tmp / "loose.h5", *common, "--out", tmp / "a.h5")
    run("compact", tmp / "loose.h5", "--phi", str(np.pi / np.sqrt(18.0)), "--stop-at-jamming", *common,
        "--out", tmp / "b.h5")
    p, _ = attrs(tmp / "a.h5")
    assert p["jammed"] == "1" and p["status"] == "done"
    assert float(p["pressure_carried"]) == pytest.approx(4e-5, rel=1e-5)
    with h5py.File(tmp / "a.h5") as fa, h5py.File(tmp / "b.h5") as fb:
        assert np.array_equal(fa["particles/trajectory/position/value"][()], fb["particles/trajectory/position/value"][()])


def test_a_target_below_jamming_says_not_jammed_and_strict_exits_1(tmp):
    """--phi below jamming: the packing carries (almost) no pressure; stderr and the file's status say
    so, and --strict makes it a failure (the state is still written)."""
    run("pack", "--dim", "3", "--n", "50", "--phi", "0.30", "--seed", "3", "--out", tmp / "loose.h5")
    common = ["--phi", "0.45", "--pressure", "4e-5", "--threads", "1"]
    r = run("compact", tmp / "loose.h5", *common, "--out", tmp / "a.h5")
    assert "not jammed" in r.stderr
    p, _ = attrs(tmp / "a.h5")
    assert p["jammed"] == "0" and p["status"].startswith("done: not jammed")
    r = run("compact", tmp / "loose.h5", *common, "--strict", "--out", tmp / "b.h5", check=False)
    assert r.returncode == 1 and "not jammed" in r.stderr
    p, _ = attrs(tmp / "b.h5")
    assert p["status"].startswith("failed: not jammed")


def test_progress_lines_when_stderr_is_a_file(tmp):
    """Off a terminal, a long run writes a progress line every --progress-every seconds, within its
    increments too (the engine's heartbeat), naming the stage, the increments and the rate."""
    run("pack", "--dim", "3", "--n", "400", "--phi", "0.30", "--seed", "3", "--out", tmp / "loose.h5")
    r = run("compact", tmp / "loose.h5", "--threads", "1", "--progress-every", "0.2", "--out", tmp / "dense.h5")
    lines = [l for l in r.stderr.splitlines() if l.startswith("compact: compact phi ")]
    assert len(lines) >= 3, r.stderr
    assert any("approach, p/P" in l for l in lines) and all(" increments, " in l for l in lines)
    r = run("deform", tmp / "dense.h5", "--strain", "0.02", "--mu", "0.5", "--threads", "1", "--progress-every", "0.2",
            "--out", tmp / "run.h5")
    lines = [l for l in r.stderr.splitlines() if l.startswith("deform: deform triaxial strain ")]
    assert len(lines) >= 3, r.stderr
    assert all(" of 0.02 (" in l and " increments, " in l and " left" in l for l in lines)


def test_without_stop_at_jamming_a_target_above_jamming_fails(tmp):
    run("pack", "--dim", "3", "--n", "50", "--phi", "0.30", "--seed", "3", "--out", tmp / "loose.h5")
    r = run("compact", tmp / "loose.h5", "--phi", "0.70", "--cycles", "0", "--pressure", "4e-5", "--threads", "1",
            "--out", tmp / "dense.h5", check=False)
    assert r.returncode == 1 and "not reached" in r.stderr
    assert not (tmp / "dense.h5").exists()


def test_an_unconverged_final_equilibrium_is_written_flagged_and_exits_1(tmp):
    """A sweep must not take an unbalanced packing for a result, and the hours spent on it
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


# --- Checkpoints and --resume (a 10^5-sphere compaction takes hours) ------------------------------

def kill_after_checkpoints(args, out, count, phase=""):
    """Start compact --resume and SIGKILL it right after its `count`-th checkpoint line (in
    `phase`, if given). Returns True if it was killed (False: it ended first)."""
    p = subprocess.Popen([tool("compact"), *map(str, args), "--out", str(out), "--resume"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    seen = 0
    for line in p.stderr:
        if line.startswith("compact: checkpoint in phase " + phase):
            seen += 1
            if seen == count:
                os.kill(p.pid, signal.SIGKILL)
                break
    p.wait()
    p.stderr.close()
    return p.returncode == -signal.SIGKILL


def same_result(ref, got):
    with h5py.File(ref) as a, h5py.File(got) as b:
        for ds in ["particles/trajectory/position/value", "particles/trajectory/box/edges/value",
                   "connectivity/contacts/normal_force", "connectivity/contacts/i", "connectivity/contacts/j"]:
            assert np.array_equal(a[ds][()], b[ds][()]), ds
        for name in a["observables"]:
            for k in ("step", "value"):
                assert np.array_equal(a["observables"][name][k][()], b["observables"][name][k][()]), (name, k)
        pa, pb = dict(a["parameters"].attrs), dict(b["parameters"].attrs)
        for k in set(pa) | set(pb):
            if k in ("seconds", "solver_seconds", "resume_count", "resume_command_lines"):
                continue
            assert pa.get(k) == pb.get(k), k
        assert int(a.attrs["complete"]) == 1 and int(b.attrs["complete"]) == 1
        return int(pb["resume_count"])


def test_sigkill_and_resume_give_the_uninterrupted_result(tmp, monkeypatch):
    """Killed at random moments and resumed each time, a compaction with checkpoints ends in the
    uninterrupted run's state bit for bit. The working order is re-chosen at every checkpoint, so
    it is switched on here for 200 spheres (--spatial-order-from) to be part of what is checked."""
    run("pack", "--dim", "3", "--n", "200", "--phi", "0.30", "--seed", "1", "--out", tmp / "loose.h5")
    args = [tmp / "loose.h5", "--phi", "0.70", "--stop-at-jamming", "--threads", "1", "--checkpoint-every", "300",
            "--spatial-order-from", "100"]
    run("compact", *args, "--out", tmp / "ref.h5")
    out = tmp / "killed.h5"
    kills = 0
    # checkpoints to pass before each kill: in the approach within a relaxation (the checkpoint then
    # also holds the state before the compression, which an overshoot goes back to), then anywhere
    for count, phase in ((1, "approach (within"), (3, "approach (within"), (2, ""), (5, ""), (3, "final")):
        if not kill_after_checkpoints(args, out, count, phase):
            break
        kills += 1
        # at any moment the output path holds the last checkpoint, a complete readable file
        with h5py.File(out) as f:
            assert int(f.attrs["complete"]) == 0
            assert f["parameters"].attrs["status"].startswith("checkpoint (phase ")
            within = int(f["parameters"].attrs["checkpoint_relax_steps"]) > 0
            assert f["particles/trajectory/position/value"].shape[0] == (2 if within else 1)
            if phase.startswith("approach (within"):
                assert within
    assert kills >= 4
    r = run("compact", *args, "--out", out, "--resume")
    assert not list(tmp.glob(".killed.h5.tmp.*"))
    assert same_result(tmp / "ref.h5", out) >= kills
    # the checkpointed run is a jammed state at P like any other (the chunks restart FIRE from rest
    # and the order is re-chosen, so its path is another one than without checkpoints: docs/engine.md)
    p, _ = attrs(tmp / "ref.h5")
    assert p["converged"] == "1" and p["jammed"] == "1"
    assert float(p["pressure_carried"]) == pytest.approx(4e-5, rel=1e-5)
    assert float(p["coordination_nonrattler"]) >= 5.5
    assert 0.60 < float(p["solid_fraction"]) < 0.66


def test_a_resumed_shear_cycle_compaction_repeats_the_uninterrupted_one(tmp):
    """The other path: jammed at P, then shear cycles (Newton increments) until the target."""
    run("pack", "--dim", "3", "--n", "60", "--phi", "0.30", "--seed", "2", "--out", tmp / "loose.h5")
    args = [tmp / "loose.h5", "--phi", "0.634", "--threads", "1", "--checkpoint-every", "1000"]
    run("compact", *args, "--out", tmp / "ref.h5")
    p, _ = attrs(tmp / "ref.h5")
    assert int(p["cycles"]) >= 2
    out = tmp / "killed.h5"
    assert kill_after_checkpoints(args, out, 2, phase="cycles")
    with h5py.File(out) as f:
        assert f["parameters"].attrs["checkpoint_phase"] == "cycles"
    run("compact", *args, "--out", out, "--resume")
    assert same_result(tmp / "ref.h5", out) == 1


def test_resume_refuses_other_options_and_leaves_a_complete_file_alone(tmp):
    run("pack", "--dim", "3", "--n", "100", "--phi", "0.30", "--seed", "4", "--out", tmp / "loose.h5")
    args = [tmp / "loose.h5", "--phi", "0.70", "--stop-at-jamming", "--threads", "1", "--checkpoint-every", "500"]
    out = tmp / "dense.h5"
    assert kill_after_checkpoints(args, out, 2)
    before = out.read_bytes()
    # another pressure is another run: refused, naming the options, and the checkpoint is kept
    r = run("compact", *args, "--pressure", "1e-4", "--out", out, "--resume", check=False)
    assert r.returncode == 2 and "options differ" in r.stderr and "pressure" in r.stderr
    assert out.read_bytes() == before
    # without --resume an existing checkpoint is not overwritten either
    r = run("compact", *args, "--out", out, check=False)
    assert r.returncode != 0 and out.read_bytes() == before
    # --threads may change
    run("compact", *args[:-4], "--threads", "2", *args[-2:], "--out", out, "--resume")
    p, _ = attrs(out)
    assert p["status"] == "done" and p["resume_count"] == "1"
    done = out.read_bytes()
    r = run("compact", *args, "--out", out, "--resume")
    assert "nothing to resume" in r.stderr and out.read_bytes() == done
    # bad interval
    r = run("compact", *args[:-1], "-5", "--out", tmp / "x.h5", check=False)
    assert r.returncode == 2 and "--checkpoint-every -5" in r.stderr
    # a file compact did not write is not resumed
    r = run("compact", *args, "--out", tmp / "loose.h5", "--resume", check=False)
    assert r.returncode == 2 and "not a file compact wrote" in r.stderr
