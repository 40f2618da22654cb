#!/usr/bin/python3
"""Two builds of the tools side by side: CPU time of the same compaction and triaxial test, the runs
interleaved (old, new, old, new, ...) so that both see the same machine, and whether every dataset
of their outputs is identical.

    bench/compare_builds.py OLD_BIN NEW_BIN [--n 1000] [--repeats 3] [--work DIR]

Prints a table: job, build, CPU seconds of each repeat, their median, and the ratio new/old.
A refactoring should give ratio 1 within the noise and "identical: yes" for every job.
"""
import argparse
import hashlib
import pathlib
import resource
import statistics
import subprocess
import sys
import tempfile

import h5py
import numpy as np


def run_cpu(cmd, cwd):
    """CPU seconds (user + system) of one command run to completion."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {p.returncode}: {p.stderr.strip()}")
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def digest(path):
    """One hash over every dataset outside the provenance (names, dtypes, shapes, bytes)."""
    h = hashlib.sha256()

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and "provenance" not in name:
            a = np.ascontiguousarray(obj[()])
            h.update(name.encode() + a.dtype.str.encode() + str(a.shape).encode() + a.tobytes())

    with h5py.File(path) as f:
        f.visititems(visit)
    return h.hexdigest()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", type=pathlib.Path)
    ap.add_argument("new", type=pathlib.Path)
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--strain", type=float, default=0.02)
    ap.add_argument("--work", type=pathlib.Path)
    a = ap.parse_args()
    a.old, a.new = a.old.resolve(), a.new.resolve()
    work = a.work or pathlib.Path(tempfile.mkdtemp(prefix="compare_builds."))
    work.mkdir(parents=True, exist_ok=True)
    q = ["--threads", "1", "--log-level", "warn", "--force"]
    subprocess.run([str(a.new / "pack"), "--dim", "3", "--n", str(a.n), "--phi", "0.3", "--seed", "1", "--out",
                    "loose.h5", "--force"], cwd=work, check=True)
    jobs = {
        "compact": lambda b, out: [str(b / "compact"), "loose.h5", "--phi", "0.75", "--stop-at-jamming", "--mu", "0.1",
                                   *q, "--out", out],
        "triaxial": lambda b, out: [str(b / "deform"), "dense.h5", "--mode", "triaxial", "--mu", "0.5", "--strain",
                                    str(a.strain), "--increment", "4e-4", "--tolerance", "5e-2", *q, "--out", out],
    }
    # The triaxial input, made once by the new build (both builds deform the same packing).
    subprocess.run(jobs["compact"](a.new, "dense.h5"), cwd=work, check=True)
    rows = []
    for job, cmd in jobs.items():
        times = {"old": [], "new": []}
        digests = {}
        for r in range(a.repeats):
            for build, b in (("old", a.old), ("new", a.new)):
                out = f"{job}_{build}.h5"
                times[build].append(run_cpu(cmd(b, out), work))
                digests[build] = digest(work / out)
        med = {k: statistics.median(v) for k, v in times.items()}
        for build in ("old", "new"):
            rows.append((job, build, " ".join(f"{t:.2f}" for t in times[build]), med[build]))
        rows.append((job, "new/old", "", med["new"] / med["old"]))
        rows.append((job, "identical", "yes" if digests["old"] == digests["new"] else "NO", None))
    print(f"{a.n} spheres, one thread, {a.repeats} repeats interleaved; CPU seconds (user + system)")
    print(f"{'job':10s} {'build':10s} {'repeats':28s} median")
    for job, build, reps, med in rows:
        print(f"{job:10s} {build:10s} {reps:28s} " + ("" if med is None else f"{med:.3f}"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
