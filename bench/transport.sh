#!/usr/bin/env bash
# CPU time of the transport kernels: the conduction solve (LDLT up to 2e4 particles, CG at every
# size) on random contact networks of 1e3, 1e4 and 1e5 particles, and the g(r) pair histogram of
# 1e6 random points to rmax 3 and 5 mean diameters (bench/transport/main.cpp). One thread.
# Output: bench/results/transport.csv, and the table on stdout.
# Usage: bench/transport.sh BIN_DIR [--quick]   (--quick: 1e3 and 1e4 particles, g(r) of 1e5 points)
set -euo pipefail
bin=$1
out=$(cd "$(dirname "$0")" && pwd)/results
mkdir -p "$out"
args=()
[ "${2:-}" = "--quick" ] && args=(--conduction-n 1000,10000 --rdf-n 100000)
OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 "$bin/bench_transport" "${args[@]}" >"$out/transport.csv.tmp"
mv "$out/transport.csv.tmp" "$out/transport.csv"
# the CSV as aligned columns
awk -F, 'NR == FNR { for (i = 1; i <= NF; i++) if (length($i) > w[i]) w[i] = length($i); next }
         { for (i = 1; i < NF; i++) printf("%-" w[i] "s  ", $i); print $NF }' \
  "$out/transport.csv" "$out/transport.csv"
echo "wrote $out/transport.csv (load average $(cut -d' ' -f1-3 /proc/loadavg))"
