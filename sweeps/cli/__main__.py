"""``python -m groovewear.sweeps.cli``: the ``groovewear`` command."""

import sys

from groovewear.sweeps.cli import main

sys.exit(main())
