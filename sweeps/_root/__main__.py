"""``python -m groovewear``: the ``groovewear`` command."""

import sys

from groovewear._command import main  # first: it catches SIGTERM while the rest imports

if __name__ == "__main__":
    sys.exit(main())
