"""``python -m x3dtrace …``: the same command line as the ``x3dtrace`` console script."""

import sys

from x3dtrace.cli import main

if __name__ == "__main__":
    sys.exit(main())
