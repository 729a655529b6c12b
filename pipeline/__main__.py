"""``python -m pipeline``: the command-line entry."""

import sys

from pipeline.cli import main

if __name__ == "__main__":  # not in a worker process that imports this module
    sys.exit(main())
