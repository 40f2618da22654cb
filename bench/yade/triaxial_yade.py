# -*- coding: utf-8 -*-
"""NOT YET A VALID REFERENCE (session 10): with these settings the lateral stress control
oscillates. 1000 spheres (our j1000 packing, mu 0.5, I = 1e-3) reached 1 % axial strain in 10 000
steps, 5.3 s CPU, but p / P swung between 0.41 and 3.4 (a triaxial state at q/p ~ 0.95 has
p / P ~ 1.45) and the unbalanced force between 0.004 and 0.35. Tune the cell control (growDamping,
the lateral rate cap, dynCell = False with a stiffness estimate) before comparing curves or times;
it is not wired into `make bench`.

YADE twin of `deform --mode triaxial --mu MU` (issue 7, benchmark 3, second job): triaxial
compression of one of our jammed packings (the final state of `compact --stop-at-jamming`), axial
strain imposed along z at a constant rate, lateral stresses sigma_xx = sigma_yy = P held by
PeriTriaxController, Coulomb friction mu, quasi-static at inertial number I <= --inertial.

Run inside YADE (Debian package `yade`):
    yade -n -x -j1 bench/yade/triaxial_yade.py --in dense.h5 --out yade.json [--mu 0.5]
        [--strain 0.1] [--pressure 4e-5] [--inertial 1e-3]

Units as bench/yade/compact_yade.py: FrictMat(young=1, poisson=0.8) gives k_n = 1 (= ours) and
k_s = 0.8 k_n (= our k_t / k_n), frictionAngle = atan(mu), density 1. The packing's positions,
radii and cell are ours; it starts without contact history (ours starts from the frictionless
compaction too, whose tangential forces are zero).

Strain rate: the axial rate is chosen so that I = eps_dot d sqrt(rho / P) = --inertial (d = 2 R),
the lateral axes follow the stress goal at most 10x that rate. Axial strain is YADE's log strain,
the same as ours to O(strain^2) (ours records the engineering F - I per increment and sums it).

Output (JSON): wall and CPU seconds, steps, and the curves every --every steps: axial strain,
q/p = (sigma_zz - (sigma_xx + sigma_yy) / 2) / p, eps_v = ln V / V0, p / P, the unbalanced force
(YADE's mean definition) and Z.
"""
import argparse
import json
import math
import resource
import sys
import time

import numpy as np

ap = argparse.ArgumentParser(prog="triaxial_yade.py")
ap.add_argument("--in", dest="inp", required=True, help="jammed packing from our `compact` (H5MD)")
ap.add_argument("--mu", type=float, default=0.5)
ap.add_argument("--strain", type=float, default=0.10, help="axial compression to reach")
ap.add_argument("--pressure", type=float, default=4e-5)
ap.add_argument("--inertial", type=float, default=1e-3)
ap.add_argument("--damping", type=float, default=0.2, help="NewtonIntegrator local damping")
ap.add_argument("--every", type=int, default=200, help="record the curves every this many steps")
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


def record():
    s = triax.stress
    p = -(s[0] + s[1] + s[2]) / 3.0
    q = -s[2] + 0.5 * (s[0] + s[1])
    z = 2.0 * sum(1 for i in O.interactions if i.isReal and i.phys.normalForce.norm() > 0) / len(O.bodies)
    rows.append(dict(step=int(O.iter), strain=-float(triax.strain[2]), ratio=q / p if p > 0 else 0.0,
                     ev=math.log(O.cell.volume / V0), p_over_P=p / P, unbalanced=float(utils.unbalancedForce()),
                     z=z))


O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb()], verletDist=0.05 * d / 2),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                    [Law2_ScGeom_FrictPhys_CundallStrack()]),
    # stressMask 3: x and y stress-controlled (goal -P), z strain-controlled (goal -strain).
    PeriTriaxController(label="triax", goal=(-P, -P, -args.strain), stressMask=3, dynCell=True,
                        maxStrainRate=(10 * rate, 10 * rate, rate), maxUnbalanced=10.0, relStressTol=1e-3,
                        globUpdate=5, doneHook="O.pause()"),
    NewtonIntegrator(damping=args.damping),
    PyRunner(iterPeriod=args.every, command="record()"),
]
O.dt = 0.5 * PWaveTimeStep()

t_wall = time.time()
ru0 = resource.getrusage(resource.RUSAGE_SELF)
max_steps = int(5 * args.strain / (rate * O.dt)) + 10000
while -triax.strain[2] < args.strain and O.iter < max_steps:
    O.run(5000, True)
    print("triaxial_yade: step %d strain %.4f" % (O.iter, -triax.strain[2]), flush=True)
wall = time.time() - t_wall
ru = resource.getrusage(resource.RUSAGE_SELF)
cpu = ru.ru_utime + ru.ru_stime - (ru0.ru_utime + ru0.ru_stime)
res = dict(code="yade", n=len(O.bodies), mu=args.mu, pressure=P, inertial=args.inertial, strain_rate=rate,
           dt=float(O.dt), steps=int(O.iter), wall_s=wall, cpu_s=cpu, strain_reached=-float(triax.strain[2]),
           peak_rss_mib=ru.ru_maxrss / 1024.0, rows=rows)
print("YADE_RESULT " + json.dumps({k: v for k, v in res.items() if k != "rows"}))
if args.out:
    with open(args.out, "w") as fh:
        json.dump(res, fh, indent=1)
