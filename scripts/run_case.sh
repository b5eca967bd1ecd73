#!/usr/bin/env bash
# Run one case through the node graph, launch-free: recorder, learner, controller and plant as
# separate processes, then the report from the bag alone.
#
#   scripts/run_case.sh [--namespace NS] CASE OUTDIR [SEED] [-- extra --ros-args for every node]
#
# CASE is a name from config/ (case1 ... case5, no_compensation) or a parameter file.
# --namespace NS runs every node under NS (-r __ns:=NS): topics /NS/joint_states, ..., nodes
# /NS/plant, ...; two graphs in different namespaces share one ROS domain without crosstalk.
# The ROS domain is ROS_DOMAIN_ID when it is set, else a free one of this machine.
# Writes OUTDIR/bag (rosbag2, MCAP), OUTDIR/logs/NODE.log, OUTDIR/summary.json,
# OUTDIR/summary.md and OUTDIR/figures/*.png. Exits non-zero, naming the node, if any node
# fails; leaves no process behind. FRICTIONGA_RUN_TIMEOUT (s; default 120 s plus 20 ms a sample)
# bounds the run.
set -uo pipefail
usage() { sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
namespace=""
while [ $# -gt 0 ]; do
  case $1 in
    --namespace) [ $# -ge 2 ] || usage; namespace=$2; shift 2 ;;
    --namespace=*) namespace=${1#--namespace=}; shift ;;
    -h|--help) usage ;;
    *) break ;;
  esac
done
[ $# -lt 2 ] && usage
if [ -n "$namespace" ] && ! [[ "$namespace" =~ ^/?[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*$ ]]; then
  echo "run_case: --namespace '$namespace' is not a ROS namespace (names of letters, digits and _, each starting with a letter, separated by /)" >&2
  exit 2
fi
[ -n "$namespace" ] && [ "${namespace:0:1}" != / ] && namespace=/$namespace
case_arg=$1 out=$2 seed=${3:-}
shift 2; [ $# -gt 0 ] && [ "$1" != "--" ] && shift
[ "${1:-}" = "--" ] && shift
extra=("$@")

source "$(dirname "$0")/env.sh" || exit 1

if [ -e "$out/bag" ]; then
  echo "run_case: $out/bag exists already; choose a new OUTDIR (nothing is overwritten)" >&2
  exit 2
fi
# the case file, the seed and every -p NAME:=VALUE of the extra arguments checked before any
# node starts; prints the case file and the run's samples
checked=$(python -c "
import sys
from frictionga_ros.core import params as P
try:
    name, seed, extra = sys.argv[1], sys.argv[2], sys.argv[3:]
    path = P.case_path(name)
    if seed and not seed.isdigit():
        raise ValueError(f'SEED {seed!r} is not a whole number')
    over = {'seed': int(seed)} if seed else {}
    for flag, item in zip(extra, extra[1:]):
        if flag in ('-p', '--param') and ':=' in item:
            key = item.split(':=', 1)[0]
            if key not in P.SPECS and key != 'use_sim_time':
                raise P.ParameterError(P.unknown_message(key))
    run = P.load_case(str(path), over)  # the run as a whole, then each node as it reads it
    for node in ('plant', 'controller', 'learner', 'recorder'):
        P.load_case(str(path), over, node=node)
    print(path)
    print(run.samples)
except (P.ParameterError, ValueError) as exc:
    sys.exit(f'run_case: {exc}')
" "$case_arg" "$seed" "${extra[@]}") || exit 2
params=$(sed -n 1p <<<"$checked") samples=$(sed -n 2p <<<"$checked")
mkdir -p "$out/logs" || exit 2

# the ROS domain: the one set in the environment, else one no other run on this machine
# holds (a lock per domain id)
if [ -n "${ROS_DOMAIN_ID:-}" ]; then
  if ! [[ "$ROS_DOMAIN_ID" =~ ^[0-9]+$ ]] || [ "$ROS_DOMAIN_ID" -gt 232 ]; then
    echo "run_case: ROS_DOMAIN_ID '$ROS_DOMAIN_ID' is not a domain id (0 to 232)" >&2; exit 2
  fi
else
  # the lock file is removed at the end while still held; a lock taken on a file that was
  # removed meanwhile (its inode no longer the path's) does not count
  exec {lockfd}>/dev/null
  for d in $(shuf -i 1-200); do
    lockfile=/tmp/frictionga-domain-$d.lock
    exec {lockfd}>"$lockfile"
    if flock -n "$lockfd" && [ "$(stat -L -c %i "/proc/$$/fd/$lockfd")" = "$(stat -c %i "$lockfile" 2>/dev/null)" ]; then
      export ROS_DOMAIN_ID=$d; held_lock=$lockfile; break
    fi
  done
  [ -n "${ROS_DOMAIN_ID:-}" ] || { echo "run_case: no free ROS domain id" >&2; exit 1; }
fi
release_domain() { [ -n "${held_lock:-}" ] && rm -f "$held_lock"; held_lock=""; }
# Fast DDS on the loopback interface only, no shared memory (config/fastdds_loopback.xml:
# nothing bound on other interfaces, nothing left in /dev/shm by a killed node); discovery
# range SUBNET so that rmw_fastrtps keeps the profile's transports (LOCALHOST adds sockets on
# 0.0.0.0, measured). A profile file of the user's own is honoured, with LOCALHOST.
if [ -z "${FASTRTPS_DEFAULT_PROFILES_FILE:-}" ]; then
  export FASTRTPS_DEFAULT_PROFILES_FILE=$FRICTIONGA_ROOT/config/fastdds_loopback.xml
  export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
else
  export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
fi

# every node of this run waits for the recorder too (the plant for its ready announcement,
# learner and controller until it subscribes their topics)
ros_args=(--ros-args --params-file "$params" -p wait_for:=learner,controller,recorder)
[ -n "$namespace" ] && ros_args+=(-r "__ns:=$namespace")
[ -n "$seed" ] && ros_args+=(-p "seed:=$seed")
ros_args+=("${extra[@]}")

# every node gets SIGTERM when this script dies, however it dies (no orphaned nodes)
export FRICTIONGA_DIE_WITH_PARENT=1
declare -A pid_of name_of
start_node() {  # name, extra args...
  local name=$1; shift
  "$name" "${ros_args[@]}" "$@" >"$out/logs/$name.log" 2>&1 &
  pid_of[$name]=$!; name_of[$!]=$name
  echo "$name $!" >>"$out/logs/pids"
}
cleanup() {
  if [ "${#name_of[@]}" -gt 0 ]; then  # (none left at the end of a run: no pause then)
    for p in "${!name_of[@]}"; do kill -TERM "$p" 2>/dev/null; done
    sleep 0.5
    for p in "${!name_of[@]}"; do kill -KILL "$p" 2>/dev/null; done
  fi
  [ -n "${tick:-}" ] && kill "$tick" 2>/dev/null
  wait 2>/dev/null
}
on_signal() {  # a signal to run_case itself: every node stopped (each closes what it wrote)
  echo "run_case: stopped by SIG$1; stopping every node (the bag, if any, in $out/bag)" >&2
  cleanup; release_domain; exit $((128 + $2))
}
trap 'on_signal INT 2' INT
trap 'on_signal TERM 15' TERM
trap 'on_signal HUP 1' HUP  # a lost terminal

echo "run_case: $case_arg${seed:+ seed $seed} in ROS domain $ROS_DOMAIN_ID${namespace:+, namespace $namespace} -> $out" >&2
t0=$(date +%s.%N)
# the path as a YAML string, so that '#' or ':' in it are not read as YAML (a ' doubled)
bag_path=$(cd "$out" && pwd)/bag
start_node recorder -p "path:='${bag_path//\'/\'\'}'"
start_node learner
start_node controller
start_node plant
# Wait for every node: each has its own watchdog, so when one fails the others end by
# themselves within their timeouts (a lost learner even lets the run go on, degraded). The
# loop wakes at least once a second (a one-second sleep holding none of our output) and
# reaps every node that has ended, so that no exit is missed whatever wait -n reports.
# the default limit follows the run's length: 120 s for start-up and the end, and 20 ms a
# sample (the graph runs about 1 ms a sample on this project's 2-core machines)
limit=${FRICTIONGA_RUN_TIMEOUT:-$((120 + samples / 50))}
failed="" failed_rc=0 tick=""
node_ended() {  # pid, status
  local name=${name_of[$1]:-}
  [ -z "$name" ] && return
  unset "name_of[$1]"
  if [ "$2" -ne 0 ] && [ -z "$failed" ]; then failed=$name failed_rc=$2; fi
  # a safety stop (3) or a second publisher in the graph (4) ends the run for every node
  if [ "$2" -eq 3 ] || [ "$2" -eq 4 ]; then
    for p in "${!name_of[@]}"; do kill -TERM "$p" 2>/dev/null; done
  fi
}
while [ "${#name_of[@]}" -gt 0 ]; do
  if [ -z "$tick" ] || ! kill -0 "$tick" 2>/dev/null; then
    sleep 1 </dev/null >/dev/null 2>&1 & tick=$!
  fi
  wait -n -p done_pid; rc=$?
  [ "${done_pid:-}" != "$tick" ] && node_ended "${done_pid:-0}" "$rc"
  for p in "${!name_of[@]}"; do  # ended without wait -n saying so
    if ! kill -0 "$p" 2>/dev/null; then wait "$p"; node_ended "$p" "$?"; fi
  done
  if [ "$(echo "$(date +%s.%N) - $t0 > $limit" | bc)" = 1 ]; then
    failed=${failed:-timeout}
    still=""
    for p in "${!name_of[@]}"; do still+=" ${name_of[$p]}"; kill -USR1 "$p" 2>/dev/null; done
    echo "run_case: the run exceeded $limit s (FRICTIONGA_RUN_TIMEOUT); still running:$still;" \
         "their Python stacks are in their logs; stopping every node" >&2
    sleep 1
    for n in $still; do
      echo "    $n, last lines of its log:" >&2
      grep -v '^  File\|^    \|^Thread\|^Current thread\|^$' "$out/logs/$n.log" | tail -n 3 | sed 's/^/      /' >&2
    done
    break
  fi
done
[ -n "$tick" ] && kill "$tick" 2>/dev/null
cleanup
release_domain
trap - INT TERM HUP
wall=$(echo "$(date +%s.%N) - $t0" | bc)
if [ -n "$failed" ]; then
  if [ "$failed" != timeout ]; then
    why=$(grep -m1 -E "error|ERROR|^Timeout \(" "$out/logs/$failed.log" | sed 's/^\[[A-Z]*\] \[[0-9.]*\] //')
    [ "$failed_rc" -ge 128 ] && why="killed by signal $((failed_rc - 128))${why:+; $why}"
    [[ "$why" == Timeout\ \(* ]] && why="hung: its executor did not run for ${why#Timeout (} (its hang guard; every thread's Python stack is in $out/logs/$failed.log)"
    echo "run_case: FAILED: node '$failed' failed first (exit status $failed_rc): ${why:-see $out/logs/$failed.log}" >&2
  fi
  for n in recorder learner controller plant; do
    [ "$n" = "$failed" ] && continue
    line=$(grep -m1 -E "error|ERROR" "$out/logs/$n.log" 2>/dev/null) && echo "    then $n: $line" >&2
  done
  echo "run_case: logs in $out/logs; the bag, if any, in $out/bag" >&2
  exit 1
fi
echo "run_case: graph finished in ${wall} s; reporting from the bag" >&2
frictionga report "$out/bag" --out "$out" --wall "$wall"
