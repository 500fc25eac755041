"""Structure of model/dem (docs/dem.md, Integration): the kernels take bundles (NamedTuples of
arrays and scalars), so no function there has a long positional argument list, and no module
is longer than 700 lines."""

from __future__ import annotations

import ast
from pathlib import Path

import groovewear.model.dem as dem_package

DEM_DIR = Path(dem_package.__file__).parent
MAX_ARGS = 12
MAX_LINES = 700


def _arg_count(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    a = node.args
    return (
        len(a.posonlyargs)
        + len(a.args)
        + len(a.kwonlyargs)
        + (a.vararg is not None)
        + (a.kwarg is not None)
    )


def _functions(path: Path) -> list[tuple[str, int]]:
    tree = ast.parse(path.read_text(), filename=str(path))
    return [
        (node.name, _arg_count(node))
        for node in ast.walk(tree)
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
    ]


def test_the_counter_counts_every_kind_of_parameter():
    src = "def f(a, b, /, c, *d, e, f=1, **g):\n    pass\n"
    tree = ast.parse(src)
    assert _arg_count(tree.body[0]) == 7


def test_no_function_in_model_dem_has_more_than_twelve_parameters():
    files = sorted(DEM_DIR.glob("*.py"))
    assert len(files) >= 8  # the package is really there
    too_long = [
        f"{path.name}:{name} ({count})"
        for path in files
        for name, count in _functions(path)
        if count > MAX_ARGS
    ]
    assert too_long == []


def test_no_module_in_model_dem_is_longer_than_700_lines():
    too_long = {
        path.name: n
        for path in sorted(DEM_DIR.glob("*.py"))
        if (n := len(path.read_text().splitlines())) > MAX_LINES
    }
    assert too_long == {}
