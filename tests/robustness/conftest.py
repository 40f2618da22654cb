"""Shared helpers of the robustness tests: run the real binaries, make small inputs with the real
tools (once per test run), hand-edit copies with h5py, and check the error contract:
one stderr line `tool: message`, the documented exit code, no output file (nor a temporary one),
the input byte-identical with the same mtime."""
import hashlib
import os
import pathlib
import shutil
import subprocess

import h5py
import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = pathlib.Path(os.environ.get("GRANULAR_BIN", ROOT / "build" / "bin"))
TOOLS = ["pack", "shuffle", "compact", "deform", "conduct", "rdf"]
# Tools that read a state file as their first positional argument.
READERS = ["shuffle", "compact", "deform", "conduct", "rdf"]


def tool(name):
    path = BIN / name
    if not path.exists():
        pytest.fail(f"{path} is missing: build the tools first (make)")
    return str(path)


def run(name, *args, check=True, cwd=None, timeout=600, env=None):
    """Run a tool; return the CompletedProcess (text mode)."""
    p = subprocess.run([tool(name), *map(str, args)], capture_output=True, text=True, cwd=cwd,
                       timeout=timeout, env=env)
    if check and p.returncode != 0:
        raise AssertionError(f"{name} {' '.join(map(str, args))} exited {p.returncode}:\n{p.stderr}")
    return p


def fingerprint(path):
    """(sha256, size, mtime_ns) of a file: what 'the input is unchanged' means here."""
    path = pathlib.Path(path)
    st = path.stat()
    return hashlib.sha256(path.read_bytes()).hexdigest(), st.st_size, st.st_mtime_ns


def leftovers(directory, out):
    """Temporary files `.NAME.tmp.*` of `out` left in its directory."""
    out = pathlib.Path(out)
    return sorted(pathlib.Path(directory).glob("." + out.name + ".tmp.*"))


class ToolCrashed(AssertionError):
    """The tool died from a signal (a crash, not a reported error). Known cases are marked
    xfail(raises=ToolCrashed, strict=True) with the finding they document (docs/robustness.md)."""


def assert_refused(p, name, code, needles, out, inputs=()):
    """The error contract of every tool. `needles`: strings one of which the message must contain
    (case-insensitive); `inputs`: {path: fingerprint before}."""
    err = p.stderr.strip()
    lines = err.splitlines()
    if p.returncode < 0:
        raise ToolCrashed(f"{name} killed by signal {-p.returncode} (stderr: {err})")
    assert p.returncode == code, f"exit {p.returncode}, expected {code}: {err}"
    assert len(lines) == 1, f"expected one stderr line, got {len(lines)}:\n{err}"
    assert lines[0].startswith(name + ": "), lines[0]
    if isinstance(needles, str):
        needles = [needles]
    low = lines[0].lower()
    assert any(n.lower() in low for n in needles), f"none of {needles} in: {lines[0]}"
    if out is not None:
        out = pathlib.Path(out)
        assert not out.exists(), f"{out} was written although the tool failed"
        if out.parent.exists():
            assert not leftovers(out.parent, out), leftovers(out.parent, out)
    for path, fp in dict(inputs).items():
        assert fingerprint(path) == fp, f"{path} changed"
    return lines[0]


def copy_edit(src, dst, edit):
    """Copy `src` to `dst`, then call edit(h5py.File(dst, 'r+'))."""
    shutil.copyfile(src, dst)
    with h5py.File(dst, "r+") as f:
        edit(f)
    return dst


def replace(f, path, value):
    """Replace dataset `path` by `value` (any shape/dtype)."""
    attrs = dict(f[path].attrs)
    del f[path]
    f[path] = value
    for k, v in attrs.items():
        f[path].attrs[k] = v


def all_finite(path):
    """Names of every float dataset / attribute in the file that holds NaN or inf."""
    bad = []
    with h5py.File(path) as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and obj.dtype.kind == "f":
                if not np.all(np.isfinite(obj[()])):
                    bad.append(name)
            for k, v in obj.attrs.items():
                a = np.asarray(v)
                if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
                    bad.append(f"{name}@{k}")
        f.visititems(visit)
    return bad


def series(path, name):
    """(step, time, value) of /observables/<name>."""
    with h5py.File(path) as f:
        g = f["observables/" + name]
        return g["step"][()], g["time"][()], g["value"][()]


def compact(inp, out, phi, pressure=None, *extra, check=False):
    """Run `compact` on `inp` to `phi` (and `pressure` if given); returns the CompletedProcess."""
    args = [inp, "--phi", phi, "--log-level", "warn", *extra, "--out", out]
    if pressure is not None:
        args += ["--pressure", pressure]
    return run("compact", *args, check=check)


# --- inputs made once per test run by the real tools --------------------------------------------

class Inputs:
    def __init__(self, d):
        self.d = pathlib.Path(d)
        self.cache = {}

    def get(self, key, make):
        if key not in self.cache:
            self.cache[key] = make(self.d)
        return self.cache[key]

    def loose(self, dim):
        def make(d):
            out = d / f"loose{dim}.h5"
            run("pack", "--dim", dim, "--n", 40 if dim == 2 else 60, "--phi", 0.5 if dim == 2 else 0.3,
                "--seed", 3, "--out", out)
            return out
        return self.get(("loose", dim), make)

    def dense(self, dim):
        def make(d):
            out = d / f"dense{dim}.h5"
            # compaction to the default pressure (phi only caps the approach): a target density
            # beyond reach would fail after the shear cycles (40 monodisperse disks jam at 0.832)
            r = compact(self.loose(dim), out, 0.95 if dim == 2 else 0.75, None, "--stop-at-jamming")
            if r.returncode != 0:
                pytest.fail(f"compact failed on the {dim}D fixture (exit {r.returncode}): {r.stderr.strip()}")
            return out
        return self.get(("dense", dim), make)

    def run_file(self, dim):
        def make(d):
            out = d / f"run{dim}.h5"
            run("deform", self.dense(dim), "--mode", "simple-shear", "--strain", 0.002, "--increment", 1e-3,
                "--mu", 0.3, "--threads", 1, "--log-level", "warn", "--out", out)
            return out
        return self.get(("run", dim), make)

    def rdf_file(self):
        def make(d):
            out = d / "rdf.h5"
            run("rdf", self.loose(2), "--rmax", 2, "--bins", 20, "--out", out)
            return out
        return self.get("rdf", make)

    def conductivity_file(self, dim=2):
        def make(d):
            out = d / f"cond{dim}.h5"
            run("conduct", self.dense(dim), "--out", out)
            return out
        return self.get(("cond", dim), make)


# scope "package": tests/robustness is no Python package, so pytest keeps this for the whole run
@pytest.fixture(scope="package")
def inputs(tmp_path_factory):
    return Inputs(tmp_path_factory.mktemp("robust_inputs"))


@pytest.fixture
def tmp(tmp_path):
    return tmp_path
