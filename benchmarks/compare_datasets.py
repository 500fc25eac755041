"""The largest relative difference between two results datasets, variable by variable: to check
that a speed change leaves results unchanged (issue 7: within 1e-9 relative).

    python benchmarks/compare_datasets.py BEFORE.nc AFTER.nc [--tolerance 1e-9] [--common]

Write BEFORE.nc with the old code, for example from a worktree of the old commit:

    git worktree add /tmp/before <commit>
    (cd /tmp/before && PYTHONPATH=. python -m sweeps.cli sweep configs/quick.toml -o /tmp/b.nc)
    groovewear sweep configs/quick.toml -o /tmp/a.nc
    python benchmarks/compare_datasets.py /tmp/b.nc /tmp/a.nc

Non-float variables must be equal, and so must the places of NaN and inf. Exits 1 if a
difference exceeds the tolerance. The two must hold the same variables, unless ``--common``:
then only the variables both hold are compared and the others are listed (a change that adds
outputs).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import xarray as xr


def worst_differences(a: xr.Dataset, b: xr.Dataset, common: bool = False) -> dict[str, float]:
    """Largest |a - b| / max(|a|, |b|) of each float variable (0 where both are 0); raises
    AssertionError when the variables (unless ``common``: then only those both hold are
    compared), the non-float values or the non-finite places differ."""
    if not common:
        assert set(a.data_vars) == set(b.data_vars), "the datasets have different variables"
    out = {}
    for name in a.data_vars:
        if name not in b.data_vars:
            continue
        x, y = a[name].values, b[name].values
        assert x.shape == y.shape, f"{name}: shapes {x.shape} and {y.shape}"
        if x.dtype.kind != "f":
            assert np.array_equal(x, y), f"{name}: values differ"
            continue
        assert np.array_equal(np.isfinite(x), np.isfinite(y)), f"{name}: non-finite places differ"
        finite = np.isfinite(x)
        assert np.array_equal(x[~finite], y[~finite], equal_nan=True), f"{name}: inf differ"
        scale = np.maximum(np.abs(x[finite]), np.abs(y[finite]))
        diff = np.abs(x[finite] - y[finite])
        rel = np.divide(diff, scale, out=np.zeros_like(diff), where=scale > 0)
        out[name] = float(rel.max(initial=0.0))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--tolerance", type=float, default=1e-9)
    parser.add_argument(
        "--common",
        action="store_true",
        help="compare only the variables both datasets hold, and list the others",
    )
    args = parser.parse_args()
    with xr.open_dataset(args.before) as a, xr.open_dataset(args.after) as b:
        if args.common:
            for label, x, y in (("before", a, b), ("after", b, a)):
                extra = sorted(set(x.data_vars) - set(y.data_vars))
                print(f"only {label} ({len(extra)}): {', '.join(extra) or '-'}")
        worst = worst_differences(a, b, common=args.common)
    name = max(worst, key=worst.get) if worst else None
    value = worst[name] if name else 0.0
    print(f"{len(worst)} float variables; worst relative difference {value:.3g} ({name})")
    sys.exit(0 if value <= args.tolerance else 1)


if __name__ == "__main__":
    main()
