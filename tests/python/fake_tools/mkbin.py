#!/usr/bin/python3
"""mkbin.py REAL_BIN[:REAL_BIN2...] OUT_DIR: a bin dir with the real tools where built (first
directory of the search path that has it), SYNTHETIC stand-ins otherwise.

Prints the names of the stand-ins used (one line, space separated; empty when all are real).
GRANULAR_STAND_IN=compact,deform forces stand-ins for those tools even where built (a demo of the
workflow's plumbing without them); the workflow test ignores it and runs every real tool.
"""
import os
import sys

TOOLS = ("pack", "shuffle", "compact", "deform", "conduct", "rdf")
FAKEABLE = ("compact", "deform", "conduct", "rdf")


def make(real_bin: str, out: str) -> list[str]:
    os.makedirs(out, exist_ok=True)
    fake = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fake_tool.py")
    used = []
    forced = {t for t in os.environ.get("GRANULAR_STAND_IN", "").split(",") if t}
    for t in TOOLS:
        dst = os.path.join(out, t)
        if os.path.lexists(dst):
            os.remove(dst)
        found = [os.path.join(d, t) for d in real_bin.split(":") if os.access(os.path.join(d, t), os.X_OK)]
        src = found[0] if found and t not in forced else ""
        if src:
            os.symlink(os.path.abspath(src), dst)
        elif t in FAKEABLE:
            os.symlink(fake, dst)
            used.append(t)
    return used


if __name__ == "__main__":
    print(" ".join(make(sys.argv[1], sys.argv[2])))
