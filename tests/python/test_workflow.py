"""The Snakemake workflow: lint, dry runs of every profile (and the SLURM profile), a real tiny run.

The real run uses the `test` profile with the built tools. Tools not built yet are replaced by
SYNTHETIC stand-ins (tests/python/fake_tools), so every rule still runs; the test names them in
its output, their files carry provenance tool "synthetic-<name>", and figures made from them say
SYNTHETIC DATA. Set GRANULAR_REQUIRE_ALL_TOOLS=1 to make a missing tool a failure instead
(the lead switches this on once all six tools exist).
"""
import glob
import os
import re
import subprocess
import sys

import h5py
import numpy as np
import pytest
import xarray as xr

from conftest import REPO, TOOLS, have_tool, real_bin

SNAKEMAKE = "/usr/bin/snakemake"
PROFILES = ("quick", "test", "paper", "large")


def smk(*args, cwd=REPO, env=None, timeout=1800):
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run([SNAKEMAKE, *args], cwd=cwd, env=e, capture_output=True, text=True, timeout=timeout)


def test_lint():
    """Only the conda/container lint may remain: this project's software comes from Debian packages
    (no conda, no PyPI, DESIGN.md), so per-rule environments cannot apply."""
    out = smk("--lint", "--cores", "1")
    text = out.stdout + out.stderr
    blocks = [b for b in re.split(r"\n(?=Lints for )", text) if b.startswith("Lints for")]
    bad = []
    for b in blocks:
        items = re.findall(r"\* (.+?):\n", b)
        for it in items:
            if not it.startswith("Specify a conda environment or container"):
                bad.append(f"{b.splitlines()[0]} {it}")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("profile", PROFILES)
def test_dry_run(profile):
    out = smk("-n", "--cores", "2", "--configfile", f"config/{profile}.yaml")
    assert out.returncode == 0, out.stderr[-3000:]


def test_dry_run_slurm_profile():
    """The SLURM profile parses and plans (a real sbatch run needs a cluster: later task)."""
    out = smk("-n", "--profile", "workflow/profiles/slurm", "--configfile", "config/paper.yaml")
    assert out.returncode == 0, out.stderr[-3000:]
    assert "deform" in out.stdout + out.stderr


def test_config_rejects_bad_values(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("studies:\n  friction:\n    mode: shear\n")
    out = smk("-n", "--cores", "1", "--configfile", str(bad))
    assert out.returncode != 0 and "ValidationError" in out.stdout + out.stderr


def _finite_h5(path):
    with h5py.File(path, "r") as f:
        vals = []
        f.visititems(lambda n, o: vals.append(o[()]) if isinstance(o, h5py.Dataset) and o.dtype.kind == "f" else None)
    assert vals, f"{path}: no float datasets"
    assert all(np.all(np.isfinite(v)) for v in vals if np.size(v)), f"{path}: non-finite values"


def _finite_nc(path):
    ds = xr.open_dataset(path)
    floats = [v for v in ds.data_vars if ds[v].dtype.kind == "f"]
    assert floats, f"{path}: no float variables"
    for v in floats:
        if v.endswith(("_std", "_sem")):
            continue  # undefined with one realization
        assert np.isfinite(ds[v].values).any(), f"{path}:{v} has no finite value"
    ds.close()


@pytest.fixture(scope="module")
def test_run(tmp_path_factory):
    """One real run of the test profile (module-scoped: the checks below share it)."""
    missing = [t for t in TOOLS if not have_tool(t)]
    if os.environ.get("GRANULAR_REQUIRE_ALL_TOOLS") == "1" and missing:
        pytest.fail(f"tools not built: {missing}")
    if not have_tool("pack") or not have_tool("shuffle"):
        pytest.skip(f"pack/shuffle not built in {real_bin()}: nothing real to run")
    root = tmp_path_factory.mktemp("wf")
    sys.path.insert(0, os.path.join(REPO, "tests", "python", "fake_tools"))
    import mkbin
    fakes = mkbin.make(real_bin(), str(root / "bin"))
    # --nolock: outputs go to a temporary directory, so a concurrent `make figures` is unaffected
    out = smk("--cores", "2", "--nolock", "--configfile", "config/test.yaml", "--config", f"results_dir={root}/results",
              env={"GRANULAR_BIN": str(root / "bin")})
    logs = "\n".join(f"--- {p}\n" + open(p).read()[-1500:] for p in glob.glob(f"{root}/results/logs/**/*.log", recursive=True)
                     if out.returncode != 0)
    assert out.returncode == 0, out.stderr[-4000:] + logs
    print(f"\nworkflow test run: synthetic stand-ins for {fakes or 'none'}")
    return root / "results", fakes


def test_real_run_outputs(test_run):
    res, fakes = test_run
    import plan as planlib
    for fig in planlib.FIGURES:
        for ext in ("png", "pdf"):
            p = res / "figures" / f"{fig}.{ext}"
            assert p.exists() and p.stat().st_size > 1000, p
    readme = (res / "figures" / "README.md").read_text()
    assert all(f"{f}.png" in readme for f in planlib.FIGURES)
    h5s = glob.glob(f"{res}/**/*.h5", recursive=True)
    ncs = glob.glob(f"{res}/**/*.nc", recursive=True)
    assert len(h5s) > 20 and len(ncs) >= 10
    for p in h5s:
        _finite_h5(p)
    for p in ncs:
        _finite_nc(p)
    assert (res / "data" / "autocorrelation.csv").read_text().startswith("shuffles,")


def test_real_run_provenance(test_run):
    """Files from real tools say so; stand-in files are marked synthetic; every rule left a log."""
    res, fakes = test_run
    from granular_analysis import io
    for p in glob.glob(f"{res}/packings/**/loose_s*.h5", recursive=True):
        assert io.load(p).attrs["provenance_tool"] == "shuffle"
    for p in glob.glob(f"{res}/runs/**/s*.h5", recursive=True):
        tool = io.load(p).attrs["provenance_tool"]
        name = "conduct" if p.endswith(".cond.h5") else "deform"
        assert tool == (f"synthetic-{name}" if name in fakes else name), p
    logs = glob.glob(f"{res}/logs/**/*.log", recursive=True)
    assert len(logs) >= 40
