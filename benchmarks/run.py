"""``python -m benchmarks.run``: the same as ``coop bench`` (see diagrams/analysis/bench.py)."""

import sys

from coopmanip.diagrams.cli.main import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
