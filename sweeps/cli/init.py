"""``groovewear init [DIR]``: write the example configs shipped with groovewear to DIR/configs/.

The configs are the data package ``groovewear.configs`` (pyproject.toml maps it to the
repository's configs/ folder), so a wheel install has them too. Their paths (``[output] path =
"results/..."``, the default ``results/<config stem>.nc``) are relative to the folder the
command runs in, so init also makes DIR/results/ and prints the command to run from DIR.
"""

from __future__ import annotations

import argparse
import shlex
from importlib.resources import files
from pathlib import Path

from groovewear.sweeps.cli._options import add_command, add_overwrite_option
from groovewear.sweeps.errors import ConfigError
from groovewear.sweeps.outputs_guard import check_outputs

__all__ = ["add_parser", "example_configs", "run", "write_examples"]

#: the config the printed next command runs: the README's main job
QUICK = "quick.toml"


HELP = "write the example configs to DIR/configs/"
DESCRIPTION = """\
Write the example configs shipped with groovewear (quick.toml, paper-a-tests.toml,
overnight.toml, optimise-groove.toml, ...) to DIR/configs/ and make DIR/results/, where the
configs write. An existing file is left alone unless --overwrite (or --force).
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(subparsers, "init", run, HELP, DESCRIPTION)
    p.add_argument(
        "dir", nargs="?", default=".", metavar="DIR", help="folder to write to (default: here)"
    )
    add_overwrite_option(p, "replace configs that already exist")


def example_configs() -> dict[str, str]:
    """The shipped example configs: file name -> TOML text, sorted by name."""
    folder = files("groovewear.configs")
    found = {e.name: e.read_text(encoding="utf-8") for e in folder.iterdir() if e.is_file()}
    return {name: found[name] for name in sorted(found) if name.endswith(".toml")}


def write_examples(directory: Path, *, force: bool = False, overwrite: bool = False) -> list[Path]:
    """Write :func:`example_configs` to ``directory/configs/`` and make ``directory/results/``;
    returns the files written. Nothing is written if one of them exists and not ``overwrite``
    (``force`` is the same; :class:`ConfigError` naming the file, sweeps.outputs_guard) or if a
    path on the way is a file."""
    configs = example_configs()
    if not configs:
        raise ConfigError("groovewear.configs: no example configs in the installed package")
    target = directory / "configs"
    for folder in (directory, target, directory / "results"):
        if folder.exists() and not folder.is_dir():
            raise ConfigError(f"{folder}: exists and is not a folder")
    paths = [target / name for name in configs]
    check_outputs("init", [], [("", path) for path in paths], overwrite or force)
    target.mkdir(parents=True, exist_ok=True)
    (directory / "results").mkdir(exist_ok=True)
    for path, text in zip(paths, configs.values(), strict=True):
        path.write_text(text, encoding="utf-8")
    return paths


def run(args: argparse.Namespace) -> int:
    directory = Path(args.dir)
    written = write_examples(directory, overwrite=args.overwrite)
    for path in written:
        print(f"wrote {path}")
    print(f"made {directory / 'results'}/ (where the configs write their results)")
    step = f"groovewear sweep configs/{QUICK}"
    if directory.resolve() != Path.cwd().resolve():
        step = f"cd {shlex.quote(str(directory))} && {step}"
    print(f"next: {step}")
    return 0
