"""The SLURM profile (workflow/profiles/slurm), tested for real against a throwaway cluster.

`slurm_cluster()` starts a single-node SLURM (munged + slurmctld + slurmd on 127.0.0.1, Debian's
slurm-wlm and munge, installed if missing) with scripts/slurm-local.sh in a temporary state dir,
and always stops it. `test_quick_study_through_sbatch` then runs the quick profile's smallest
studies through the profile's `--slurm` executor, every job one `sbatch`:
  Fig. 3  shuffle --autocorrelation -> its figure                         (2 jobs)
  Fig. 6  pack -> 4 x shuffle -> rdf, Percus-Yevick -> aggregate -> figure (9 jobs)
and checks that slurmctld ran every job (its job-completion log, log/jobcomp.txt, plus one
.snakemake/slurm_logs/rule_<rule>/<jobid>.log per job; there is no slurmdbd, so no sacct) and that
the outputs exist and hold finite numbers. The dry-run tests need no cluster.

The cluster uses no cgroups, so the test runs in containers and chroots without /sys/fs/cgroup.
Where it cannot run (not root, no Debian archive to install from, a daemon that does not start),
it fails, with the reason and the last lines of the slurmctld, slurmd and munged logs.

  /usr/bin/pytest tests/slurm                    # ~3 min on 2 cores, most of it Snakemake start-up per job
  /usr/bin/pytest tests/slurm -k "not sbatch"    # the dry runs only (no cluster)
Binaries: $GRANULAR_BIN or build/bin (pack, shuffle, rdf are built there if missing).
"""
import contextlib
import csv
import glob
import math
import os
import pwd
import re
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
import xarray as xr
import yaml

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SCRIPT = os.path.join(REPO, "scripts", "slurm-local.sh")
PROFILE = os.path.join(REPO, "workflow", "profiles", "slurm")
SNAKEMAKE = "/usr/bin/snakemake"
NEEDED_TOOLS = ("pack", "shuffle", "rdf")

# The quick profile's smallest studies (config/config.yaml: studies.autocorrelation and
# studies.rdf.sets.fig06, 132 disks at phi 0.43, 4 realizations), asked for explicitly.
TARGETS = ["results/quick/figures/fig03_autocorrelation.png",
           "results/quick/figures/fig06_rdf_disks_loose.png"]
EXPECTED_RULES = {"autocorrelation": 1, "fig03_autocorrelation": 1, "pack_base": 1,
                  "shuffle_realization": 4, "rdf": 1, "percus_yevick": 1, "aggregate_rdf": 1,
                  "fig06_rdf_disks_loose": 1}


def workdir_for(tmp):
    """A private working directory: results/ and .snakemake/ (slurm logs) land there, not in the
    repository; the Snakefile's relative `configfile: config/config.yaml` finds the repo's config."""
    os.makedirs(tmp, exist_ok=True)
    link = os.path.join(tmp, "config")
    if not os.path.exists(link):
        os.symlink(os.path.join(REPO, "config"), link)
    return tmp


def smk(args, cwd, env=None, timeout=900):
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run([SNAKEMAKE, "-s", os.path.join(REPO, "Snakefile"), *args], cwd=cwd, env=e,
                          capture_output=True, text=True, timeout=timeout)


# ---------------------------------------------------------------- dry runs: no cluster needed

def test_profile_settings():
    """Guards against Snakemake 7.21 quirks (see docs/slurm.md)."""
    with open(os.path.join(PROFILE, "config.yaml")) as f:
        prof = yaml.safe_load(f)
    assert prof["slurm"] is True
    # 7.21's scheduler replaces any value > 1 by 0.03, i.e. one status poll every 33 s
    assert 0 < float(prof["max-status-checks-per-second"]) <= 1
    defaults = dict(r.split("=", 1) for r in prof["default-resources"])
    assert {"mem_mb", "runtime"} <= set(defaults)
    # a slurm_account makes 7.21 call sacctmgr, which needs slurmdbd: never a default here
    assert "slurm_account" not in defaults


@pytest.mark.parametrize("profile", ["quick", "paper"])
def test_dry_run_profile(tmp_path, profile):
    """The profile plans the whole workflow and hands every job its per-rule resources."""
    wd = workdir_for(str(tmp_path))
    out = smk(["-n", "--profile", PROFILE, "--configfile", f"config/{profile}.yaml"], wd, timeout=600)
    text = out.stdout + out.stderr
    assert out.returncode == 0, text[-3000:]
    jobs = re.findall(r"\nrule (\w+):\n(.*?)\n\n", text, re.S)
    assert jobs, text[-2000:]
    seen = {}
    for rule, body in jobs:
        m = re.search(r"resources: (.*)", body)
        assert m, f"{rule}: no resources line"
        res = dict(kv.split("=", 1) for kv in m.group(1).split(", "))
        assert int(res["mem_mb"]) >= 1000 and int(res["runtime"]) >= 5, (rule, res)
        seen.setdefault(rule, []).append(res)
    for rule in ("deform", "compact", "percus_yevick"):
        assert all(r["mem_mb"] == "2000" for r in seen[rule]), rule
    assert seen["pack_base"][0]["runtime"] == "5"
    assert seen["monte_carlo"][0]["runtime"] == "120"
    # deform's walltime follows N and strain (workflow/lib/plan.py deform_runtime_minutes)
    assert len({r["runtime"] for r in seen["deform"]}) > 1


# ------------------------------------------------------------------- the real cluster run

def _tool_dir():
    """$GRANULAR_BIN or build/bin; builds pack, shuffle, rdf into build/ when they are missing."""
    d = os.path.abspath(os.environ.get("GRANULAR_BIN", os.path.join(REPO, "build", "bin")))
    if all(os.access(os.path.join(d, t), os.X_OK) for t in NEEDED_TOOLS):
        return d
    if "GRANULAR_BIN" in os.environ:
        pytest.fail(f"GRANULAR_BIN={d} lacks {NEEDED_TOOLS}")
    build = os.path.join(REPO, "build")
    subprocess.run(["cmake", "-S", REPO, "-B", build, "-DCMAKE_BUILD_TYPE=Release",
                    "-DPython3_EXECUTABLE=/usr/bin/python3"], check=True, capture_output=True)
    subprocess.run(["cmake", "--build", build, "--target", *NEEDED_TOOLS, "-j2"], check=True,
                   capture_output=True)
    return d


LOGS = ("log/slurmctld.log", "log/slurmctld.out", "log/slurmd.log", "log/slurmd.out",
        "munge/munged.log")


def log_tails(state, lines=20):
    """The last lines of each daemon's log in the cluster's state dir, for failure messages."""
    out = []
    for rel in LOGS:
        path = os.path.join(state, rel)
        try:
            with open(path, errors="replace") as f:
                tail = f.read().splitlines()[-lines:]
        except OSError as e:
            out.append(f"==> {path}: {e.strerror}")
            continue
        out.append(f"==> {path} <==")
        out.extend(tail or ["(empty)"])
    return "\n".join(out)


@contextlib.contextmanager
def slurm_cluster(state):
    """A running cluster with its state in `state`, stopped on exit (no daemon may survive).
    Not a fixture: where the cluster cannot start, the test that needs it fails (never skips)."""
    if os.geteuid() != 0:
        pytest.fail("the local SLURM cluster runs its daemons as root (SlurmUser=root, as in CI); "
                    f"this is uid {os.geteuid()}: run tests/slurm as root", pytrace=False)
    os.makedirs(state, exist_ok=True)
    env = dict(os.environ, SLURM_LOCAL_DIR=state)
    try:
        t0 = time.monotonic()
        try:
            up = subprocess.run([SCRIPT, "start"], env=env, capture_output=True, text=True, timeout=900)
        except subprocess.TimeoutExpired as e:
            pytest.fail(f"slurm-local.sh start did not finish in {e.timeout:.0f} s\n{log_tails(state)}",
                        pytrace=False)
        if up.returncode != 0:
            pytest.fail(f"slurm-local.sh start failed (exit {up.returncode}):\n{up.stdout}{up.stderr}\n"
                        f"{log_tails(state)}", pytrace=False)
        print(f"\nslurm-local: up in {time.monotonic() - t0:.1f} s ({state})")
        yield {"state": state, "conf": os.path.join(state, "slurm.conf")}
    finally:
        down = subprocess.run([SCRIPT, "stop"], env=env, capture_output=True, text=True, timeout=120)
        print(down.stderr)
        stopped = subprocess.run([SCRIPT, "status"], env=env, capture_output=True).returncode != 0
        if sys.exc_info()[0] is None:  # a failure's message is not replaced by the stop's
            assert down.returncode == 0, down.stderr
            assert stopped, "daemons still running after stop"


def _finite_h5(path):
    vals = []
    with h5py.File(path, "r") as f:
        f.visititems(lambda n, o: vals.append(o[()]) if isinstance(o, h5py.Dataset) and o.dtype.kind == "f" else None)
    assert vals, f"{path}: no float datasets"
    assert all(np.all(np.isfinite(v)) for v in vals), f"{path}: non-finite values"


def _finite_csv(path, skip=()):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    assert rows, path
    for r in rows:
        for k, v in r.items():
            if k in skip:
                continue
            assert math.isfinite(float(v)), (path, k, v)
    return rows


def test_quick_study_through_sbatch(tmp_path):
    with slurm_cluster(str(tmp_path / "slurm-state")) as cluster:
        run_quick_study(cluster, str(tmp_path / "wf"))


def run_quick_study(slurm_cluster, workdir):
    wd = workdir_for(workdir)
    env = {"SLURM_CONF": slurm_cluster["conf"], "GRANULAR_BIN": _tool_dir(),
           # 7.21's --slurm executor reads $USER (KeyError when unset, e.g. in containers)
           "USER": os.environ.get("USER") or pwd.getpwuid(os.getuid()).pw_name}
    t0 = time.monotonic()
    out = smk([*TARGETS, "--profile", PROFILE, "--configfile", "config/quick.yaml"], wd, env=env)
    elapsed = time.monotonic() - t0
    text = out.stdout + out.stderr
    print(f"\nworkflow through SLURM: {elapsed:.0f} s")
    assert out.returncode == 0, f"{text[-5000:]}\n{log_tails(slurm_cluster['state'])}"

    # Every job went through sbatch: Snakemake's submission lines, one per job ...
    subs = re.findall(r"submitted with SLURM jobid (\d+) \(log: (\S+)\)", text)
    by_rule = {}
    for jobid, log in subs:
        rule = re.match(r"\.snakemake/slurm_logs/rule_(\w+)/\d+\.log", log).group(1)
        by_rule[rule] = by_rule.get(rule, 0) + 1
    assert by_rule == EXPECTED_RULES, by_rule
    assert "localrule" not in text.replace("localrule all", "")
    # ... slurmctld's own record: each job id COMPLETED, under the name the executor gave it ...
    comp = {}
    with open(os.path.join(slurm_cluster["state"], "log", "jobcomp.txt")) as f:
        for line in f:
            rec = dict(kv.split("=", 1) for kv in line.split() if "=" in kv)
            comp[rec["JobId"]] = rec
    for jobid, log in subs:
        assert jobid in comp, f"job {jobid} not in slurmctld's completion log"
        assert comp[jobid]["JobState"] == "COMPLETED", comp[jobid]
        rule = log.split("/")[2][len("rule_"):]
        assert comp[jobid]["Name"].startswith(f"snakejob_{rule}_"), comp[jobid]
        assert comp[jobid]["NodeList"] == os.uname().nodename.split(".")[0]
        # ... and the job's own log, written on the node by the job-step snakemake.
        slog = open(os.path.join(wd, log)).read()
        assert "1 of 1 steps (100%) done" in slog, slog[-2000:]

    # The outputs exist and hold finite numbers.
    res = os.path.join(wd, "results", "quick")
    rows = _finite_csv(os.path.join(res, "data", "autocorrelation.csv"))
    assert len(rows) == 21 and float(rows[0]["riffle_mean"]) == pytest.approx(1.0)
    _finite_csv(os.path.join(res, "data", "shuffle_speed.csv"), skip=("method",))
    loose = glob.glob(os.path.join(res, "packings", "*", "loose_s*.h5"))
    assert len(loose) == 4
    for p in [*loose, os.path.join(res, "rdf", "fig06.h5")]:
        _finite_h5(p)
    for p in glob.glob(os.path.join(res, "reference", "py_*.nc")) + [os.path.join(res, "data", "rdf_fig06.nc")]:
        with xr.open_dataset(p) as ds:
            floats = [v for v in ds.data_vars if ds[v].dtype.kind == "f"]
            assert floats, p
            for v in floats:
                if not v.endswith(("_std", "_sem")):
                    assert np.isfinite(ds[v].values).all(), f"{p}:{v}"
    for fig in ("fig03_autocorrelation", "fig06_rdf_disks_loose"):
        for ext in ("png", "pdf"):
            assert os.path.getsize(os.path.join(res, "figures", f"{fig}.{ext}")) > 1000
