"""``python -m pipeline``: the command-line entry."""

import sys

from pipeline.cli import main

sys.exit(main())
