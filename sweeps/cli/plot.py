"""``groovewear plot DATASET --x DIM --y VAR [--hue DIM] [--sel ...] --out FILE.png``.

A line plot of ``--y`` over ``--x`` (one line per ``--hue`` value), or with ``--z VAR`` a heat
map of VAR over the dimensions ``--x`` and ``--y``. Several files are combined along their
coordinates first (:func:`sweeps.query.open_many`).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from groovewear.sweeps.cli._options import add_command, add_overwrite_option, add_results_options
from groovewear.sweeps.errors import PlotError
from groovewear.sweeps.outputs_guard import check_outputs, inputs_of
from groovewear.sweeps.plot import plot_heatmap, plot_line
from groovewear.sweeps.query import combine_notes, open_many, parse_selections, reading


def run(args: argparse.Namespace) -> int:
    check_outputs("plot", inputs_of("dataset", args.dataset), [("--out", args.out)], args.overwrite)
    sel = parse_selections(args.sel)
    if args.z is not None and args.hue is not None:
        raise PlotError("--hue and --z cannot be combined: a heat map has no lines")
    with reading(args.dataset), open_many(args.dataset) as ds:
        combined = combine_notes(ds)
        if args.z is None:
            summary = plot_line(ds, args.x, args.y, args.out, hue=args.hue, sel=sel)
            what = f"{summary.kind} plot of {args.y} over {args.x}"
            if args.hue and summary.kind == "scatter":
                what += f", coloured by {args.hue}"
            elif args.hue:
                what += f", {summary.lines} lines by {args.hue}"
        else:
            summary = plot_heatmap(ds, args.x, args.y, args.z, args.out, sel=sel)
            what = f"heat map of {args.z} over {args.x} and {args.y}"
    for note in [*combined, *summary.notes]:
        print(note, file=sys.stderr)
    print(f"wrote {summary.path} ({what}, {summary.points} points)")
    return 0


HELP = "line plot or heat map of a results file"
DESCRIPTION = """\
Line plot of --y VAR over --x DIM (one line per --hue DIM value), or with --z VAR a heat map
over the dimensions --x and --y. Every other dimension must be fixed with --sel or have one
value. Points whose status is not ok are not drawn.
"""


def add_parser(subparsers: Any) -> None:
    parser = add_command(subparsers, "plot", run, HELP, DESCRIPTION)
    add_results_options(parser)
    parser.add_argument("--x", required=True, metavar="DIM", help="horizontal axis")
    parser.add_argument(
        "--y", required=True, metavar="VAR|DIM", help="variable (a dimension with --z)"
    )
    parser.add_argument("--z", metavar="VAR", help="heat map of VAR over --x and --y")
    parser.add_argument("--hue", metavar="DIM", help="one line per value of DIM")
    parser.add_argument("--out", required=True, metavar="FILE.png", help="image to write")
    add_overwrite_option(parser, "replace an existing --out image")
