#!/usr/bin/env bash
# Run one case through the node graph, launch-free: recorder, learner, controller and plant as
# separate processes, then the report from the bag alone (`frictionga run`, set up first if
# needed).
#
#   scripts/run_case.sh [--namespace NS] CASE OUTDIR [SEED] [-- extra --ros-args for every node]
#
# CASE is a name from config/ (case1 ... case5, no_compensation) or a parameter file.
# Writes OUTDIR/bag (rosbag2, MCAP), OUTDIR/logs/NODE.log, OUTDIR/summary.json,
# OUTDIR/summary.md and OUTDIR/figures/*.png; `scripts/run_case.sh --help` says more.
set -uo pipefail
source "$(dirname "$0")/env.sh" || exit 1
exec frictionga run "$@"
