"""``python -m hallsnap``: the command line."""

from __future__ import annotations

import sys

from hallsnap.cli import main

if __name__ == "__main__":
    sys.exit(main())
