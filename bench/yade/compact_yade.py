# -*- coding: utf-8 -*-
"""YADE twin of `compact --pressure 4e-5`: isotropic frictionless compaction of a
periodic packing of monodisperse spheres to P R / k_n = 4e-5 with PeriTriaxController.

Run inside YADE (Debian package `yade`):
    yade -n -x -j1 bench/yade/compact_yade.py --in loose.h5 --out yade.json [--pressure 4e-5]
        [--inertial 1e-3] [--unbalanced 1e-4] [--max-steps 3000000]
`--in` is a loose packing written by our `pack` (H5MD): YADE starts from exactly the same
positions, radii and cell. Without `--in`, `--n N --phi0 0.30` makes a YADE cloud instead.

Unit mapping (ours: R = 1, k_n = 1, normal force = k_n * overlap, no cohesion):
  FrictMat(young=E, poisson=nu, frictionAngle=0, density=rho) with Ip2_FrictMat_FrictMat_FrictPhys
  gives, for two spheres of radii R1, R2,
      kn = 2 E R1 E R2 / (E R1 + E R2)  (= E R for equal radii),  ks = nu kn,
  and Law2_ScGeom_FrictPhys_CundallStrack gives Fn = kn * penetrationDepth (linear, no tension).
  With R = 1 and E = 1: kn = 1 = our k_n, so forces and stresses are in our units directly and
  the target stress is goal = -P (YADE: compression negative). nu = 0.8 = our k_t / k_n (irrelevant
  here: frictionAngle = 0 caps every shear force at 0). The script checks kn == 1 on the contacts.
  The density rho only sets the time scale of the dynamics (rho = 1: mass 4 pi / 3).

Quasi-static criterion: inertial number I = |eps_dot| d sqrt(rho / P), d = 2 R, eps_dot the cell
strain rate (PeriTriaxController.strainRate, its largest component). maxStrainRate is set so that
I <= --inertial (default 1e-3) at the target pressure, and the strain rate is sampled every 100 steps
during the run: the JSON reports the largest I seen (I_max, with the target P) and the largest I
once the packing carries p >= P / 2 (with the actual p).

Cell control: dynCell = True (the cell has the total particle mass as inertia, growDamping 0.25,
strain rate capped as above). dynCell = False, the stiffness-based control, was tried first: it is
bang-bang at the rate cap and left p/P at 0.94 with unbalanced force 0.09 for > 150 000 steps.

Stop: PeriTriaxController's doneHook, i.e. every stress component within relStressTol (1e-3) of P and
unbalancedForce() < --unbalanced (YADE's mean resultant / mean contact force, default 1e-4).

Output (JSON): wall and CPU seconds of the run (scene set-up excluded), steps, phi, p/P, Z and Z
without rattlers (rattler: fewer than 4 force-bearing contacts, removed recursively, the same rule as
our `measure`), rattlers, mean overlap / R, unbalanced force (mean, as YADE defines it, and max over
particles of |F| / mean contact force, our convergence measure), I_max.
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

ap = argparse.ArgumentParser(prog="compact_yade.py")
ap.add_argument("--in", dest="inp", default=None, help="loose packing from our `pack` (H5MD)")
ap.add_argument("--n", type=int, default=1000)
ap.add_argument("--phi0", type=float, default=0.30)
ap.add_argument("--seed", type=int, default=1)
ap.add_argument("--pressure", type=float, default=4e-5)
ap.add_argument("--inertial", type=float, default=1e-3, help="largest inertial number")
ap.add_argument("--unbalanced", type=float, default=1e-4, help="maxUnbalanced of PeriTriaxController")
ap.add_argument("--rel-stress-tol", type=float, default=1e-3)
ap.add_argument("--damping", type=float, default=0.2, help="NewtonIntegrator local damping")
ap.add_argument("--grow-damping", type=float, default=0.25, help="PeriTriaxController growDamping (cell)")
ap.add_argument("--max-steps", type=int, default=3_000_000)
ap.add_argument("--out", default=None, help="JSON result (default: stdout only)")
ap.add_argument("--dump", default=None, help="also write the final positions/radii/cell (.npz)")
args = ap.parse_args(sys.argv[1:])

E, NU, RHO = 1.0, 0.8, 1.0
P = args.pressure

O.reset()
O.periodic = True
if args.inp:
    import h5py
    with h5py.File(args.inp, "r") as f:
        tr = f["particles/trajectory"]
        pos = np.asarray(tr["position/value"][-1], dtype=float)
        rad = np.asarray(tr["radius"][...], dtype=float)
        edges = np.asarray(tr["box/edges/value"][-1], dtype=float)  # cell vectors as rows
    if pos.shape[1] != 3:
        raise SystemExit("compact_yade.py: 3D packings only")
    # YADE's hSize has the cell vectors as columns.
    O.cell.hSize = Matrix3(*[float(edges[j, i]) for i in range(3) for j in range(3)])
    mat = O.materials.append(FrictMat(young=E, poisson=NU, frictionAngle=0.0, density=RHO))
    for x, r in zip(pos, rad):
        O.bodies.append(sphere(Vector3(*map(float, x)), float(r), material=mat))
else:
    L = (args.n * 4.0 / 3.0 * math.pi / args.phi0) ** (1.0 / 3.0)
    O.cell.hSize = Matrix3(L, 0, 0, 0, L, 0, 0, 0, L)
    mat = O.materials.append(FrictMat(young=E, poisson=NU, frictionAngle=0.0, density=RHO))
    sp = pack.SpherePack()
    sp.makeCloud(Vector3(0, 0, 0), O.cell.refSize, 1.0, 0.0, args.n, periodic=True, seed=args.seed)
    for c, r in sp:
        O.bodies.append(sphere(c, r, material=mat))

n = len(O.bodies)
radii = np.array([b.shape.radius for b in O.bodies])
d = 2.0 * float(radii.mean())
rate = args.inertial / (d * math.sqrt(RHO / P))  # largest strain rate with I <= args.inertial

done = {"flag": False}


def finished():
    done["flag"] = True
    O.pause()


samples = {"I_max": 0.0, "I_loaded_max": 0.0, "p_max": 0.0}


def sample():
    sr = max(abs(triax.strainRate[0]), abs(triax.strainRate[1]), abs(triax.strainRate[2]))
    s = triax.stress
    p = -(s[0] + s[1] + s[2]) / 3.0
    samples["I_max"] = max(samples["I_max"], sr * d * math.sqrt(RHO / P))
    samples["p_max"] = max(samples["p_max"], p)
    if p >= 0.5 * P:
        samples["I_loaded_max"] = max(samples["I_loaded_max"], sr * d * math.sqrt(RHO / p))


O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb()], verletDist=0.05 * d / 2),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                    [Law2_ScGeom_FrictPhys_CundallStrack()]),
    PeriTriaxController(label="triax", goal=(-P, -P, -P), stressMask=7, dynCell=True, growDamping=args.grow_damping,
                        maxStrainRate=(rate, rate, rate), maxUnbalanced=args.unbalanced,
                        relStressTol=args.rel_stress_tol, globUpdate=5, doneHook="finished()"),
    NewtonIntegrator(damping=args.damping),
    PyRunner(iterPeriod=100, command="sample()"),
]
O.dt = 0.5 * PWaveTimeStep()

t_wall = time.time()
t_cpu = resource.getrusage(resource.RUSAGE_SELF)
t_cpu = t_cpu.ru_utime + t_cpu.ru_stime
chunk = 20000
vol_p = float(np.sum(4.0 / 3.0 * math.pi * radii ** 3))
while not done["flag"] and O.iter < args.max_steps:
    O.run(min(chunk, args.max_steps - O.iter), True)
    s = triax.stress
    print("compact_yade: step %d phi %.5f p/P %.4g unbalanced %.3g strain rate %.3g" %
          (O.iter, vol_p / O.cell.volume, -(s[0] + s[1] + s[2]) / 3.0 / P, utils.unbalancedForce(),
           max(abs(x) for x in triax.strainRate)), flush=True)
wall = time.time() - t_wall
ru = resource.getrusage(resource.RUSAGE_SELF)
cpu = ru.ru_utime + ru.ru_stime - t_cpu

# Final state measures.
vol = O.cell.volume
phi = float(np.sum(4.0 / 3.0 * math.pi * radii ** 3) / vol)
stress = utils.getStress()
p = -float(stress.trace()) / 3.0
pairs, overlaps, fn, kn = [], [], [], []
for i in O.interactions:
    if not i.isReal or i.geom.penetrationDepth <= 0:
        continue
    f = i.phys.normalForce.norm()
    if f <= 0:
        continue
    pairs.append((i.id1, i.id2))
    overlaps.append(i.geom.penetrationDepth)
    fn.append(f)
    kn.append(i.phys.kn)
z, z_nonrattler, n_rattlers = rattlers.coordination(pairs, n)
mean_f = float(np.mean(fn)) if fn else 0.0
resultant = np.array([O.forces.f(b.id).norm() for b in O.bodies])
res = {
    "code": "yade",
    "version": str(version) if "version" in globals() else "",
    "threads": int(O.numThreads) if hasattr(O, "numThreads") else 1,
    "n": n,
    "pressure_target": P,
    "pressure": p,
    "p_over_P": p / P,
    "converged": bool(done["flag"]),
    "steps": int(O.iter),
    "dt": float(O.dt),
    "wall_s": wall,
    "cpu_s": cpu,
    "ms_per_step": 1e3 * wall / max(1, O.iter),
    "phi": phi,
    "contacts": int(len(pairs)),
    "z": z,
    "z_nonrattler": z_nonrattler,
    "rattlers": int(n_rattlers),
    "mean_overlap": float(np.mean(overlaps)) if overlaps else 0.0,
    "unbalanced_mean": float(utils.unbalancedForce()),
    "unbalanced_max": float(resultant.max() / mean_f) if mean_f > 0 else float("nan"),
    "kn_min": float(min(kn)) if kn else float("nan"),
    "kn_max": float(max(kn)) if kn else float("nan"),
    "inertial_max": samples["I_max"],
    "inertial_loaded_max": samples["I_loaded_max"],
    "max_strain_rate": rate,
    "damping": args.damping,
    "max_unbalanced": args.unbalanced,
    "rel_stress_tol": args.rel_stress_tol,
    "peak_rss_mib": ru.ru_maxrss / 1024.0,
}
if kn and not (abs(res["kn_min"] - 1.0) < 1e-9 and abs(res["kn_max"] - 1.0) < 1e-9):
    print("compact_yade.py: WARNING kn is not 1 on every contact:", res["kn_min"], res["kn_max"])
print("YADE_RESULT " + json.dumps(res))
if args.out:
    with open(args.out, "w") as fh:
        json.dump(res, fh, indent=1)
if args.dump:
    np.savez(args.dump, pos=np.array([list(b.state.pos) for b in O.bodies]), radius=radii,
             hsize=np.array([[O.cell.hSize[i, j] for j in range(3)] for i in range(3)]))
