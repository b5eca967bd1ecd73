#!/usr/bin/env bash
# Set up if needed (every extra: the MuJoCo plant, sweeps, the live view, the test tools),
# then run the whole test suite; extra arguments go to pytest. --quick skips the tests marked
# slow (test/conftest.py; docs/benchmarks.md says which and what they cost). The tests run in
# parallel processes (pytest-xdist); every test that starts nodes isolates itself in a ROS
# domain of its own, so they do not meet.
set -euo pipefail
export FRICTIONGA_EXTRAS=ros,test,all
source "$(dirname "$0")/env.sh"
cd "$FRICTIONGA_ROOT"
args=()
for a in "$@"; do
  if [ "$a" = --quick ]; then export FRICTIONGA_QUICK=1; else args+=("$a"); fi
done
# two workers (pytest-xdist) on a 2-core machine, one per core up to 4 on a larger one;
# FRICTIONGA_TEST_WORKERS=N sets it (0: one process, as plain pytest)
workers=${FRICTIONGA_TEST_WORKERS:-$(n=$(nproc); echo $(( n > 4 ? 4 : (n < 2 ? 2 : n) )))}
xdist=()
[ "$workers" = 0 ] || xdist=(-n "$workers" --dist loadgroup)  # test/conftest.py: SHARED_RUNS
exec python -m pytest -q test "${xdist[@]}" "${args[@]}"
