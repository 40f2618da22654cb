#!/usr/bin/env bash
# make bench: every benchmark, tables into bench/results/. Not part of make test.
# Usage: scripts/bench.sh BUILD_DIR [--quick]
set -euo pipefail
build=${1:-build}
quick=${2:-}
root=$(cd "$(dirname "$0")/.." && pwd)
out=$root/bench/results
mkdir -p "$out"
bin=$root/$build/bin
export GRANULAR_BIN=$bin

echo "== contact search: paper microcells, cell list, brute force (bench/results/search.csv)"
"$bin/bench_search" --benchmark_min_time=0.2 --benchmark_out="$out/search.csv" --benchmark_out_format=csv
echo "== riffle shuffle vs std::shuffle (bench/results/shuffle.csv)"
"$bin/bench_shuffle" --benchmark_out="$out/shuffle.csv" --benchmark_out_format=csv
echo "== pack: 1e6 spheres at phi = 0.30 (bench/results/pack.csv)"
tmp=$(mktemp -d)
start=$(date +%s%N)
"$bin/pack" --dim 3 --n 1000000 --phi 0.30 --seed 1 --out "$tmp/big.h5" --log-level warn
end=$(date +%s%N)
ms=$(( (end - start) / 1000000 ))
printf 'n,phi,seconds\n1000000,0.30,%d.%03d\n' $((ms / 1000)) $((ms % 1000)) | tee "$out/pack.csv"
rm -rf "$tmp"
# Benchmarks of the other parts register themselves here (one script each, same conventions):
#   bench/conditioning.sh      conditioning of K near jamming, solver iterations against Z' - 2D
#   bench/deform_tradeoff.sh   deform increments: speed vs accuracy
#   bench/deform_presets.sh    deform --accuracy presets on the front, frictionless relaxation against Newton
#   bench/adaptive_increments.sh  adaptive increments against fixed ones and YADE; the local error study
#   bench/scaling_compact.sh   compaction time / memory vs N and solver, fitted exponents
#   bench/scaling_triaxial.sh  triaxial time per increment vs N, fitted exponents, 2 threads
#   bench/yade_compare.sh      compaction against YADE, speed ratio (installs yade if missing)
#   bench/yade_triaxial.sh     the triaxial test against YADE on one packing
#   bench/yade_triaxial_ensemble.sh  the triaxial test against YADE over an ensemble of packings
#   bench/large_triaxial.sh    the standard preset at 10^4 spheres: 20 % on two threads, against the scatter and the reference
#   bench/moduli.sh            elastic moduli's cost, CHOLMOD and CG, 10^3, 10^4 and 125 000 spheres
#   bench/solvers.sh           relaxation / CG / LDLT / CHOLMOD on compacted packings, N = 100 ... 27 000
#   bench/threads.sh           2-thread speed-up of FIRE steps and K assembly
#   bench/transport.sh         CPU time of the conduction solve and the g(r) histogram, N = 1e3 ... 1e6
# The sizes of docs/performance.md's tables are set by GRANULAR_SCALING_N, GRANULAR_TRIAXIAL_N,
# GRANULAR_YADE_N and GRANULAR_YADE_SEEDS (docs/performance.md, "Regenerating").
for b in "$root"/bench/*.sh; do
  [ "$(basename "$b")" = "bench.sh" ] && continue
  echo "== $(basename "$b")"
  "$b" "$bin" $quick
done
echo "== fuzz test of the state reader, 3000 mutations"
GRANULAR_FUZZ_ITERATIONS=3000 "$bin/test_core" --gtest_filter='FuzzReader.*'
