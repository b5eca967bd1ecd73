"""player: republishes a recorded bag (placeholder until the player lands)."""
import sys


def main(argv=None) -> None:
    print("[player] error: not implemented yet", file=sys.stderr)
    raise SystemExit(2)
