#!/usr/bin/env bash
# Set up if needed, then run the whole test suite (extra arguments go to pytest).
set -euo pipefail
source "$(dirname "$0")/env.sh"
cd "$FRICTIONGA_ROOT"
exec python -m pytest -q test "$@"
