"""The ``groovewear`` console script's entry point (pyproject's [project.scripts]) and
``python -m groovewear``'s: SIGTERM and SIGINT are caught from this module's first lines, before
the command's modules import.

Until :func:`groovewear.sweeps.cli.main` installs the stop handling of
:mod:`groovewear.sweeps.stops`, a signal can only arrive while Python imports: nothing has been
read or written yet, so the command stops at once, as it would later, with one line
(``groovewear sweep: interrupted (SIGTERM)``) and exit 143 (SIGTERM) or 130 (SIGINT). This
module imports only :mod:`signal` and :mod:`sys` (and ``import groovewear`` is light), so the
window in which the default action still kills the process outright is Python's own start
(about 40 ms on a quiet machine; then nothing is written and no message is printed).
"""

from __future__ import annotations

import signal
import sys


def _stop_while_importing(signum: int, frame: object) -> None:
    """A stop signal before the command's own handling is installed: one line, then exit
    128 + the signal's number (nothing to clean up yet)."""
    args = sys.argv[1:]
    command = next((a for a in args if not a.startswith("-")), None)
    prefix = f"groovewear {command}" if command else "groovewear"
    name = signal.Signals(signum).name
    print(f"{prefix}: interrupted ({name})", file=sys.stderr, flush=True)
    raise SystemExit(128 + signum)


for _signum in (signal.SIGTERM, signal.SIGINT):
    signal.signal(_signum, _stop_while_importing)


def main() -> int:
    """Run one ``groovewear`` command (:func:`groovewear.sweeps.cli.main`); its exit status."""
    from groovewear.sweeps.cli import main as command

    return command()


if __name__ == "__main__":
    sys.exit(main())
