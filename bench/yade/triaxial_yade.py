# -*- coding: utf-8 -*-
"""YADE twin of `deform --mode triaxial --mu MU`: triaxial
compression of one of our jammed packings (the final state of `compact --stop-at-jamming`), axial
strain imposed along z at a constant rate, lateral stresses sigma_xx = sigma_yy = P held by
PeriTriaxController, Coulomb friction mu, quasi-static at inertial number I <= --inertial.
Driven by bench/yade_triaxial_compare.py, which runs ours on the same packing.

Run inside YADE (Debian package `yade`):
    yade -n -x -j1 bench/yade/triaxial_yade.py --in dense.h5 --out yade.json [--mu 0.5]
        [--strain 0.1] [--pressure 4e-5] [--inertial 1e-3] [--mass 10]

Units as bench/yade/compact_yade.py: FrictMat(young=1, poisson=0.8) gives k_n = 1 (= ours) and
k_s = 0.8 k_n (= our k_t / k_n), frictionAngle = atan(mu), density 1. The packing's positions,
radii and cell are ours; it starts without contact history (ours starts from the frictionless
compaction too, whose tangential forces are zero).

Strain rate: the axial rate is chosen so that I = eps_dot d sqrt(rho / P) = --inertial (d = 2 R).
Axial strain is YADE's log strain; ours sums the per-increment engineering strains, the same to
O(increment^2).

Lateral control: PeriTriaxController with dynCell (the cell strain rate is accelerated by the stress
error divided by --mass, with growDamping). With YADE's default mass, the particles' total mass
(4189 at 1000 spheres), the lateral stress swung between 0 and 3.3 P (p/P between 0.41 and 3.4); the cell responds in sqrt(mass / C), C ~ 0.3 k_n / R the packing's stiffness, ~120 time
units, while the compression changes the stress by ~P every ~30. Measured at 1000 spheres, I = 1e-3,
1 % strain, lateral stress after the first 0.2 %: mass 640: 0.45-1.54 P; 160: 0.87-1.15 P; 40:
0.91-1.02 P; 10: 0.994-1.008 P (the default; growDamping 0.25 or 0.8 and a lateral rate cap of 2 or 10
times the axial rate made no difference there).

Output (JSON): wall and CPU seconds, steps, phi0, and the curves about every 2.5e-4 of axial strain:
axial strain, q/p = (sigma_zz - (sigma_xx + sigma_yy) / 2) / p, eps_v = ln V / V0, p / P,
lateral stress / P, the unbalanced force (YADE's mean definition), Z and Z without rattlers (fewer than
4 force-bearing contacts, removed recursively, as our `measure`).
"""
import argparse
import json
import math
import os
import resource
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))  # YADE runs this file as argv[0]
import rattlers  # noqa: E402

ap = argparse.ArgumentParser(prog="triaxial_yade.py")
ap.add_argument("--in", dest="inp", required=True, help="jammed packing from our `compact` (H5MD)")
ap.add_argument("--mu", type=float, default=0.5)
ap.add_argument("--strain", type=float, default=0.10, help="axial compression to reach")
ap.add_argument("--pressure", type=float, default=4e-5)
ap.add_argument("--inertial", type=float, default=1e-3)
ap.add_argument("--damping", type=float, default=0.2, help="NewtonIntegrator local damping")
ap.add_argument("--mass", type=float, default=10.0, help="PeriTriaxController cell mass (docstring)")
ap.add_argument("--grow-damping", type=float, default=0.25, help="PeriTriaxController growDamping")
ap.add_argument("--lateral-factor", type=float, default=10.0, help="lateral strain rate cap / axial rate")
ap.add_argument("--every", type=int, default=0, help="record every this many steps (0: every 2.5e-4 strain)")
ap.add_argument("--out", default=None)
args = ap.parse_args(sys.argv[1:])

E, NU, RHO = 1.0, 0.8, 1.0
P = args.pressure

import h5py  # noqa: E402  (inside YADE's interpreter)

with h5py.File(args.inp, "r") as f:
    tr = f["particles/trajectory"]
    pos = np.asarray(tr["position/value"][-1], dtype=float)
    rad = np.asarray(tr["radius"][...], dtype=float)
    edges = np.asarray(tr["box/edges/value"][-1], dtype=float)
if pos.shape[1] != 3:
    raise SystemExit("triaxial_yade.py: 3D packings only")

O.reset()
O.periodic = True
O.cell.hSize = Matrix3(*[float(edges[j, i]) for i in range(3) for j in range(3)])
mat = O.materials.append(FrictMat(young=E, poisson=NU, frictionAngle=math.atan(args.mu), density=RHO))
for x, r in zip(pos, rad):
    O.bodies.append(sphere(Vector3(*map(float, x)), float(r), material=mat))

d = 2.0 * float(rad.mean())
rate = args.inertial / (d * math.sqrt(RHO / P))
V0 = O.cell.volume
rows = []


def coordination():
    """(Z, Z without rattlers) from the force-bearing contacts."""
    pairs = [(i.id1, i.id2) for i in O.interactions if i.isReal and i.phys.normalForce.norm() > 0]
    z, z_nr, _ = rattlers.coordination(pairs, len(O.bodies))
    return z, z_nr


def record():
    s = triax.stress
    p = -(s[0] + s[1] + s[2]) / 3.0
    q = -s[2] + 0.5 * (s[0] + s[1])
    z, z_nr = coordination()
    rows.append(dict(step=int(O.iter), strain=-float(triax.strain[2]), ratio=q / p if p > 0 else 0.0,
                     ev=math.log(O.cell.volume / V0), p_over_P=p / P, lateral_over_P=-0.5 * (s[0] + s[1]) / P,
                     unbalanced=float(utils.unbalancedForce()), z=z, z_nonrattler=z_nr))


O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb()], verletDist=0.05 * d / 2),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                    [Law2_ScGeom_FrictPhys_CundallStrack()]),
    # stressMask 3: x and y stress-controlled (goal -P), z strain-controlled (goal -strain).
    PeriTriaxController(label="triax", goal=(-P, -P, -args.strain), stressMask=3, dynCell=True,
                        growDamping=args.grow_damping, mass=args.mass,
                        maxStrainRate=(args.lateral_factor * rate, args.lateral_factor * rate, rate), maxUnbalanced=10.0, relStressTol=1e-3,
                        globUpdate=5, doneHook="O.pause()"),
    NewtonIntegrator(damping=args.damping),
]
O.dt = 0.5 * PWaveTimeStep()
every = args.every or max(50, int(2.5e-4 / (rate * O.dt)))
O.engines = O.engines + [PyRunner(iterPeriod=every, command="record()")]
phi0 = float(np.sum(4.0 / 3.0 * np.pi * rad ** 3)) / V0
O.run(1, True)  # the collider's first pass makes the contacts: the curves start from the jammed state
record()

t_wall = time.time()
ru0 = resource.getrusage(resource.RUSAGE_SELF)
max_steps = int(5 * args.strain / (rate * O.dt)) + 10000
while -triax.strain[2] < args.strain and O.iter < max_steps:
    O.run(5000, True)
    print("triaxial_yade: step %d strain %.4f" % (O.iter, -triax.strain[2]), flush=True)
wall = time.time() - t_wall
ru = resource.getrusage(resource.RUSAGE_SELF)
cpu = ru.ru_utime + ru.ru_stime - (ru0.ru_utime + ru0.ru_stime)
record()
res = dict(code="yade", n=len(O.bodies), mu=args.mu, pressure=P, inertial=args.inertial, strain_rate=rate,
           cell_mass=args.mass, grow_damping=args.grow_damping, phi0=phi0,
           dt=float(O.dt), steps=int(O.iter), wall_s=wall, cpu_s=cpu, strain_reached=-float(triax.strain[2]),
           peak_rss_mib=ru.ru_maxrss / 1024.0, rows=rows)
print("YADE_RESULT " + json.dumps({k: v for k, v in res.items() if k != "rows"}))
if args.out:
    with open(args.out, "w") as fh:
        json.dump(res, fh, indent=1)
