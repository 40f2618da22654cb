#!/usr/bin/env bash
# Cost of the elastic moduli beside the compaction that made the packing: bench/results/moduli.csv.
# For each N of GRANULAR_MODULI_N (default 1000 10000; --quick: 1000): pack (seed 1, phi 0.30) and
# compact --stop-at-jamming at P = 4e-5 on one thread, timed (wall s, peak RSS), then elastic_moduli
# on the jammed packing (bench_moduli), frictionless (3 unknowns per sphere) and with every contact
# sticking (mu = inf, 6 per sphere), each by CHOLMOD and by CG. GRANULAR_MODULI_TILES adds packings
# tiled, as N:M:MU:SOLVER[:P] (P the compaction's pressure, default 4e-5); the default
# "1000:5:inf:cg 1000:5:0:cholmod:1e-3" is the 1000-sphere packing tiled 5^3 = 125 000 spheres,
# sticking by CG, and one jammed at P = 1e-3 tiled, frictionless by CHOLMOD (~6 min, ~11 GB). A
# 10^5-sphere compaction takes hours; tiled at P = 4e-5 the frictionless K is indefinite (long
# waves the small cell did not have), and CHOLMOD's LDL^T fallback takes hours there
# (docs/moduli.md, "Cost"). The tiled rows' compaction columns are those of the packing tiled.
# Usage: bench/moduli.sh BIN_DIR [--quick]
source "$(dirname "$0")/common/setup.sh"
sizes=${GRANULAR_MODULI_N:-1000 10000}
tiles=${GRANULAR_MODULI_TILES-1000:5:inf:cg 1000:5:0:cholmod:1e-3}
if [ "${2:-}" = "--quick" ]; then sizes=1000; tiles=; fi
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
declare -A compact_cols
compacted() {  # N P: pack and compact N spheres at P into $tmp/cN_P.h5, once; sets compact_cols[N_P]
  local key="$1_$2"
  [ -n "${compact_cols[$key]:-}" ] && return
  [ -f "$tmp/loose_$1.h5" ] || "$bin/pack" --dim 3 --n "$1" --phi 0.30 --seed 1 --out "$tmp/loose_$1.h5" --log-level warn
  /usr/bin/time -f "%e %M" -o "$tmp/time_$key" "$bin/compact" "$tmp/loose_$1.h5" --phi 0.70 --stop-at-jamming \
    --pressure "$2" --threads 1 --out "$tmp/c$key.h5" --log-level warn
  read -r wall kib <"$tmp/time_$key"
  compact_cols[$key]="$wall,$(awk -v k="$kib" 'BEGIN { printf "%.1f", k / 1024 }')"
}
row() {  # N P TILE MU SOLVER: one bench_moduli row, the compaction's columns after n,tile,mu
  "$bin/bench_moduli" "$tmp/c$1_$2.h5" --pressure "$2" --tile "$3" --mu "$4" --solver "$5" |
    sed "s/^\([^,]*,[^,]*,[^,]*\),/\1,${compact_cols[$1_$2]},/"
}
header="n,tile,mu,compact_s,compact_peak_rss_mib,$("$bin/bench_moduli" --header | cut -d, -f4-)"
{
  echo "$header"
  for n in $sizes; do
    compacted "$n" 4e-5
    for solver in cholmod cg; do
      for mu in 0 inf; do row "$n" 4e-5 1 "$mu" "$solver"; done
    done
  done
  for t in $tiles; do
    IFS=: read -r n m mu solver p <<<"$t"
    p=${p:-4e-5}
    compacted "$n" "$p"
    row "$n" "$p" "$m" "$mu" "$solver"
  done
} | tee "$out/moduli.csv.tmp"
mv "$out/moduli.csv.tmp" "$out/moduli.csv"
echo "wrote $out/moduli.csv (load average $(cut -d' ' -f1-3 /proc/loadavg))"
