"""``python -m tsompc``: the command line of :mod:`tsompc.cli`."""

import sys

from .cli import entry

if __name__ == "__main__":
    sys.exit(entry())
