"""``groovewear report RESULTS [RESULTS ...] -o report.html``: one self-contained HTML report of
sweeps, studies and sensitivity indices, for a design review (sweeps/report.py)."""

from __future__ import annotations

import argparse

from groovewear.sweeps.cli._options import add_command, add_overwrite_option

HELP = "one self-contained HTML report of sweeps, studies and sensitivity indices"
DESCRIPTION = """\
Write one HTML file that opens offline (plotly, its JavaScript inlined) from sweep files or Zarr
stores, trials files or study storages (a .journal file or a database URL) and
sensitivity-indices files, mixed as given: the run (config, its sha256, versions, points by
status); heat maps, line facets and the argmin table of a sweep; parallel coordinates, history,
slice, contour, importances and the best feasible designs of a study; the indices as bars with
their intervals; the model's validation table (paper A's tests). Needs the report extra
(pip install "groovewear[report]").
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(subparsers, "report", run, HELP, DESCRIPTION)
    p.add_argument(
        "results",
        nargs="+",
        metavar="RESULTS",
        help="sweep file or Zarr store, trials file or study storage, sensitivity-indices file",
    )
    p.add_argument(
        "-o", "--output", default="report.html", metavar="FILE.html", help="report to write"
    )
    add_overwrite_option(p, "replace an existing report")
    p.add_argument(
        "--var", metavar="NAME", help="output of the sweeps' figures (default wear_mass_mg)"
    )
    p.add_argument(
        "--no-validation",
        dest="validation",
        action="store_false",
        help="leave out the model's validation table (paper A's tests)",
    )
    p.add_argument("--title", help="heading of the report")


def run(args: argparse.Namespace) -> int:
    from groovewear.sweeps.report import report

    out = report(
        args.results,
        args.output,
        overwrite=args.overwrite,
        var=args.var,
        validation=args.validation,
        title=args.title,
    )
    print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB)")
    return 0
