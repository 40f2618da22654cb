#!/usr/bin/env bash
# Cost of the elastic moduli beside the compaction that made the packing: bench/results/moduli.csv.
# For each N of GRANULAR_MODULI_N (default 1000 10000; --quick: 1000): pack (seed 1, phi 0.30) and
# compact --stop-at-jamming at P = 4e-5 on one thread, timed (wall s, peak RSS), then elastic_moduli
# on the jammed packing (bench_moduli), frictionless (3 unknowns per sphere) and with every contact
# sticking (mu = inf, 6 per sphere), each by CHOLMOD and by CG. GRANULAR_MODULI_TILES adds packings
# tiled, as N:M:MU:SOLVER (default 1000:5:inf:cg, the 1000-sphere packing tiled 5^3 = 125 000
# spheres, sticking, CG: a 10^5-sphere compaction takes hours, and CHOLMOD there ~35 min and ~8 GB
# (docs/moduli.md, "Cost")); their compaction columns are those of the packing tiled.
# Usage: bench/moduli.sh BIN_DIR [--quick]
source "$(dirname "$0")/common/setup.sh"
sizes=${GRANULAR_MODULI_N:-1000 10000}
tiles=${GRANULAR_MODULI_TILES-1000:5:inf:cg}
if [ "${2:-}" = "--quick" ]; then sizes=1000; tiles=; fi
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
declare -A compact_cols
compacted() {  # N: pack and compact N spheres into $tmp/cN.h5, once; sets compact_cols[N]
  [ -n "${compact_cols[$1]:-}" ] && return
  "$bin/pack" --dim 3 --n "$1" --phi 0.30 --seed 1 --out "$tmp/loose_$1.h5" --log-level warn
  /usr/bin/time -f "%e %M" -o "$tmp/time_$1" "$bin/compact" "$tmp/loose_$1.h5" --phi 0.70 --stop-at-jamming \
    --pressure 4e-5 --threads 1 --out "$tmp/c$1.h5" --log-level warn
  read -r wall kib <"$tmp/time_$1"
  compact_cols[$1]="$wall,$(awk -v k="$kib" 'BEGIN { printf "%.1f", k / 1024 }')"
}
row() {  # N TILE MU SOLVER: one bench_moduli row, the compaction's columns after n,tile,mu
  "$bin/bench_moduli" "$tmp/c$1.h5" --tile "$2" --mu "$3" --solver "$4" |
    sed "s/^\([^,]*,[^,]*,[^,]*\),/\1,${compact_cols[$1]},/"
}
header="n,tile,mu,compact_s,compact_peak_rss_mib,$("$bin/bench_moduli" --header | cut -d, -f4-)"
{
  echo "$header"
  for n in $sizes; do
    compacted "$n"
    for solver in cholmod cg; do
      for mu in 0 inf; do row "$n" 1 "$mu" "$solver"; done
    done
  done
  for t in $tiles; do
    IFS=: read -r n m mu solver <<<"$t"
    compacted "$n"
    row "$n" "$m" "$mu" "$solver"
  done
} | tee "$out/moduli.csv.tmp"
mv "$out/moduli.csv.tmp" "$out/moduli.csv"
echo "wrote $out/moduli.csv (load average $(cut -d' ' -f1-3 /proc/loadavg))"
