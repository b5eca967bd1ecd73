# Sourced by the scripts: make sure the project's virtual environment exists and is current,
# then put it first on PATH. Creates .venv with `python3 -m venv` and `pip install -e .[test]`
# on first use, and again whenever setup.py is newer than the last install.
FRICTIONGA_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
FRICTIONGA_VENV=${FRICTIONGA_VENV:-$FRICTIONGA_ROOT/.venv}
_stamp=$FRICTIONGA_VENV/.frictionga-installed
if [ ! -x "$FRICTIONGA_VENV/bin/python" ] || [ ! -f "$_stamp" ] || [ "$FRICTIONGA_ROOT/setup.py" -nt "$_stamp" ]; then
  echo "setting up $FRICTIONGA_VENV (first use: about a minute)..." >&2
  _py=$(command -v python3.11 || command -v python3)
  "$_py" -m venv "$FRICTIONGA_VENV" || { echo "could not create a venv with $_py" >&2; return 1 2>/dev/null || exit 1; }
  "$FRICTIONGA_VENV/bin/python" -m pip install -q --disable-pip-version-check -e "$FRICTIONGA_ROOT[test]" 2>&1 \
    | grep -v "^WARNING: Location .* is ignored" >&2
  if ! "$FRICTIONGA_VENV/bin/python" -c "import rclpy, frictionga_ros.cli" 2>/dev/null; then
    echo "installing frictionga_ros into $FRICTIONGA_VENV failed" >&2
    return 1 2>/dev/null || exit 1
  fi
  touch "$_stamp"
fi
export PATH="$FRICTIONGA_VENV/bin:$PATH"
export FRICTIONGA_ROOT
