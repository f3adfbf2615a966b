"""``python -m slung_sitl.experiments``: the same command as ``slung-sitl experiments``."""
from __future__ import annotations

import argparse
import sys

from slung_sitl.experiments.cli import configure, run

if __name__ == "__main__":  # pragma: no cover
    ap = argparse.ArgumentParser(prog="python -m slung_sitl.experiments")
    configure(ap)
    sys.exit(run(ap.parse_args()))
