#!/usr/bin/env bash
# Scaling of the frictionless compaction (issue 7): bench/results/scaling_compact.{csv,png}.
# Usage: bench/scaling_compact.sh BIN_DIR [--quick]
#   GRANULAR_SCALING_N (comma list, default 100,1000; --quick: 100; add 10000 for the issue's full set),
#   GRANULAR_SCALING_TIMEOUT (seconds per run, default 1500: a run past it is recorded as "timeout").
set -euo pipefail
bin=${1:-build/bin}
exec /usr/bin/python3 "$(dirname "$0")/scaling_compact.py" --bin "$bin" ${2:+--quick}
