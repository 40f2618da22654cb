"""Files of schema version 1 (every /parameters value as text; compact's checkpoint cursor in
hexadecimal) still read, deform from, and resume, bit for bit. The files in tests/data/schema1 were
written by the tools before schema 2 (typed parameters):

    pack --dim 2 --n 48 --phi 0.45 --seed 2 --out pack2d.h5
    compact pack2d.h5 --phi 0.95 --stop-at-jamming --mu 0.2 --threads 1 --out dense2d.h5
    deform dense2d.h5 --mode simple-shear --mu 0.3 --strain 0.004 --increment 1e-3 --tolerance 1e-3 \\
        --snapshot-every 2 --threads 1 --out run2d.h5
    pack --dim 3 --n 200 --phi 0.3 --seed 1 --out pack3d_200.h5
    compact pack3d_200.h5 --phi 0.70 --stop-at-jamming --threads 1 --checkpoint-every 300 \\
        --out compact_checkpoint3d.h5      (killed after its third approach record)
"""
import hashlib
import pathlib
import shutil

import h5py
import numpy as np

from conftest import run

DATA = pathlib.Path(__file__).resolve().parents[1] / "data" / "schema1"
T1 = ["--threads", "1", "--log-level", "warn"]
SHEAR = ["--mode", "simple-shear", "--mu", "0.3", "--increment", "1e-3", "--tolerance", "1e-3", "--snapshot-every",
         "2", *T1]


def datasets(path):
    out = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and "provenance" not in name:
            a = np.ascontiguousarray(obj[()])
            out[name] = hashlib.sha256(a.dtype.str.encode() + str(a.shape).encode() + a.tobytes()).hexdigest()

    with h5py.File(path) as f:
        f.visititems(visit)
    return out


def test_the_fixtures_are_schema_1():
    for p in DATA.glob("*.h5"):
        with h5py.File(p) as f:
            assert int(f.attrs["granular_schema"]) == 1, p
            assert all(isinstance(v, (str, bytes)) for v in f["parameters"].attrs.values()), p


def test_deform_of_a_schema_1_state_gives_the_schema_1_run(tmp_path):
    out = tmp_path / "run.h5"
    run("deform", DATA / "dense2d.h5", *SHEAR, "--strain", "0.004", "--out", out)
    assert datasets(out) == datasets(DATA / "run2d.h5")
    with h5py.File(out) as f:
        assert int(f.attrs["granular_schema"]) == 2
        par = f["parameters"].attrs
        assert isinstance(par["mu"], np.floating) and par["mu"] == 0.3  # numbers as numbers
        assert isinstance(par["increments"], np.integer) and par["increments"] == 4
        assert par["status"] == "done"


def test_a_schema_1_run_resumes_bit_for_bit(tmp_path):
    interrupted = tmp_path / "resumed.h5"
    shutil.copy(DATA / "run2d.h5", interrupted)
    with h5py.File(interrupted, "r+") as f:
        f.attrs["complete"] = np.int32(0)
        f["parameters"].attrs["status"] = "running"
    run("deform", DATA / "dense2d.h5", *SHEAR, "--strain", "0.008", "--out", interrupted, "--resume")
    whole = tmp_path / "whole.h5"
    run("deform", DATA / "dense2d.h5", *SHEAR, "--strain", "0.008", "--out", whole)
    assert datasets(interrupted) == datasets(whole)


def test_a_schema_1_compact_checkpoint_resumes_bit_for_bit(tmp_path):
    args = ["--phi", "0.70", "--stop-at-jamming", "--threads", "1", "--checkpoint-every", "300", "--log-level", "warn"]
    resumed = tmp_path / "resumed.h5"
    shutil.copy(DATA / "compact_checkpoint3d.h5", resumed)
    run("compact", DATA / "pack3d_200.h5", *args, "--out", resumed, "--resume")
    whole = tmp_path / "whole.h5"
    run("compact", DATA / "pack3d_200.h5", *args, "--out", whole)
    assert datasets(resumed) == datasets(whole)
    with h5py.File(resumed) as f:
        assert f["parameters"].attrs["resume_count"] == 1


def test_conduct_and_rdf_read_schema_1_files(tmp_path):
    run("conduct", DATA / "run2d.h5", "--law", "constant", "--log-level", "warn", "--out", tmp_path / "k.h5")
    run("rdf", DATA / "dense2d.h5", "--rmax", "2", "--bins", "20", "--log-level", "warn", "--out", tmp_path / "g.h5")
