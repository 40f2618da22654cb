"""Output problems for every tool: a missing, read-only or full output directory, an
existing output without --force, an output path that is a directory. The tool must report it
(exit 4, one line naming the path), leave no partial or temporary file, and never touch its input.

The read-only and full-disk cases mount small tmpfs file systems, so they need root (CAP_SYS_ADMIN),
as `make test` does: where mounting is impossible they fail with the reason. Running as root, a
`chmod 555` directory is still writable, so "unwritable" is tested with a read-only mount."""
import contextlib
import os
import pathlib
import shutil
import subprocess

import h5py
import pytest

from conftest import TOOLS, assert_refused, fingerprint, leftovers, run

# History: until 7042717 a full disk made every tool print the right line and then die with SIGSEGV
# in HDF5's exit handler (exit -11, not 4); assert_refused raises ToolCrashed on any signal death.


def command(name, inputs):
    """(arguments without --out, the input files) of a small successful run of `name`."""
    if name == "pack":
        return ["--dim", 2, "--n", 30, "--phi", 0.3, "--seed", 1], []
    if name == "shuffle":
        i = inputs.loose(2)
        return [i, "--seed", 4], [i]
    if name == "compact":
        i = inputs.loose(2)
        return [i, "--phi", 0.80, "--log-level", "quiet"], [i]  # below jamming: quick (its warning silenced)
    if name == "deform":
        i = inputs.dense(2)
        return [i, "--mode", "simple-shear", "--strain", 0.002, "--increment", 1e-3, "--threads", 1,
                "--log-level", "warn"], [i]
    if name == "conduct":
        i = inputs.dense(2)
        return [i], [i]
    if name == "rdf":
        i = inputs.loose(2)
        return [i, "--rmax", 1.5, "--bins", 10], [i]
    raise KeyError(name)


@contextlib.contextmanager
def tmpfs(path, size="256k", ro=False):
    path = pathlib.Path(path)
    path.mkdir(parents=True, exist_ok=True)
    opts = f"size={size}" + (",ro" if ro else "")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(path)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.fail(f"cannot mount a tmpfs ({r.stderr.strip() or 'mount failed'}): this test needs root "
                    "(CAP_SYS_ADMIN)")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], capture_output=True)


def fill(directory, leave):
    """Fill the file system of `directory` until about `leave` bytes are free."""
    st = os.statvfs(directory)
    free = st.f_bavail * st.f_frsize
    with open(pathlib.Path(directory) / "filler", "wb") as f:
        f.write(b"\0" * max(0, free - leave))
    st = os.statvfs(directory)
    return st.f_bavail * st.f_frsize


@pytest.mark.parametrize("name", TOOLS)
def test_missing_output_directory(name, tmp, inputs):
    args, ins = command(name, inputs)
    fp = {i: fingerprint(i) for i in ins}
    out = tmp / "no" / "such" / "dir" / "o.h5"
    p = run(name, *args, "--out", out, check=False)
    assert_refused(p, name, 4, ["does not exist", "directory"], out, fp)


@pytest.mark.parametrize("name", TOOLS)
def test_output_exists_without_force(name, tmp, inputs):
    args, ins = command(name, inputs)
    fp = {i: fingerprint(i) for i in ins}
    out = tmp / "o.h5"
    out.write_bytes(b"precious")
    before = fingerprint(out)
    p = run(name, *args, "--out", out, check=False)
    assert p.returncode == 4 and "exists" in p.stderr and p.stderr.startswith(name + ": "), p.stderr
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert fingerprint(out) == before and not leftovers(tmp, out)
    for i, f in fp.items():
        assert fingerprint(i) == f


@pytest.mark.parametrize("name", TOOLS)
def test_output_is_a_directory(name, tmp, inputs):
    args, _ = command(name, inputs)
    out = tmp / "o.h5"
    out.mkdir()
    p = run(name, *args, "--out", out, "--force", check=False)
    assert p.returncode == 4 and "directory" in p.stderr, p.stderr
    assert out.is_dir() and not any(out.iterdir())


@pytest.mark.parametrize("name", TOOLS)
def test_read_only_output_directory(name, tmp, inputs):
    args, ins = command(name, inputs)
    fp = {i: fingerprint(i) for i in ins}
    with tmpfs(tmp / "ro", ro=True) as d:
        out = d / "o.h5"
        p = run(name, *args, "--out", out, check=False)
        assert_refused(p, name, 4, ["not writable", "read-only", "cannot create"], out, fp)


@pytest.mark.parametrize("name", TOOLS)
def test_full_disk(name, tmp, inputs):
    """The output directory has ~8 KiB free, less than any of our files: exit 4 naming the disk or
    the write, no file at the output path, no temporary left, the input untouched."""
    args, ins = command(name, inputs)
    fp = {i: fingerprint(i) for i in ins}
    with tmpfs(tmp / "full", size="512k") as d:
        fill(d, 8192)
        out = d / "o.h5"
        p = run(name, *args, "--out", out, check=False)
        assert_refused(p, name, 4, ["disk full", "no space", "write", "flush", "close"], out, fp)
        assert sorted(x.name for x in d.iterdir()) == ["filler"]


def test_full_disk_large_pack(tmp):
    """An output much larger than the disk (~0.5 MB of positions on 200 KiB)."""
    with tmpfs(tmp / "small", size="200k") as d:
        out = d / "big.h5"
        p = run("pack", "--dim", 3, "--n", 20000, "--phi", 0.1, "--seed", 1, "--out", out, check=False)
        assert_refused(p, "pack", 4, ["disk full", "no space", "write", "flush", "close"], out)
        assert not any(d.iterdir())


def test_autocorrelation_csv_on_full_disk(tmp):
    with tmpfs(tmp / "csv", size="64k") as d:
        fill(d, 0)
        out = d / "f.csv"
        p = run("shuffle", "--autocorrelation", "--length", 20, "--trials", 50, "--out", out, check=False)
        assert_refused(p, "shuffle", 4, ["disk full", "write", "no space"], out)


def test_rdf_csv_sidecar_on_full_disk(tmp, inputs):
    """rdf --csv writes two files: if the second does not fit, the run must fail (exit 4) and leave
    neither half-written file nor a temporary behind. Measured: how much of the pair survives."""
    i = inputs.loose(2)
    ref = tmp / "ref.h5"
    run("rdf", i, "--rmax", 1.5, "--bins", 2000, "--out", ref, "--csv")
    h5size, csvsize = ref.stat().st_size, ref.with_suffix(".csv").stat().st_size
    with tmpfs(tmp / "side", size="1m") as d:
        fill(d, h5size + 4096 + csvsize // 4)  # the .h5 fits, the .csv does not
        out = d / "g.h5"
        p = run("rdf", i, "--rmax", 1.5, "--bins", 2000, "--out", out, "--csv", check=False)
        assert p.returncode == 4, (p.returncode, p.stderr)
        assert len(p.stderr.strip().splitlines()) == 1 and p.stderr.startswith("rdf: "), p.stderr
        assert not out.with_suffix(".csv").exists()
        assert not list(d.glob("*.tmp*")) and not list(d.glob(".*tmp*")), list(d.iterdir())


def test_deform_checkpoint_survives_a_full_disk_and_resumes(tmp, inputs):
    """The disk fills up during a run: the last checkpoint written stays a complete, readable file
    (atomic replace), the tool exits 4, and after freeing space --resume finishes the run with the
    same observables as an uninterrupted one."""
    dense = inputs.dense(2)
    args = [dense, "--mode", "simple-shear", "--mu", 0.3, "--increment", 5e-4, "--strain", 0.01,
            "--snapshot-every", 2, "--threads", 1, "--log-level", "warn"]
    ref = tmp / "ref.h5"
    run("deform", *args, "--out", ref)
    size = ref.stat().st_size
    with tmpfs(tmp / "dfull", size="4m") as d:
        # room for a first checkpoint and its temporary replacement, not for the whole run twice
        fill(d, int(1.2 * size))
        out = d / "run.h5"
        p = run("deform", *args, "--out", out, check=False)
        if p.returncode == 0:
            pytest.fail("the whole run fitted on the filled disk, so no checkpoint met a full disk: the "
                        "run's file sizes changed, retune the filler")
        assert p.returncode == 4, p.stderr
        assert len(p.stderr.strip().splitlines()) == 1 and p.stderr.startswith("deform: "), p.stderr
        assert not leftovers(d, out), leftovers(d, out)
        if out.exists():  # a checkpoint: readable, marked incomplete
            with h5py.File(out) as f:
                assert int(f.attrs["complete"]) == 0
                steps = f["observables/pressure/step"][()]
                assert steps[0] == 0 and (steps[1:] - steps[:-1] == 1).all()
        (d / "filler").unlink()
        run("deform", *args, "--out", out, "--resume")
        with h5py.File(ref) as a, h5py.File(out) as b:
            assert int(b.attrs["complete"]) == 1
            for name in a["observables"]:
                for k in ("step", "time", "value"):
                    assert (a[f"observables/{name}/{k}"][()] == b[f"observables/{name}/{k}"][()]).all(), name
