# Sourced by the scripts: make sure the project's virtual environment exists and is current,
# then put it first on PATH. Creates .venv with `python3 -m venv`, installs the exact versions
# of requirements.lock, then the project itself (`pip install --no-deps -e .`), on first use
# and again whenever setup.py or requirements.lock is newer than the last install.
# FRICTIONGA_LOCK=none installs from setup.py's ranges instead (the newest versions they admit).
FRICTIONGA_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
FRICTIONGA_VENV=${FRICTIONGA_VENV:-$FRICTIONGA_ROOT/.venv}
FRICTIONGA_LOCK=${FRICTIONGA_LOCK:-$FRICTIONGA_ROOT/requirements.lock}
_stamp=$FRICTIONGA_VENV/.frictionga-installed
if [ ! -x "$FRICTIONGA_VENV/bin/python" ] || [ ! -f "$_stamp" ] || [ "$FRICTIONGA_ROOT/setup.py" -nt "$_stamp" ] \
   || { [ "$FRICTIONGA_LOCK" != none ] && [ "$FRICTIONGA_LOCK" -nt "$_stamp" ]; }; then
  echo "setting up $FRICTIONGA_VENV (first use: about a minute)..." >&2
  _py=$(command -v python3.11 || command -v python3)
  _log=$(mktemp)
  _pip=("$FRICTIONGA_VENV/bin/python" -m pip install -q --disable-pip-version-check)
  if [ "$FRICTIONGA_LOCK" = none ]; then
    _deps=("${_pip[@]}" -e "$FRICTIONGA_ROOT[ros,test]")
  else
    _deps=("${_pip[@]}" -r "$FRICTIONGA_LOCK")
  fi
  if ! "$_py" -m venv "$FRICTIONGA_VENV" >"$_log" 2>&1 \
     || ! "${_deps[@]}" >>"$_log" 2>&1 \
     || ! "${_pip[@]}" --no-deps -e "$FRICTIONGA_ROOT" >>"$_log" 2>&1 \
     || ! "$FRICTIONGA_VENV/bin/python" -m pip check >>"$_log" 2>&1 \
     || ! "$FRICTIONGA_VENV/bin/python" -c "import rclpy, numba, frictionga_ros.cli" >>"$_log" 2>&1; then
    grep -v "^WARNING: Location .* is ignored" "$_log" >&2 || true
    echo "setting up $FRICTIONGA_VENV with $_py from ${FRICTIONGA_LOCK} failed (output above)" >&2
    rm -f "$_log"
    return 1 2>/dev/null || exit 1
  fi
  rm -f "$_log"
  touch "$_stamp"
  echo "set up $FRICTIONGA_VENV" >&2
fi
export PATH="$FRICTIONGA_VENV/bin:$PATH"
export FRICTIONGA_ROOT
