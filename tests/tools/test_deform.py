"""End-to-end tests of `deform`: exit codes, file layout, and crash safety:
SIGKILL at random moments, the output path is absent or a complete readable file, and --resume
reaches the same numbers as an uninterrupted run, bit for bit, without duplicated rows."""
import json
import os
import random
import signal
import subprocess
import time

import h5py
import numpy as np
import pytest

# Real compact + frictional deform on 40 disks: ~40 s for the file on the loaded 2-core machine.
# All of it runs in `make test`: the SIGKILL test is the one that shows a resume is exact, and a
# test left out of the routine run hides a fixture that stops producing a jammed input.

from conftest import run, tool

OBSERVABLES = ["strain", "stress", "pressure", "stress_ratio", "volumetric_strain", "solid_fraction",
               "coordination", "coordination_nonrattler", "rattlers", "sliding_fraction", "fabric",
               "iterations", "solver_iterations", "residual", "converged", "cuts"]

# A small jammed 2D packing (disks at P = 6e-5), made by the real tools.
DENSE_2D = dict(dim=2, n=40, seed=3, loose_phi=0.5, phi=0.95)


@pytest.fixture(scope="module")
def dense(tmp_path_factory):
    d = tmp_path_factory.mktemp("deform_input")
    p = DENSE_2D
    run("pack", "--dim", p["dim"], "--n", p["n"], "--phi", p["loose_phi"], "--seed", p["seed"],
        "--out", d / "loose.h5")
    # jammed at P whatever its density (--phi only caps the approach): a target below jamming would
    # give a packing that carries no load, which deform refuses.
    run("compact", d / "loose.h5", "--phi", p["phi"], "--stop-at-jamming", "--out", d / "dense.h5")
    return d / "dense.h5"


BASE = ["--mode", "simple-shear", "--mu", "0.3", "--tolerance", "1e-6", "--log-level", "warn", "--threads", "1"]
SHEAR = BASE + ["--increment", "5e-4"]


def observables(path):
    with h5py.File(path) as f:
        return {name: {k: f[f"observables/{name}/{k}"][()] for k in ("step", "time", "value")}
                for name in f["observables"]}


# deform --moduli: one row per snapshot, at the frames' steps (docs/file-format.md, "Elastic moduli")
MODULI = {"stiffness_tensor", "affine_stiffness_tensor", "bulk_modulus", "shear_modulus", "affine_bulk_modulus",
          "affine_shear_modulus", "moduli_pressure", "moduli_min_eigenvalue", "moduli_asymmetry",
          "moduli_force_residual", "moduli_excluded_force", "moduli_solve_residual", "moduli_particles",
          "moduli_contacts"}


def check_consistent(path):
    """A run file, complete or a checkpoint: readable, every per-increment series the same rows, no
    duplicate; the moduli series (if any) one row per frame."""
    with h5py.File(path) as f:
        assert f.attrs["granular_kind"] == "run"
        assert int(f.attrs["complete"]) in (0, 1)
        rows = {name: f[f"observables/{name}/step"].shape[0] for name in f["observables"] if name not in MODULI}
        assert len(set(rows.values())) == 1, rows
        steps = f["observables/pressure/step"][()]
        assert np.all(np.diff(steps) == 1) and steps[0] == 0, steps
        frames = f["particles/trajectory/position/step"][()]
        for name in MODULI & set(f["observables"]):
            assert np.array_equal(f[f"observables/{name}/step"][()], frames), name
        assert np.all(np.diff(frames) > 0), frames
        assert frames[-1] == steps[-1]  # the checkpoint ends at its last snapshot
        for name in f["observables"]:
            assert np.all(np.isfinite(f[f"observables/{name}/value"][()])), name
        return int(f.attrs["complete"]), len(steps)


def test_help_version_and_usage_errors(tmp, dense):
    p = run("deform", "--help")
    assert "--mode" in p.stdout and "--resume" in p.stdout and "simple-shear" in p.stdout
    assert run("deform", "--version").stdout.strip()
    out = tmp / "r.h5"
    for args, code, needle in [
        (["--mode", "shear", "--strain", "0.01"], 2, "--mode shear"),
        (["--strain", "-0.1"], 2, "--strain"),
        (["--strain", "0.01", "--mu", "-1"], 2, "--mu"),
        (["--strain", "0.01", "--increment", "0"], 2, "--increment"),
        (["--strain", "0.01", "--solver", "magic"], 2, "--solver magic"),
        (["--strain", "0.01", "--equilibrate", "dynamics"], 2, "--equilibrate dynamics"),
        (["--strain", "0.01", "--lambda", "2"], 2, "--lambda"),
    ]:
        r = run("deform", dense, *args, "--out", out, check=False)
        assert r.returncode == code, (args, r.stderr)
        assert needle in r.stderr and r.stderr.startswith("deform: ")
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert not out.exists()


def test_bad_inputs_and_outputs(tmp, dense):
    (tmp / "text.h5").write_text("not hdf5")
    for path, code in [(tmp / "missing.h5", 3), (tmp / "text.h5", 3)]:
        r = run("deform", path, "--strain", "0.01", "--out", tmp / "r.h5", check=False)
        assert r.returncode == code and r.stderr.startswith("deform: "), r.stderr
        assert not (tmp / "r.h5").exists()
    # A loose packing carries no pressure: refused with a reason, nothing written.
    run("pack", "--dim", "2", "--n", "20", "--phi", "0.3", "--out", tmp / "loose.h5")
    r = run("deform", tmp / "loose.h5", "--strain", "0.01", "--out", tmp / "r.h5", check=False)
    assert r.returncode == 3 and "not jammed" in r.stderr, r.stderr
    assert not (tmp / "r.h5").exists()
    r = run("deform", dense, "--strain", "0.01", "--out", "/nonexistent-dir/r.h5", check=False)
    assert r.returncode == 4
    (tmp / "exists.h5").write_bytes(b"x")
    r = run("deform", dense, "--strain", "0.01", "--out", tmp / "exists.h5", check=False)
    assert r.returncode == 4 and "exists" in r.stderr
    assert (tmp / "exists.h5").read_bytes() == b"x"


def test_run_file_layout(tmp, dense):
    out = tmp / "run.h5"
    run("deform", dense, *SHEAR, "--strain", "0.004", "--snapshot-every", "3", "--out", out)
    complete, rows = check_consistent(out)
    assert complete == 1 and rows == 9  # row 0 (initial equilibrium) + 8 increments
    obs = observables(out)
    for name in OBSERVABLES:
        assert name in obs, name
    assert obs["stress"]["value"].shape == (9, 2, 2) and obs["fabric"]["value"].shape == (9, 2, 2)
    np.testing.assert_allclose(obs["pressure"]["time"], np.arange(9) * 5e-4, rtol=0, atol=1e-15)
    np.testing.assert_allclose(obs["strain"]["value"][:, 0, 1], obs["strain"]["time"], rtol=1e-3, atol=1e-15)
    assert obs["volumetric_strain"]["value"][0] == 0.0
    assert np.all(obs["converged"]["value"] == 1)
    np.testing.assert_allclose(obs["pressure"]["value"], 6e-5, rtol=1e-4)
    with h5py.File(out) as f:
        assert list(f["particles/trajectory/position/step"][()]) == [0, 3, 6, 8]
        assert f["connectivity/contacts/offset"].shape == (5,)
        par = f["parameters"].attrs
        assert par["mode"] == "simple-shear" and par["status"] == "done"
        assert "deform" == f["parameters/provenance"].attrs["tool"]
    # Refuses to overwrite, --force replaces.
    r = run("deform", dense, *SHEAR, "--strain", "0.004", "--out", out, check=False)
    assert r.returncode == 4
    run("deform", dense, *SHEAR, "--strain", "0.002", "--out", out, "--force")
    assert check_consistent(out) == (1, 5)


def test_stress_tolerance_default_follows_the_force_tolerance(tmp, dense):
    """The lateral stress of a triaxial test is held to --stress-tolerance, by default
    max(1e-6, tolerance / 10) (with the standard preset's tolerance 2e-2 when none is given); checked on
    the stored stress tensor, not on the engine's own residual."""
    triax = ["--mode", "triaxial", "--mu", "0.3", "--log-level", "warn", "--threads", "1", "--increment", "5e-4",
             "--strain", "0.003"]
    for extra, expected in ((["--tolerance", "1e-2"], 1e-3), (["--tolerance", "1e-2", "--stress-tolerance", "1e-5"], 1e-5),
                            (["--tolerance", "1e-6"], 1e-6), ([], 2e-3)):
        out = tmp / f"triax-{expected:g}.h5"
        run("deform", dense, *triax, *extra, "--out", out)
        with h5py.File(out) as f:
            assert float(f["parameters"].attrs["stress_tolerance"]) == pytest.approx(expected, rel=1e-12)
        obs = observables(out)
        ok = obs["converged"]["value"] == 1
        assert ok[1:].all()
        P, p = 6e-5, obs["pressure"]["value"][ok]
        lateral = obs["stress"]["value"][ok][:, 0, 0]
        # the engine's scale: max(|target|, p, P)
        assert np.all(np.abs(lateral - P) <= expected * np.maximum(p, P) * (1 + 1e-9)), (extra, lateral / P - 1)
        assert np.all(obs["stress_error"]["value"][ok] <= expected * (1 + 1e-9))


def test_resume_of_complete_file_and_option_mismatch(tmp, dense):
    out = tmp / "run.h5"
    run("deform", dense, *SHEAR, "--strain", "0.002", "--out", out)
    before = out.read_bytes()
    r = run("deform", dense, *SHEAR, "--strain", "0.002", "--out", out, "--resume")
    assert r.returncode == 0 and out.read_bytes() == before  # nothing to do
    r = run("deform", dense, *[a if a != "0.3" else "0.5" for a in SHEAR], "--strain", "0.002", "--out", out,
            "--resume", check=False)
    assert r.returncode == 2 and "--mu" in r.stderr, r.stderr
    assert out.read_bytes() == before


def test_strict_stops_on_nonconvergence(tmp, dense):
    out = tmp / "strict.h5"
    # A tolerance below round-off cannot be met: the first increment fails.
    r = run("deform", dense, *SHEAR, "--strain", "0.002", "--tolerance", "1e-17", "--strict", "--out", out,
            check=False)
    assert r.returncode == 1 and "did not converge" in r.stderr, r.stderr
    with h5py.File(out) as f:  # what was done is kept, and says how it ended
        assert f["parameters"].attrs["status"].startswith("failed")
        assert f["observables/converged/value"][-1] == 0


def test_sigkill_and_resume_give_the_uninterrupted_result(tmp, dense):
    args = [dense, *BASE, "--increment", "5e-5", "--strain", "0.02", "--snapshot-every", "10"]
    t0 = time.monotonic()
    run("deform", *args, "--out", tmp / "ref.h5")
    wall = time.monotonic() - t0
    out = tmp / "killed.h5"
    rng = random.Random(8)
    kills = 0
    for attempt in range(12):
        p = subprocess.Popen([tool("deform"), *map(str, args), "--out", str(out), "--resume"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            p.wait(timeout=rng.uniform(0.2, 0.6) * wall if attempt == 0 else rng.uniform(0.1, 0.4) * wall)
        except subprocess.TimeoutExpired:
            os.kill(p.pid, signal.SIGKILL)
            p.wait()
            kills += 1
        else:
            assert p.returncode == 0, p.stderr.read()
        p.stderr.close()
        if out.exists():
            complete, _ = check_consistent(out)
            if complete:
                break
        if kills >= 5:
            break
    r = run("deform", *args, "--out", out, "--resume")
    assert r.returncode == 0
    assert kills >= 3, f"only {kills} kills landed (run takes {wall:.2f} s)"
    assert check_consistent(out)[0] == 1
    assert not list(tmp.glob(".killed.h5.tmp.*")), "stale temporary files left after --resume"
    ref, got = observables(tmp / "ref.h5"), observables(out)
    assert ref.keys() == got.keys()
    for name in ref:
        for k in ("step", "time", "value"):
            assert np.array_equal(ref[name][k], got[name][k]), (name, k)
    with h5py.File(tmp / "ref.h5") as a, h5py.File(out) as b:
        for ds in ["particles/trajectory/position/value", "particles/trajectory/box/edges/value",
                   "connectivity/contacts/tangential_force", "connectivity/contacts/normal_force"]:
            assert np.array_equal(a[ds][()], b[ds][()]), ds
        assert b["parameters"].attrs["status"] == "done"
        assert int(b["parameters"].attrs["resume_count"]) >= 1


def test_the_snapshot_interval_does_not_change_the_run(tmp):
    """A snapshot rebuilds the engine's workspace (for an exact resume). Were the predictor's memory
    dropped with it, the increment after each snapshot would start from the affine motion alone (in
    a 1000-sphere triaxial test at tolerance 0.1, q/p fell by 0.1-0.3 after every 100th increment,
    and on these 200 spheres the two runs below differed from the 7th increment on, by up to 0.13).
    The memory is carried over (and written with the checkpoint), so the run does not depend on
    where its snapshots fall, to the bit (200 spheres: below the size at which the working order is
    re-chosen at each snapshot)."""
    run("pack", "--dim", "3", "--n", "200", "--phi", "0.30", "--seed", "1", "--out", tmp / "loose.h5")
    run("compact", tmp / "loose.h5", "--phi", "0.70", "--stop-at-jamming", "--threads", "1", "--out", tmp / "dense.h5")
    args = [tmp / "dense.h5", "--mode", "triaxial", "--mu", "0.5", "--increment", "3e-4", "--strain", "0.009",
            "--tolerance", "0.03", "--threads", "1", "--log-level", "warn"]
    run("deform", *args, "--snapshot-every", "4", "--out", tmp / "often.h5")
    run("deform", *args, "--snapshot-every", "1000", "--out", tmp / "once.h5")
    a, b = observables(tmp / "often.h5"), observables(tmp / "once.h5")
    assert len(a["stress_ratio"]["value"]) == 31
    for name in OBSERVABLES:
        assert np.array_equal(a[name]["value"], b[name]["value"]), name
    with h5py.File(tmp / "often.h5") as f, h5py.File(tmp / "once.h5") as g:
        assert np.array_equal(f["particles/trajectory/position/value"][-1], g["particles/trajectory/position/value"][-1])
        # the checkpoint's predictor memory: one row per particle
        assert f["tables/resume_predictor/u0"].shape == (200,)


def test_defaults_are_the_standard_preset_and_relax_without_friction(tmp, dense):
    """deform's defaults: --accuracy standard (adaptive increments at a contact turnover of 0.06, the
    first 1e-4, tolerance 2e-2) and, with and without friction, increments equilibrated by relaxation
    first (FIRE steps in every converged increment); an explicit --increment makes them fixed, overrides
    the preset's and the file says the setting was by hand."""
    run("deform", dense, "--mode", "triaxial", "--mu", "0", "--strain", "0.002", "--threads", "1", "--out", tmp / "a.h5")
    with h5py.File(tmp / "a.h5") as f:
        a = f["parameters"].attrs
        assert str(a["equilibrate"]) == "relaxation"
        assert str(a["increment_control"]) == "adaptive" and float(a["increment_tolerance"]) == 0.06
        assert float(a["first_increment"]) == 1e-4 and float(a["tolerance"]) == 2e-2
        resolved = json.loads(f["parameters/provenance"].attrs["options"])
        assert resolved["deform"]["accuracy"] == "standard"
        assert f["observables/increment/value"][1] == 1e-4
    obs = observables(tmp / "a.h5")
    assert obs["converged"]["value"].all()
    assert (obs["relaxation_steps"]["value"][1:] > 0).all()
    run("deform", dense, "--mode", "triaxial", "--mu", "0", "--strain", "0.002", "--accuracy", "draft", "--increment",
        "5e-4", "--threads", "1", "--out", tmp / "b.h5")
    with h5py.File(tmp / "b.h5") as f:
        a = f["parameters"].attrs
        assert float(a["increment"]) == 5e-4 and float(a["tolerance"]) == 1e-1
        assert str(a["increment_control"]) == "fixed" and "increment" not in f["observables"]
        assert json.loads(f["parameters/provenance"].attrs["options"])["deform"]["accuracy"] == "none"
    r = run("deform", dense, "--strain", "0.002", "--accuracy", "best", "--out", tmp / "c.h5", check=False)
    assert r.returncode == 2 and "--accuracy best: expected draft|standard|reference" in r.stderr


def test_adaptive_increments_land_on_the_snapshot_strains_and_are_recorded(tmp, dense):
    """--increment-tolerance: increments sized by their contact turnover, recorded per row
    (increment, error_estimate, rejected_increments), landing on every multiple of
    --snapshot-strain; the options are in the file and a resume with another tolerance is refused."""
    out = tmp / "adaptive.h5"
    args = [dense, "--mode", "simple-shear", "--mu", "0.3", "--strain", "0.006", "--increment-tolerance", "0.05",
            "--snapshot-strain", "0.002", "--threads", "1", "--log-level", "warn"]
    run("deform", *args, "--out", out)
    assert check_consistent(out)[0] == 1
    obs = observables(out)
    inc = obs["increment"]["value"]
    assert inc[0] == 0.0 and np.all(inc[1:] > 0)
    assert abs(inc.sum() - 0.006) < 1e-14
    assert np.allclose(np.cumsum(inc), obs["stress_ratio"]["time"], rtol=0, atol=1e-14)
    assert len(set(np.round(inc[1:], 12))) > 1, "the increments did not adapt"
    assert np.all(obs["error_estimate"]["value"] >= 0)
    with h5py.File(out) as f:
        frames = f["particles/trajectory/position/time"][()]
        assert np.allclose(frames, [0.0, 0.002, 0.004, 0.006], rtol=0, atol=1e-15), frames
        a = f["parameters"].attrs
        assert str(a["increment_control"]) == "adaptive" and float(a["increment_tolerance"]) == 0.05
        resolved = json.loads(f["parameters/provenance"].attrs["options"])["deform"]
        assert resolved["increment_control"]["kind"] == "adaptive"
        assert resolved["accuracy"] == "none"
    with h5py.File(out, "r+") as f:  # what a run killed after its second frame leaves
        f.attrs["complete"] = np.int32(0) if f.attrs["complete"].dtype == np.int32 else 0
        f["parameters"].attrs["status"] = "running"
    r = run("deform", *[a if a != "0.05" else "0.1" for a in args], "--out", out, "--resume", check=False)
    assert r.returncode == 2 and "--increment-tolerance: file has 0.05" in r.stderr, r.stderr


def test_adaptive_increment_options_refuse_what_they_cannot_mean(tmp, dense):
    out = tmp / "r.h5"
    for args, needle in [
        (["--increment", "1e-4", "--increment-tolerance", "0.1"], "fixed or adaptive increments, not both"),
        (["--increment", "1e-4", "--min-increment", "1e-5"], "--min-increment: only with adaptive increments"),
        (["--increment-tolerance", "-1"], "--increment-tolerance -1"),
        (["--increment-tolerance", "0.1", "--max-increment", "0.2"], "--max-increment 0.2"),
        (["--snapshot-strain", "0"], "--snapshot-strain 0"),
        (["--snapshot-strain", "0.001", "--snapshot-every", "3"], "--snapshot-every and --snapshot-strain"),
    ]:
        r = run("deform", dense, "--strain", "0.01", *args, "--out", out, check=False)
        assert r.returncode == 2, (args, r.stderr)
        assert needle in r.stderr and r.stderr.startswith("deform: "), (args, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert not out.exists()
