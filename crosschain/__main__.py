"""``python -m crosschain ...``: the command-line interface of crosschain.cli."""

import sys

from crosschain.cli import main

if __name__ == "__main__":
    sys.exit(main())
