#!/usr/bin/env bash
# Solvers on compacted packings: the paper's relaxation, CG, LDLT and CHOLMOD on the first
# Newton system of a shear increment, frictionless (3 DOF per sphere) and with every contact sticking (mu = inf, 6 DOF: the paper's
# elastic K; a finite mu makes the fresh, forceless contacts slide and K non-symmetric).
# Packings: pack + compact --stop-at-jamming at P = 4e-5 for each N of GRANULAR_SOLVER_N
# (default 100 1000 3000), plus the 1000-sphere packing tiled 2^3 and 3^3 (8 000, 27 000: a jammed
# periodic packing tiled is a jammed packing; same local structure, larger K).
# Output: bench/results/solvers.csv. Usage: bench/solvers.sh BIN_DIR [--quick]
source "$(dirname "$0")/common/setup.sh"
sizes=${GRANULAR_SOLVER_N:-100 1000 3000}
tiles="2 3"
budget=60
if [ "${2:-}" = "--quick" ]; then sizes="100 1000"; tiles=""; budget=10; fi
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
first=1
run() {  # state tile mu [solvers]
  "$bin/bench_solvers" "$1" --tile "$2" --mu "$3" --budget $budget --solvers "${4:-ldlt,cg,relaxation}" |
    sed "s|^file,|file,mu,|; t; s|^\([^,]*\),|\1,$3,|; s|^$tmp/||" |
    if [ $first = 1 ]; then cat; else tail -n +2; fi
  first=0
}
{
  for n in $sizes; do
    jammed "$n" "$tmp/c$n.h5"
    for mu in 0 inf; do run "$tmp/c$n.h5" 1 $mu; done
  done
  for m in $tiles; do
    # SimplicialLDLT (no supernodes) is left out here: 11.5 s at 1000 spheres with rotations already.
    for mu in 0 inf; do run "$tmp/c1000.h5" "$m" $mu cg,relaxation; done
  done
} | tee "$out/solvers.csv.tmp"
mv "$out/solvers.csv.tmp" "$out/solvers.csv"
echo "wrote $out/solvers.csv (load average $(cut -d' ' -f1-3 /proc/loadavg))"
