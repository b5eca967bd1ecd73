# Sourced by the scripts: make sure the project's virtual environment exists, is current and
# has the extras asked for, then put it first on PATH.
#
# FRICTIONGA_EXTRAS (default "ros"): the extras of setup.py to install beside the core, comma
# separated (scripts/test.sh asks for "ros,test,all": every feature and the test tools). They
# are installed with `pip install -e .[EXTRAS]` at the exact versions of requirements.lock
# (a constraints file: only what the extras need is installed), on first use, again when
# setup.py or requirements.lock is newer than the last set-up, and when an extra asked for is
# not installed yet. FRICTIONGA_LOCK=none installs from setup.py's ranges instead.
#
# The set-up holds a lock (flock on $FRICTIONGA_VENV.lock): a script started while another
# sets up waits for it, then uses what it made. The stamp that says the set-up is whole is
# written last; a venv without it (a set-up interrupted half-way) is made again from scratch.
FRICTIONGA_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
FRICTIONGA_VENV=${FRICTIONGA_VENV:-$FRICTIONGA_ROOT/.venv}
FRICTIONGA_LOCK=${FRICTIONGA_LOCK:-$FRICTIONGA_ROOT/requirements.lock}
FRICTIONGA_EXTRAS=${FRICTIONGA_EXTRAS:-ros}
_stamp=$FRICTIONGA_VENV/.frictionga-installed

# 0 when the venv is whole and current and has every extra of $1 (comma separated)
_frictionga_current() {
  [ -x "$FRICTIONGA_VENV/bin/python" ] && [ -f "$_stamp" ] || return 1
  [ "$FRICTIONGA_ROOT/setup.py" -nt "$_stamp" ] && return 1
  { [ "$FRICTIONGA_LOCK" != none ] && [ "$FRICTIONGA_LOCK" -nt "$_stamp" ]; } && return 1
  local e
  for e in ${1//,/ }; do
    grep -qx "$e" "$_stamp" || return 1
  done
  return 0
}

_frictionga_setup() {
  local wanted=$1 have="" log py
  if _frictionga_current "$wanted"; then return 0; fi  # made while this one waited
  if [ -x "$FRICTIONGA_VENV/bin/python" ] && [ -f "$_stamp" ]; then
    have=$(paste -sd, "$_stamp")  # a whole set-up, stale or short of extras: kept, updated
  fi
  local all
  all=$(printf '%s\n' ${have//,/ } ${wanted//,/ } | sort -u | paste -sd, -)
  py=$(command -v python3.11 || command -v python3)
  log=$(mktemp)
  if [ -z "$have" ]; then
    echo "setting up $FRICTIONGA_VENV with [$all] (first use: about a minute)..." >&2
    rm -rf "$FRICTIONGA_VENV"
    "$py" -m venv "$FRICTIONGA_VENV" >"$log" 2>&1 || { cat "$log" >&2; rm -f "$log"; return 1; }
  else
    echo "updating $FRICTIONGA_VENV to [$all] (setup.py, requirements.lock or the extras changed)..." >&2
  fi
  rm -f "$_stamp"  # from here until the stamp is written again the venv is not trusted
  # --no-compile: the bytecode is compiled below instead, without the packages' test suites
  local pip=("$FRICTIONGA_VENV/bin/python" -m pip install -q --disable-pip-version-check --no-compile)
  [ "$FRICTIONGA_LOCK" = none ] || pip+=(-c "$FRICTIONGA_LOCK")
  if ! "${pip[@]}" -e "$FRICTIONGA_ROOT[$all]" >>"$log" 2>&1 \
     || ! "$FRICTIONGA_VENV/bin/python" -m pip check >>"$log" 2>&1 \
     || ! "$FRICTIONGA_VENV/bin/python" -c "import rclpy, numba, frictionga_ros.cli" >>"$log" 2>&1; then
    grep -v "^WARNING: Location .* is ignored" "$log" >&2 || true
    echo "setting up $FRICTIONGA_VENV with $py from ${FRICTIONGA_LOCK} failed (output above)" >&2
    rm -f "$log"
    return 1
  fi
  # bytecode for every module but the packages' own test suites (numba's, numpy's...: 25 MB
  # of the 75 MB pip writes, which no run imports), and for this package's modules: written
  # here because Python writes none where PYTHONDONTWRITEBYTECODE is set, and would then
  # compile every module of every process from source
  local site
  site=$("$FRICTIONGA_VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
  "$FRICTIONGA_VENV/bin/python" -m compileall -q -j 0 -x '/tests?/' "$site" \
    "$FRICTIONGA_ROOT/frictionga_ros" >/dev/null 2>&1 || true
  rm -f "$log"
  # the ROS wheels carry the same shared libraries several times (libfastrtps.so three times,
  # each wheel's .libs its own copies): identical files of 100 kB and more become hard links
  "$FRICTIONGA_VENV/bin/python" - "$FRICTIONGA_VENV" <<'PY'
import hashlib, os, sys
seen = {}
for root, _, files in os.walk(sys.argv[1]):
    for name in files:
        path = os.path.join(root, name)
        st = os.lstat(path)
        if not os.path.isfile(path) or os.path.islink(path) or st.st_size < 100_000:
            continue
        with open(path, "rb") as f:
            key = (st.st_size, hashlib.sha256(f.read()).hexdigest())
        first = seen.setdefault(key, path)
        if first != path and os.stat(first).st_ino != st.st_ino:
            os.link(first, path + ".link")
            os.replace(path + ".link", path)
PY
  printf '%s\n' ${all//,/ } > "$_stamp.tmp" && mv "$_stamp.tmp" "$_stamp"
  echo "set up $FRICTIONGA_VENV with [$all]" >&2
}

if ! _frictionga_current "$FRICTIONGA_EXTRAS"; then
  mkdir -p "$(dirname "$FRICTIONGA_VENV")"
  exec {_frictionga_fd}>"$FRICTIONGA_VENV.lock"
  flock "$_frictionga_fd"
  _frictionga_setup "$FRICTIONGA_EXTRAS"
  _frictionga_rc=$?
  flock -u "$_frictionga_fd"
  exec {_frictionga_fd}>&-
  if [ "$_frictionga_rc" != 0 ]; then
    return 1 2>/dev/null || exit 1
  fi
fi
export PATH="$FRICTIONGA_VENV/bin:$PATH"
export FRICTIONGA_ROOT
