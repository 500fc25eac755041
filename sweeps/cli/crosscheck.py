"""``groovewear crosscheck [CONFIG]``: the analytic model and paper B's DEM side by side
(docs/dem.md, Cross-check): exit : entry and loaded : other from the analytic removal per pass
(docs/model.md 11.1) and the DEM's per-pass bond damage, at paper A's test 4 and paper B's
1000 / 1500 / 2000 N at 6000 rpm, and with the groove off the load line (centre -10 and
+10 deg). One DEM pass a case: about 1-2 minutes of one core each at paper B's region, seconds
with ``--set model.dem.preset=reduced``.
"""

from __future__ import annotations

import argparse
import json
import math

from groovewear.model.dem.crosscheck import CASES, OFF_LOAD_LINE, crosscheck_rows, format_table
from groovewear.sweeps.cli._options import add_command, add_set_option
from groovewear.sweeps.config import load_config

_ALL = CASES + OFF_LOAD_LINE


HELP = "the analytic model and the DEM side by side (exit:entry, loaded:other)"
DESCRIPTION = """\
Run the analytic model and one DEM pass at paper A's test 4, paper B's 1000 / 1500 / 2000 N at
6000 rpm and the groove off the load line, and print the exit:entry and loaded:other ratios of
both fidelities with the DEM's particles, steps and CPU time, the end edges' friction work and
impulse, and the passes to the first bond break (docs/dem.md).
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(subparsers, "crosscheck", run, HELP, DESCRIPTION)
    p.add_argument(
        "config", nargs="?", help="TOML config of the design (default: the papers' defaults)"
    )
    add_set_option(p, example="model.dem.preset=reduced")
    p.add_argument(
        "--case",
        action="append",
        choices=[c.key for c in _ALL],
        help="run only this case (repeatable; default: all)",
    )
    p.add_argument("--json", action="store_true", help="print the rows as JSON")


def run(args: argparse.Namespace) -> int:
    config = load_config(args.config, list(args.overrides))
    params = config.params
    cases = tuple(c for c in _ALL if not args.case or c.key in args.case)
    rows = crosscheck_rows(params, params.dem, cases)
    if args.json:
        clean = [
            {k: (v if isinstance(v, str) or math.isfinite(v) else str(v)) for k, v in r.items()}
            for r in rows
        ]
        print(json.dumps(clean, indent=2))
    else:
        print(format_table(rows))
    return 0
