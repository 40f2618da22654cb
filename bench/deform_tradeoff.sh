#!/usr/bin/env bash
# deform speed/accuracy trade: bench/results/deform_tradeoff.{csv,png}.
# Usage: bench/deform_tradeoff.sh BIN_DIR [--quick] [more deform_tradeoff.py options, e.g. --sizes 48]
set -euo pipefail
bin=${1:-build/bin}
shift || true
exec /usr/bin/python3 "$(dirname "$0")/deform_tradeoff.py" --bin "$bin" "$@"
