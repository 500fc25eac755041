"""``python -m groovewear``: the ``groovewear`` command."""

import sys

from groovewear.sweeps.cli import main

if __name__ == "__main__":
    sys.exit(main())
