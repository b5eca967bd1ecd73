# Sourced by the scripts: make sure the project's virtual environment exists and is current,
# then put it first on PATH. Creates .venv with `python3 -m venv` and `pip install -e .[ros,test]`
# on first use, and again whenever setup.py is newer than the last install.
FRICTIONGA_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
FRICTIONGA_VENV=${FRICTIONGA_VENV:-$FRICTIONGA_ROOT/.venv}
_stamp=$FRICTIONGA_VENV/.frictionga-installed
if [ ! -x "$FRICTIONGA_VENV/bin/python" ] || [ ! -f "$_stamp" ] || [ "$FRICTIONGA_ROOT/setup.py" -nt "$_stamp" ]; then
  echo "setting up $FRICTIONGA_VENV (first use: about a minute)..." >&2
  _py=$(command -v python3.11 || command -v python3)
  _log=$(mktemp)
  if ! "$_py" -m venv "$FRICTIONGA_VENV" >"$_log" 2>&1 \
     || ! "$FRICTIONGA_VENV/bin/python" -m pip install -q --disable-pip-version-check \
          -e "$FRICTIONGA_ROOT[ros,test]" >>"$_log" 2>&1 \
     || ! "$FRICTIONGA_VENV/bin/python" -c "import rclpy, numba, frictionga_ros.cli" >>"$_log" 2>&1; then
    grep -v "^WARNING: Location .* is ignored" "$_log" >&2 || true
    echo "setting up $FRICTIONGA_VENV with $_py failed (output above)" >&2
    rm -f "$_log"
    return 1 2>/dev/null || exit 1
  fi
  rm -f "$_log"
  touch "$_stamp"
  echo "set up $FRICTIONGA_VENV" >&2
fi
export PATH="$FRICTIONGA_VENV/bin:$PATH"
export FRICTIONGA_ROOT
