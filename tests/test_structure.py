"""The code's shape (docs/architecture.md): module sizes, no import cycles, the layers' direction,
and no reference to files a user of the project does not have."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGES = {
    "model": "groovewear.model",
    "sweeps": "groovewear.sweeps",
    "optimise": "groovewear.optimise",
}
MAX_LINES = 700


def _modules() -> dict[str, Path]:
    """Import name -> file of every module of the three packages."""
    out = {}
    for folder, package in PACKAGES.items():
        for path in sorted((REPO / folder).rglob("*.py")):
            parts = path.relative_to(REPO / folder).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            if folder == "sweeps" and parts[:1] == ("_root",):  # the root package, groovewear
                out[".".join(("groovewear", *parts[1:]))] = path
                continue
            out[".".join((package, *parts))] = path
    return out


MODULES = _modules()


def _top_level_imports(name: str, path: Path, inside_functions: bool = False) -> set[str]:
    """The project modules ``name`` imports when it is imported (statements at module level,
    inside ``if``/``try`` too; imports inside functions run later and cannot cycle at import).
    ``inside_functions``: also every import a function, method or class body of ``name`` runs
    (all but the ``if TYPE_CHECKING`` blocks, which never run): the modules ``name`` depends on
    at all."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()

    def visit(body: list[ast.stmt]) -> None:
        for node in body:
            if isinstance(node, ast.If) and (
                isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING"
            ):
                visit(node.orelse)
            elif inside_functions and not isinstance(node, ast.Import | ast.ImportFrom):
                for child in ast.iter_child_nodes(node):  # every nested block of statements
                    if isinstance(child, ast.stmt):
                        visit([child])
                    elif isinstance(child, ast.excepthandler | ast.match_case):
                        visit(child.body)
            elif isinstance(node, ast.Import):
                found.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                    module = f"{base}.{node.module}" if node.module else base
                else:
                    module = node.module or ""
                found.add(module)
                found.update(f"{module}.{alias.name}" for alias in node.names)
            elif isinstance(node, ast.If):
                visit(node.body)
                visit(node.orelse)
            elif isinstance(node, ast.Try):
                visit(node.body)
                for handler in node.handlers:
                    visit(handler.body)

    visit(tree.body)
    # importing a.b.c imports the packages a and a.b first, except those that hold ``name``
    # (they are being imported already when ``name`` runs)
    closed = set()
    for module in found:
        parts = module.split(".")
        closed.update(".".join(parts[:i]) for i in range(1, len(parts) + 1))
    return {m for m in closed if m in MODULES and m != name and not name.startswith(m + ".")}


def test_every_module_is_at_most_700_lines() -> None:
    sizes = {name: len(path.read_text().splitlines()) for name, path in MODULES.items()}
    assert len(sizes) > 40  # the walk found the packages
    assert {n: s for n, s in sizes.items() if s > MAX_LINES} == {}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The cycles a depth-first walk of ``graph`` meets (empty: the graph has none)."""
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def walk(node: str, stack: list[str]) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycles.append(stack[stack.index(nxt) :] + [nxt])
            elif nxt not in state:
                walk(nxt, stack)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            walk(node, [])
    return cycles


def test_there_is_no_import_cycle_among_the_projects_modules() -> None:
    graph = {name: _top_level_imports(name, path) for name, path in MODULES.items()}
    assert "groovewear.model.parameters" in graph["groovewear.sweeps.config"]  # sees packages
    assert _cycles(graph) == []


def test_the_models_modules_depend_on_each_other_without_a_cycle() -> None:
    """Counting the imports inside functions too: no model module needs, even late, a module
    that needs it (the damage laws' registry, model.laws, broke wear -> uncertainty ->
    calibration -> wear)."""
    model = {n: p for n, p in MODULES.items() if n.startswith("groovewear.model")}
    graph = {
        name: {m for m in _top_level_imports(name, path, True) if m in model}
        for name, path in model.items()
    }
    # it sees an import inside a function (uncertainty's, in ForceField._bands) and skips
    # those under TYPE_CHECKING (parameters' of the DEM's parameters)
    assert "groovewear.model.uncertainty" in graph["groovewear.model.wear"]
    assert "groovewear.model.uncertainty" not in _top_level_imports(
        "groovewear.model.wear", MODULES["groovewear.model.wear"]
    )
    assert "groovewear.model.dem.parameters" not in graph["groovewear.model.parameters"]
    assert _cycles(graph) == []


@pytest.mark.parametrize("package", ["groovewear.sweeps", "groovewear.optimise"])
def test_the_sweeps_and_optimise_modules_depend_on_each_other_without_a_cycle(
    package: str,
) -> None:
    """As for the model, imports inside functions counted: the netCDF and Zarr writers are one
    module (sweeps.writers) over the dataset's metadata and the stores (the Zarr writer in
    stores once imported dataset inside a function, and dataset imported stores), query
    imports combine and not back, the dataset module needs the grid only for type hints."""
    modules = {n: p for n, p in MODULES.items() if n.startswith(package + ".")}
    graph = {
        name: {m for m in _top_level_imports(name, path, True) if m in modules}
        for name, path in modules.items()
    }
    if package == "groovewear.sweeps":  # the walk sees the late imports
        assert "groovewear.sweeps.sensitivity" in graph["groovewear.sweeps.grid"]
        assert {"groovewear.sweeps.dataset", "groovewear.sweeps.stores"} <= graph[
            "groovewear.sweeps.writers"
        ]
    assert _cycles(graph) == []


@pytest.mark.parametrize(
    ("lower", "upper"),
    [("groovewear.model", "groovewear.sweeps"), ("groovewear.model", "groovewear.optimise")],
)
def test_the_model_knows_nothing_of_sweeps_or_optimise(lower: str, upper: str) -> None:
    offenders = {
        name: sorted(m for m in _top_level_imports(name, path) if m.startswith(upper))
        for name, path in MODULES.items()
        if name.startswith(lower)
    }
    assert {n: m for n, m in offenders.items() if m} == {}


def test_no_file_cites_documents_a_user_does_not_have() -> None:
    shipped = [*MODULES.values(), *REPO.glob("docs/*.md"), REPO / "README.md"]
    shipped += [*REPO.glob("configs/*.toml"), *REPO.glob("tests/*.py"), *REPO.glob("benchmarks/*")]
    names = ("MODEL" + ".md", "CONTRACT" + ".md", "ARCHITECTURE" + ".md", "../" + "shared")
    hits = [
        f"{p.relative_to(REPO)}: {n}"
        for p in shipped
        if p.is_file()
        for n in names
        if n in p.read_text(encoding="utf-8", errors="replace")
    ]
    assert hits == []


def test_the_library_holds_no_test_assertions() -> None:
    """A helper that raises AssertionError for the tests (assert_datasets_equal) lives in
    tests/helpers.py, not in the installed package."""
    defined = {
        f"{name}.{node.name}"
        for name, path in MODULES.items()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
        if isinstance(node, ast.FunctionDef) and node.name.startswith("assert_")
    }
    assert defined == set()


#: the modules whose ``__all__`` gathers names from elsewhere on purpose: the notebook API, and
#: the registry of the facts both sides share (model.outputs' output specs and status codes)
FACADES = {"groovewear.sweeps.api", "groovewear.sweeps.registry"}


def test_sweeps_and_optimise_keep_no_re_export_for_old_callers() -> None:
    """A name is imported from the module that defines it: no module of sweeps/ or optimise/
    (but a package's __init__ and the facades) lists an imported name in ``__all__``, and none
    keeps an import "for the API before" (sweeps.dataset once re-exported the layout and the
    part files, sweeps.engine the evaluators)."""
    listed = {}
    for name, path in MODULES.items():
        if not name.startswith(("groovewear.sweeps.", "groovewear.optimise.")):
            continue
        if path.name == "__init__.py" or name in FACADES:
            continue
        text = path.read_text(encoding="utf-8")
        assert "API before" not in text, name
        tree = ast.parse(text)
        imported = {
            alias.asname or alias.name
            for node in tree.body
            if isinstance(node, ast.ImportFrom)
            for alias in node.names
        }
        exported = [
            elt.value
            for node in tree.body
            if isinstance(node, ast.Assign)
            and any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets)
            for elt in node.value.elts
        ]
        if set(exported) & imported:
            listed[name] = sorted(set(exported) & imported)
    assert listed == {}


def _caught_where_raised(node: ast.AST, parents: dict[ast.AST, ast.AST]) -> bool:
    """Whether the raise ``node`` stands in the body of a ``try`` of its own function whose
    handlers catch it (``except Exception`` or ``except RuntimeError``): control flow, never
    seen by a user (engine.run_batch's retry of a batch point by point)."""
    child, parent = node, parents.get(node)
    while parent is not None and not isinstance(parent, ast.FunctionDef | ast.AsyncFunctionDef):
        if isinstance(parent, ast.Try) and child in parent.body:
            names = {
                getattr(h.type, "id", None) for h in parent.handlers if isinstance(h.type, ast.Name)
            }
            if names & {"Exception", "RuntimeError", "BaseException"}:
                return True
        child, parent = parent, parents.get(parent)
    return False


def test_sweeps_and_optimise_raise_their_run_error_not_a_bare_runtime_error() -> None:
    """A failure at run time a user sees is sweeps.errors.RunError (one line, exit 1), never a
    bare RuntimeError (a traceback from ``groovewear``): the assembly's missing, unreadable or
    mismatched part, calibrate's non-finite fit; optimise's EvaluationError is a RunError."""
    found = []
    for name, path in MODULES.items():
        if not name.startswith(("groovewear.sweeps", "groovewear.optimise")):
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Raise) and node.exc is not None:
                exc = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
                if getattr(exc, "id", None) == "RuntimeError" and not _caught_where_raised(
                    node, parents
                ):
                    found.append(f"{name}:{node.lineno}")
            elif isinstance(node, ast.ClassDef) and name != "groovewear.sweeps.errors":
                if any(getattr(base, "id", None) == "RuntimeError" for base in node.bases):
                    found.append(f"{name}:{node.lineno} class {node.name}")
    assert found == []


def test_every_function_of_sweeps_and_optimise_has_a_user() -> None:
    """No dead function: every module-level function and class of sweeps/ and optimise/ is
    named somewhere besides its own definition and ``__all__`` (code, a test, a benchmark, the
    docs, pyproject's entry points). (Four were not: the parts' combined output check, the
    study's password hider, the evaluators' registration hook and the run's stderr printer;
    not named here, where naming them would count as a use.)"""
    import collections
    import re

    shipped = [*REPO.glob("*/**/*.py"), *REPO.glob("docs/*.md"), REPO / "README.md"]
    shipped += [REPO / "pyproject.toml", *REPO.glob("configs/*.toml")]
    words: collections.Counter[str] = collections.Counter()
    for path in shipped:
        if path.is_file() and ".git" not in path.parts:
            text = path.read_text(encoding="utf-8", errors="replace")
            words.update(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", re.sub(r'"\w+",', "", text)))
    unused = []
    for name, path in MODULES.items():
        if not name.startswith(("groovewear.sweeps", "groovewear.optimise")):
            continue
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, ast.FunctionDef | ast.ClassDef) and not node.name.startswith("__"):
                if words[node.name] < 2:  # its definition only
                    unused.append(f"{name}.{node.name}")
    assert len(words) > 1000  # the walk read the tree
    assert unused == []
