#!/usr/bin/env bash
# Set up if needed (every extra: the MuJoCo plant, sweeps, the live view, the test tools),
# then run the whole test suite; extra arguments go to pytest. --quick skips the tests marked
# slow (test/conftest.py; docs/benchmarks.md says which and what they cost).
set -euo pipefail
export FRICTIONGA_EXTRAS=ros,test,all
source "$(dirname "$0")/env.sh"
cd "$FRICTIONGA_ROOT"
args=()
for a in "$@"; do
  if [ "$a" = --quick ]; then export FRICTIONGA_QUICK=1; else args+=("$a"); fi
done
exec python -m pytest -q test "${args[@]}"
