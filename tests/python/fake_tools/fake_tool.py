#!/usr/bin/python3
"""SYNTHETIC stand-ins for compact, deform, conduct and rdf (invoked through symlinks named so).

They accept the real tools' command lines (as the workflow builds them) and write files in the
real layout, stamped with provenance tool "synthetic-<name>", so every figure made from them says
SYNTHETIC DATA. Physics is NOT simulated: curves are smooth functions of the parameters plus seeded
noise; rdf is a real histogram of the input positions. Used only to exercise the workflow and
the analysis while the C++ tools are being written; tests use them only for tools missing in
build/bin.
"""
import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "..", "..", "analysis"))
from granular_analysis import io  # noqa: E402

TOOL = os.path.basename(sys.argv[0])


def common(p):
    p.add_argument("--out", "-o", required=True)
    p.add_argument("--log-level", default="info")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--force", action="store_true")


def prov(args, parents):
    return {"tool": f"synthetic-{TOOL}", "version": "0", "git_describe": "synthetic",
            "command_line": " ".join(sys.argv), "options": json.dumps(vars(args)), "parents": json.dumps(parents)}


def last_state(ds):
    return ds["position"].values[-1], ds["radius"].values, ds["edges"].values[-1]


def neighbour_contacts(x, r, h, scale=1.02):
    """Pairs closer than scale*(Ri+Rj) under the minimum image (brute force)."""
    hinv = np.linalg.inv(h)
    n, d = x.shape
    ii, jj, shifts = [], [], []
    for i in range(n):
        dx = x - x[i]
        s = dx @ hinv
        sh = -np.round(s)
        l = dx + sh @ h
        dist = np.linalg.norm(l, axis=1)
        for j in np.nonzero((dist < scale * (r + r[i])) & (np.arange(n) > i))[0]:
            ii.append(i)
            jj.append(j)
            shifts.append(sh[j].astype(int))
    return np.array(ii, int), np.array(jj, int), np.array(shifts, int).reshape(-1, d)


def compact(argv):
    p = argparse.ArgumentParser()
    p.add_argument("input")
    p.add_argument("--phi", type=float, required=True)
    p.add_argument("--pressure", type=float, default=4e-5)
    p.add_argument("--mu", type=float, default=0.0)
    common(p)
    a, _ = p.parse_known_args(argv)
    ds = io.load(a.input)
    x, r, h = last_state(ds)
    d = x.shape[1]
    vol = np.sum(np.pi * r ** 2) if d == 2 else np.sum(4 / 3 * np.pi * r ** 3)
    f_total = (vol / a.phi / abs(np.linalg.det(h))) ** (1 / d)
    # shrink in stages, relaxing overlaps by steepest descent on the harmonic overlap energy
    # (all pairs, minimum image): a crude soft-sphere compaction, NOT the paper's algorithm
    for stage in range(1, 41):
        f = f_total ** (stage / 40) / f_total ** ((stage - 1) / 40)
        x, h = x * f, h * f
        hinv = np.linalg.inv(h)
        for _ in range(60 if stage < 40 else 3000):
            dx = x[None, :, :] - x[:, None, :]
            dx -= np.round(dx @ hinv) @ h
            dist = np.linalg.norm(dx, axis=-1) + np.eye(len(r)) * 1e9
            ov = np.clip(r[:, None] + r[None, :] - dist, 0, None)
            if ov.max() < (1e-3 if stage < 40 else 2e-4):
                break
            x = x - 0.4 * np.einsum("ij,ijk->ik", ov / dist, dx)
    i, j, sh = neighbour_contacts(x, r, h, 1.0)
    m = len(i)
    dx = x[j] + sh @ h - x[i]
    overlap = np.clip(r[i] + r[j] - np.linalg.norm(dx, axis=1), 0, None)
    fr = {"step": 0, "time": 0.0, "edges": h, "position": x,
          "contacts": {"i": i, "j": j, "shift": sh, "normal_force": overlap * a.pressure / max(overlap.mean(), 1e-12),
                       "tangential_force": np.zeros((m, d)), "sliding": np.zeros(m, np.uint8)}}
    io.write(a.out, {"kind": "state", "dim": d, "radius": r, "frames": [fr], "provenance": prov(a, [a.input]),
                     "parameters": {"solid_fraction": a.phi}})


def deform(argv):
    p = argparse.ArgumentParser()
    p.add_argument("input")
    p.add_argument("--mode", required=True)
    p.add_argument("--strain", type=float, required=True)
    p.add_argument("--mu", type=float, default=0.0)
    p.add_argument("--pressure", type=float, default=4e-5)
    p.add_argument("--lambda", dest="lam", type=float, default=0.0)
    p.add_argument("--increment", type=float, default=1e-3)
    p.add_argument("--tolerance", type=float, default=1e-6)
    p.add_argument("--snapshot-every", type=int, default=10)
    p.add_argument("--solver", default="ldlt")
    common(p)
    a, _ = p.parse_known_args(argv)
    ds = io.load(a.input)
    x, r, h = last_state(ds)
    d = x.shape[1]
    seed = abs(hash((a.input, a.mu, a.lam, a.mode))) % 2 ** 31
    rng = np.random.default_rng(seed)
    vol = np.sum(np.pi * r ** 2) if d == 2 else np.sum(4 / 3 * np.pi * r ** 3)
    phi0 = vol / abs(np.linalg.det(h))
    nstep = int(round(a.strain / a.increment))
    e = np.linspace(0, a.strain, nstep + 1)
    noise = lambda s: np.concatenate([[0], np.cumsum(rng.normal(0, s, nstep))])  # noqa: E731
    dil = (0.8 * a.mu + 6 * (phi0 - 0.57)) * (1 - np.exp(-e / 0.03)) * 0.1 - 0.01 * (0.6 - phi0) * e / 0.05
    eps_v = dil + noise(2e-4)
    ratio = (0.5 + 1.5 * a.mu + 0.2 * a.lam) * (1 - np.exp(-e / 0.01)) * (1 + (phi0 - 0.56) * 3 * np.exp(-e / 0.05)) + noise(5e-3)
    z0 = 6.0 if a.mu == 0 else 5.5
    z = z0 - (1.5 + 2 * a.mu) * (1 - np.exp(-e / 0.01)) + noise(0.02)
    phi = phi0 * np.exp(-eps_v)
    p = np.full_like(e, a.pressure) * (1 + rng.normal(0, 0.01, e.size))
    stress = np.zeros((e.size, d, d))
    for k in range(d):
        stress[:, k, k] = p * (1 - ratio / 3)
    stress[:, -1, -1] = p * (1 + 2 * ratio / 3) if d == 3 else p * (1 + ratio / 2)
    aniso = 1 + 0.6 * ratio / 2
    fabric = np.zeros_like(stress)
    for k in range(d):
        fabric[:, k, k] = 1 / (d - 1 + aniso)
    fabric[:, -1, -1] = aniso / (d - 1 + aniso)
    steps = np.arange(e.size)
    obs = {"strain": (steps, e, e), "volumetric_strain": (steps, e, eps_v), "stress_ratio": (steps, e, ratio),
           "pressure": (steps, e, p), "coordination": (steps, e, z), "coordination_nonrattler": (steps, e, z + 0.3),
           "solid_fraction": (steps, e, phi), "stress": (steps, e, stress), "fabric": (steps, e, fabric),
           "converged": (steps, e, np.ones(e.size, np.uint8)), "iterations": (steps, e, np.full(e.size, 3))}
    c0 = io.contacts_of_frame(ds, -1)
    i, j, sh = c0["contact_i"].values, c0["contact_j"].values, c0["contact_shift"].values
    f0 = c0["normal_force"].values
    frames = []
    for k in range(0, e.size, a.snapshot_every):
        m = len(i)
        frames.append({"step": k, "time": e[k], "edges": h, "position": x,
                       "contacts": {"i": i, "j": j, "shift": sh, "normal_force": f0 * rng.uniform(0.5, 1.5, m),
                                    "tangential_force": np.zeros((m, d)), "sliding": np.zeros(m, np.uint8)}})
    io.write(a.out, {"kind": "run", "dim": d, "radius": r, "frames": frames, "observables": obs,
                     "provenance": prov(a, [a.input])})


def conduct(argv):
    p = argparse.ArgumentParser()
    p.add_argument("input")
    p.add_argument("--law", default="constant")
    common(p)
    a, _ = p.parse_known_args(argv)
    ds = io.load(a.input)
    d = ds.attrs["dim"]
    nf = ds.sizes["frame"]
    steps = ds["frame_step"].values
    t = ds["frame_time"].values
    fab = io.observable(ds, "fabric").values if io.has_observable(ds, "fabric") else np.tile(np.eye(d) / d, (nf, 1, 1))
    idx = np.searchsorted(ds["step"].values, steps) if "step" in ds else np.arange(nf)
    rng = np.random.default_rng(1)
    kmf = np.zeros((nf, d, d))
    for k in range(nf):
        kmf[k] = fab[idx[k]] * 1e3 * (1 + rng.normal(0, 0.02))
    kex = kmf * 0.7
    obs = {"conductivity_exact": (steps, t, kex), "conductivity_mean_field": (steps, t, kmf),
           "conductivity_mean_field_uniform": (steps, t, 0.9 * kmf),
           "conducting_contacts": (steps, t, np.full(nf, 100.0)),
           "spanning_cluster_particles": (steps, t, np.full(nf, 40.0))}
    x, r, h = last_state(ds)
    frames = []
    for k in range(nf):
        c = io.contacts_of_frame(ds, k)
        m = c.sizes["contact"]
        frames.append({"step": int(steps[k]), "time": float(t[k]), "edges": ds["edges"].values[k],
                       "position": ds["position"].values[k],
                       "contacts": {"i": c["contact_i"].values, "j": c["contact_j"].values,
                                    "shift": c["contact_shift"].values, "normal_force": c["normal_force"].values,
                                    "tangential_force": c["tangential_force"].values, "sliding": c["sliding"].values,
                                    "conductance": np.maximum(c["normal_force"].values, 0) ** (1 / 3)}})
        _ = m
    io.write(a.out, {"kind": "conductivity", "dim": d, "radius": r, "frames": frames, "observables": obs,
                     "provenance": prov(a, [a.input])})


def rdf(argv):
    p = argparse.ArgumentParser()
    p.add_argument("inputs", nargs="+")
    p.add_argument("--rmax", type=float, required=True)
    p.add_argument("--bins", type=int, required=True)
    common(p)
    a, _ = p.parse_known_args(argv)
    edges = np.linspace(0, a.rmax, a.bins + 1)
    gs = []
    for path in a.inputs:
        ds = io.load(path)
        x, r, h = last_state(ds)
        dmean = 2 * r.mean()
        n, d = x.shape
        hinv = np.linalg.inv(h)
        dx = x[:, None, :] - x[None, :, :]
        dx = dx - np.round(dx @ hinv) @ h
        dist = np.linalg.norm(dx, axis=-1)[np.triu_indices(n, 1)] / dmean
        cnt = np.histogram(dist, edges)[0]
        vol = abs(np.linalg.det(h)) / dmean ** d
        shell = np.pi * (edges[1:] ** 2 - edges[:-1] ** 2) if d == 2 else 4 / 3 * np.pi * (edges[1:] ** 3 - edges[:-1] ** 3)
        gs.append(cnt / (0.5 * n * (n / vol) * shell))
    gs = np.array(gs)
    g = gs.mean(0)
    err = gs.std(0, ddof=1) / np.sqrt(len(gs)) if len(gs) > 1 else np.zeros_like(g)
    io.write(a.out, {"kind": "rdf", "dim": 3, "provenance": prov(a, list(a.inputs)),
                     "tables": {"rdf": {"r": 0.5 * (edges[1:] + edges[:-1]), "g": g, "g_stderr": err,
                                        "counts": gs.sum(0)}}})


if __name__ == "__main__":
    {"compact": compact, "deform": deform, "conduct": conduct, "rdf": rdf}[TOOL](sys.argv[1:])
    print(f"{TOOL}: SYNTHETIC stand-in wrote output", file=sys.stderr)
