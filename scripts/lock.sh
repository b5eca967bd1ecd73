#!/usr/bin/env bash
# Refresh requirements.lock: resolve setup.py's ranges (every extra: ros, test, all) to the newest
# versions in a scratch virtual environment, write their exact versions to requirements.lock,
# print what changed, then reinstall .venv from the new lock and run the test suite under it.
#
#   scripts/lock.sh              refresh, then the suite
#   scripts/lock.sh --docs       refresh, the suite, then scripts/reproduce.sh (docs/results.md
#                                and its figures regenerated under the new versions; long)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
py=$(command -v python3.11 || command -v python3)
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
echo "resolving setup.py's ranges in $scratch ..." >&2
"$py" -m venv "$scratch/venv"
# pip's own resolution (its installation report), nothing installed: the names and versions
# as the package index serves them (an installed environment also lists the names of the
# metadata some ROS wheels carry inside, which no index serves)
"$scratch/venv/bin/python" -m pip install -q --disable-pip-version-check --dry-run --ignore-installed \
  --report "$scratch/report.json" "$root[ros,test,all]" 2> >(grep -v "^WARNING: Location .* is ignored" >&2)
"$scratch/venv/bin/python" - "$scratch/report.json" > "$scratch/requirements.lock" <<'PY'
import json, platform, sys, time
found = sorted((i["metadata"]["name"], i["metadata"]["version"])
               for i in json.load(open(sys.argv[1]))["install"])
print("# Exact versions for scripts/env.sh (the README's two commands and CI): every package that")
print(f"# pip install .[ros,test,all] brings (every extra), ROS 2 wheels included, resolved on {time.strftime('%Y-%m-%d')} with Python {platform.python_version()};")
print("# installed as constraints (pip install -c), so that an install of fewer extras takes only what they need.")
print("# Refresh with scripts/lock.sh (the newest versions setup.py admits; then the suite).")
for name, version in found:
    if name.replace("-", "_").lower() != "frictionga_ros":
        print(f"{name}=={version}")
PY
"$py" - requirements.lock "$scratch/requirements.lock" <<'PY' >&2
import sys
def pins(path):
    try:
        lines = open(path).read().splitlines()
    except OSError:
        return {}
    return dict(l.split("==", 1) for l in lines if "==" in l and not l.startswith("#"))
old, new = pins(sys.argv[1]), pins(sys.argv[2])
changed = [f"  {n}: {old.get(n, '(none)')} -> {new.get(n, '(removed)')}"
           for n in sorted(set(old) | set(new)) if old.get(n) != new.get(n)]
print("requirements.lock: " + (f"{len(changed)} changed (old -> new)" if changed else "unchanged"))
if changed:
    print("\n".join(changed))
PY
cp "$scratch/requirements.lock" requirements.lock
source scripts/env.sh   # requirements.lock is newer than .venv: reinstalled from it
scripts/test.sh
if [ "${1:-}" = --docs ]; then
  out=runs/lock-$(date +%Y%m%d-%H%M%S)
  scripts/reproduce.sh "$out"
fi
