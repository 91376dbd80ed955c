"""`python -m blockc` runs the command line."""

import sys

from .cli.main import main

if __name__ == "__main__":  # (not when a spawned process imports this module as its main)
    sys.exit(main())
