#!/usr/bin/python3
"""Golden results: every tool run on small seeded inputs, and a hash of every dataset it wrote.

A change to the code that is meant to leave the physics alone (a refactoring, a new option with the
old default) must leave every hash unchanged. The committed list (hashes.txt beside this file) is
what today's tools give; `test_golden.py` compares a fresh run with it.

    golden.py check              run the cases, compare with hashes.txt (exit 1 on a difference)
    golden.py regenerate         run the cases, rewrite hashes.txt (review the diff before committing)
    golden.py list               print the cases and their command lines

Only datasets are hashed (their dtype, shape and bytes), not attributes: the provenance (version,
git describe, command line) and the options' own record are attributes and may change without the
results changing. Each case runs with one thread, so that the hashes do not depend on the machine.
Options: --bin DIR (the tools, default build/bin or $GRANULAR_BIN), --work DIR (keep the files there).
"""
import argparse
import hashlib
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile

import h5py
import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parents[1]
HASHES = HERE / "hashes.txt"

T1 = ["--threads", "1", "--log-level", "warn"]
# Each case: (name, [(tool, args...)], [files to hash]). Later steps read earlier steps' files.
CASES = [
    ("pack3d", [("pack", "--dim", "3", "--n", "64", "--phi", "0.3", "--seed", "1", "--out", "pack3d.h5")],
     ["pack3d.h5"]),
    ("pack2d", [("pack", "--dim", "2", "--n", "48", "--phi", "0.45", "--seed", "2", "--out", "pack2d.h5")],
     ["pack2d.h5"]),
    ("pack2d_poly", [("pack", "--dim", "2", "--radii", "0.8:16,1:16,1.25:8", "--phi", "0.4", "--seed", "3",
                      "--out", "poly2d.h5")], ["poly2d.h5"]),
    ("shuffle", [("shuffle", "pack2d.h5", "--shuffles", "3", "--seed", "4", "--out", "shuffled2d.h5")],
     ["shuffled2d.h5"]),
    ("compact3d", [("compact", "pack3d.h5", "--phi", "0.75", "--stop-at-jamming", *T1, "--out", "dense3d.h5")],
     ["dense3d.h5"]),
    ("compact2d", [("compact", "pack2d.h5", "--phi", "0.95", "--stop-at-jamming", *T1, "--out", "dense2d.h5")],
     ["dense2d.h5"]),
    ("compact2d_poly", [("compact", "poly2d.h5", "--phi", "0.95", "--stop-at-jamming", *T1,
                         "--out", "densepoly2d.h5")], ["densepoly2d.h5"]),
    # A target solid fraction below jamming: the relaxation finds a packing that carries no load.
    ("compact2d_unjammed", [("compact", "pack2d.h5", "--phi", "0.80", *T1, "--out", "unjammed2d.h5")],
     ["unjammed2d.h5"]),
    ("compact3d_mu", [("compact", "pack3d.h5", "--phi", "0.75", "--stop-at-jamming", "--mu", "0.1", *T1,
                       "--out", "dense3d_mu.h5")], ["dense3d_mu.h5"]),
    ("triaxial3d_mu05", [("deform", "dense3d.h5", "--mode", "triaxial", "--mu", "0.5", "--strain", "0.006",
                          "--increment", "1e-3", "--tolerance", "1e-3", "--snapshot-every", "2", *T1,
                          "--out", "tri3d.h5")], ["tri3d.h5"]),
    ("shear2d_mu03", [("deform", "dense2d.h5", "--mode", "simple-shear", "--mu", "0.3", "--strain", "0.006",
                       "--increment", "1e-3", "--tolerance", "1e-3", *T1, "--out", "shear2d.h5")], ["shear2d.h5"]),
    ("triaxial3d_frictionless", [("deform", "dense3d.h5", "--mode", "triaxial", "--mu", "0", "--strain", "0.004",
                                  "--increment", "1e-3", "--tolerance", "1e-4", *T1, "--out", "tri3d_mu0.h5")],
     ["tri3d_mu0.h5"]),
    ("shear2d_frictionless", [("deform", "dense2d.h5", "--mode", "simple-shear", "--mu", "0", "--strain", "0.004",
                               "--increment", "1e-3", "--tolerance", "1e-4", *T1, "--out", "shear2d_mu0.h5")],
     ["shear2d_mu0.h5"]),
    # Large increments: sub-steps, cuts and the relaxation rounds' longer paths.
    ("triaxial3d_coarse", [("deform", "dense3d_mu.h5", "--mode", "triaxial-mean-pressure", "--mu", "0.5",
                            "--strain", "0.02", "--increment", "1e-2", "--tolerance", "1e-4", *T1,
                            "--out", "tri3d_coarse.h5")], ["tri3d_coarse.h5"]),
    ("shear2d_power", [("deform", "dense2d.h5", "--mode", "simple-shear", "--mu", "0.3", "--lambda", "0.3333333333333333",
                        "--strain", "0.004", "--increment", "1e-3", "--tolerance", "1e-3", *T1,
                        "--out", "shear2d_pow.h5")], ["shear2d_pow.h5"]),
    # A run continued with --resume from a file whose last snapshot is marked incomplete (what an
    # interrupted run leaves), to a larger strain.
    ("shear2d_resumed", [("deform", "dense2d.h5", "--mode", "simple-shear", "--mu", "0.3", "--strain", "0.004",
                          "--increment", "1e-3", "--tolerance", "1e-3", "--snapshot-every", "2", *T1,
                          "--out", "resumed2d.h5"),
                         ("@interrupt", "resumed2d.h5"),
                         ("deform", "dense2d.h5", "--mode", "simple-shear", "--mu", "0.3", "--strain", "0.008",
                          "--increment", "1e-3", "--tolerance", "1e-3", "--snapshot-every", "2", *T1,
                          "--out", "resumed2d.h5", "--resume")], ["resumed2d.h5"]),
    ("conduct_hertz", [("conduct", "tri3d.h5", "--law", "hertz", "--log-level", "warn", "--out", "k_hertz.h5")],
     ["k_hertz.h5"]),
    ("conduct_constant", [("conduct", "dense2d.h5", "--law", "constant", "--log-level", "warn",
                           "--out", "k_const.h5")], ["k_const.h5"]),
    ("rdf", [("rdf", "dense2d.h5", "densepoly2d.h5", "--rmax", "2", "--bins", "40", "--log-level", "warn",
              "--out", "rdf2d.h5")], ["rdf2d.h5"]),
]


def mark_interrupted(path):
    """What a run killed after a snapshot leaves: the file says it is incomplete and running."""
    with h5py.File(path, "r+") as f:
        f.attrs["complete"] = np.int32(0) if f.attrs["complete"].dtype == np.int32 else 0
        f["parameters"].attrs["status"] = "running"


def dataset_hashes(path):
    """{dataset path: sha256 of dtype, shape and bytes} for every dataset outside the provenance."""
    out = {}

    def visit(name, obj):
        if not isinstance(obj, h5py.Dataset) or "provenance" in name:
            return
        data = obj[()]
        h = hashlib.sha256()
        if obj.dtype.kind == "O" or h5py.check_string_dtype(obj.dtype):
            items = np.asarray(data, dtype=object).ravel().tolist() if np.ndim(data) else [data]
            h.update(repr([x.decode() if isinstance(x, bytes) else x for x in items]).encode())
        else:
            arr = np.ascontiguousarray(data)
            h.update(f"{arr.dtype.str}{arr.shape}".encode())
            h.update(arr.tobytes())
        out[name] = h.hexdigest()[:16]

    with h5py.File(path, "r") as f:
        f.visititems(visit)
    return out


def run_cases(bin_dir, work, env=None, only=None):
    """Run every case in `work`; return {"case file:dataset": hash}."""
    result = {}
    for name, steps, files in CASES:
        if only and name not in only:
            continue
        for step in steps:
            if step[0] == "@interrupt":
                mark_interrupted(work / step[1])
                continue
            cmd = [str(bin_dir / step[0]), *step[1:]]
            p = subprocess.run(cmd, cwd=work, capture_output=True, text=True, env=env, timeout=900)
            if p.returncode != 0:
                raise RuntimeError(f"case {name}: {' '.join(step)} exited {p.returncode}: {p.stderr.strip()}")
        for fname in files:
            for ds, h in dataset_hashes(work / fname).items():
                result[f"{name} {fname}:{ds}"] = h
    return result


def read_hashes(path=HASHES):
    table = {}
    for line in path.read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            key, h = line.rsplit(" ", 1)
            table[key] = h
    return table


def compare(expected, got):
    """Lines describing every difference (empty if none)."""
    lines = []
    for k in sorted(set(expected) | set(got)):
        if k not in got:
            lines.append(f"missing: {k}")
        elif k not in expected:
            lines.append(f"new:     {k}")
        elif expected[k] != got[k]:
            lines.append(f"changed: {k} ({expected[k]} -> {got[k]})")
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=["check", "regenerate", "list"])
    ap.add_argument("--bin", default=os.environ.get("GRANULAR_BIN", str(ROOT / "build" / "bin")))
    ap.add_argument("--work", help="keep the files in this folder (default: a temporary one)")
    args = ap.parse_args(argv)
    if args.mode == "list":
        for name, steps, _ in CASES:
            print(name + ": " + " && ".join(" ".join(s) for s in steps))
        return 0
    bin_dir = pathlib.Path(args.bin)
    work = pathlib.Path(args.work or tempfile.mkdtemp(prefix="golden."))
    work.mkdir(parents=True, exist_ok=True)
    try:
        got = run_cases(bin_dir, work)
    finally:
        if not args.work:
            shutil.rmtree(work, ignore_errors=True)
    if args.mode == "regenerate":
        with HASHES.open("w") as f:
            f.write("# golden.py regenerate: case file:dataset sha256[:16]\n")
            for k in sorted(got):
                f.write(f"{k} {got[k]}\n")
        print(f"{len(got)} hashes written to {HASHES}")
        return 0
    diff = compare(read_hashes(), got)
    for line in diff:
        print(line)
    print(f"{len(got)} datasets, {len(diff)} differences")
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main())
