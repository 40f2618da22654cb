#!/usr/bin/env bash
# deform speed/accuracy trade (issue 4): bench/results/deform_tradeoff.{csv,png}.
# Usage: bench/deform_tradeoff.sh BIN_DIR [--quick]
set -euo pipefail
bin=${1:-build/bin}
exec /usr/bin/python3 "$(dirname "$0")/deform_tradeoff.py" --bin "$bin" ${2:+--quick}
