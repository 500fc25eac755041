"""``groovewear validate``: the model against paper A's tests and the papers' trends
(docs/model.md 13), for the chosen damage law (docs/model.md 11)."""

from __future__ import annotations

import argparse

from groovewear.sweeps.cli._options import add_command, add_test_data_options, design_for

HELP = "model vs paper A's measured wear, and the papers' trends"
DESCRIPTION = """\
Print measured vs predicted wear mass and wear rate for paper A's tests with the error and the
leave-one-out error (each test predicted by the law fitted to the others), and whether the
trends the papers report hold.
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(subparsers, "validate", run, HELP, DESCRIPTION)
    add_test_data_options(p)


def run(args: argparse.Namespace) -> int:
    # the test data and the validation bring the whole model: imported when the command runs
    from groovewear.sweeps.testdata import check_enough_tests, default_data, read_tests
    from groovewear.sweeps.validation import part_split_table, test_table, trends

    data = args.data or default_data()
    tests = read_tests(data)
    base = design_for(args)
    check_enough_tests(tests, base.numerics.damage_law, data)
    print(f"damage law: {base.numerics.damage_law} (docs/model.md 11)")
    print(test_table(base, tests))
    print()
    print("where the predicted wear comes from, share of each test's wear (docs/model.md 16.6):")
    print(part_split_table(base, tests))
    print()
    print("trends reported by the papers (docs/model.md 13):")
    for trend in trends(base):
        print(
            f"  [{'holds' if trend.holds else 'FAILS'}] {trend.claim} ({trend.source}): "
            f"{trend.evidence}"
        )
    return 0
