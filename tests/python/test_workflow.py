"""The Snakefile: lint, dry runs of every profile (and the SLURM profile), a real tiny run.

The real run uses the `test` profile with the six built tools (no stand-ins: a tool missing from
$GRANULAR_BIN fails the test). It checks that every figure is drawn from tool output, that deform
runs and compactions are real (provenance), and that the mechanics data carry the measured phi0.
tests/python/fake_tools keeps the SYNTHETIC stand-ins for a by-hand demo without a build
(docs/workflow.md); GRANULAR_STAND_IN is ignored here.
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
    if missing:
        pytest.fail(f"tools not built in {real_bin()}: {missing} (the workflow test runs the real tools)")
    root = tmp_path_factory.mktemp("wf")
    sys.path.insert(0, os.path.join(REPO, "tests", "python", "fake_tools"))
    import mkbin
    saved = os.environ.pop("GRANULAR_STAND_IN", None)  # never stand-ins here
    try:
        fakes = mkbin.make(real_bin(), str(root / "bin"))  # links the real tools into one directory
    finally:
        if saved is not None:
            os.environ["GRANULAR_STAND_IN"] = saved
    assert fakes == [], fakes
    # --nolock: outputs go to a temporary directory, so a concurrent `make figures` is unaffected
    out = smk("--cores", "2", "--nolock", "--configfile", "config/test.yaml", "--config", f"results_dir={root}/results",
              env={"GRANULAR_BIN": str(root / "bin"), "GRANULAR_STAND_IN": ""})
    logs = "\n".join(f"--- {p}\n" + open(p).read()[-1500:] for p in glob.glob(f"{root}/results/test/logs/**/*.log", recursive=True)
                     if out.returncode != 0)
    assert out.returncode == 0, out.stderr[-4000:] + logs
    assert sorted(os.listdir(root / "results")) == ["test"]  # the profile's own directory, nothing beside it
    return root / "results" / "test", fakes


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
    """Every file was written by the real tool of its rule; every rule left a log."""
    res, fakes = test_run
    from granular_analysis import io
    for p in glob.glob(f"{res}/packings/**/loose_s*.h5", recursive=True):
        assert io.load(p).attrs["provenance_tool"] == "shuffle"
    dense = glob.glob(f"{res}/packings/**/dense*_s*.h5", recursive=True) + \
        glob.glob(f"{res}/packings/**/jammed_mu*_s*.h5", recursive=True)
    dense = [p for p in dense if not p.endswith(".cond.h5")]
    assert any("jammed_mu0.05_" in p for p in dense), dense  # the frictional preparation ran
    for p in dense:
        assert io.load(p).attrs["provenance_tool"] == "compact", p
    runs = glob.glob(f"{res}/runs/**/s*.h5", recursive=True)
    assert runs
    for p in runs:
        tool = io.load(p).attrs["provenance_tool"]
        assert tool == ("conduct" if p.endswith(".cond.h5") else "deform"), p
    logs = glob.glob(f"{res}/logs/**/*.log", recursive=True)
    assert len(logs) >= 40
    for p in glob.glob(f"{res}/figures/*.caption.md", recursive=True):
        assert "SYNTHETIC" not in open(p).read(), p


def test_real_run_mechanics_data(test_run):
    """The study data carry the measured initial state per realization, and deform's strain."""
    res, _ = test_run
    ds = xr.open_dataset(res / "data" / "density.nc")
    for v in ("phi0_measured", "phi_prepared", "strain_reached", "stopped_early", "stress_ratio_initial"):
        assert v in ds, v
    phi = ds["phi0_measured"].values
    assert np.all((phi > 0.5) & (phi < 0.7405 + 1e-3)), phi  # 30 spheres may order in consolidation
    assert float(ds["strain"].max()) > 0 and np.isfinite(ds["stress_ratio_mean"].values).any()
    assert "measured phi0" in (res / "figures" / "fig17_dilatancy_density.caption.md").read_text().lower()
    ds.close()


def test_real_run_start_structure(test_run):
    """Every 3D start has its Q6; only crystallized starts are excluded, and never a whole case."""
    res, _ = test_run
    for study in ("friction", "density", "sample_size"):
        ds = xr.open_dataset(res / "data" / f"{study}.nc")
        q6 = ds["q6_initial"].values
        assert np.all((q6 > 0) & (q6 < 1)), (study, q6)
        crys, out = ds["crystallized"].values > 0, ds["excluded"].values > 0
        assert not (out & ~crys).any() and not out.all(axis=-1).any(), study
        assert ds.attrs["crystal_q6"] > 0
        ds.close()
    caption = (res / "figures" / "fig12_dilatancy_friction.caption.md").read_text()
    assert "Start structure (global Steinhardt Q6" in caption
