"""The results dataset's metadata: its global attributes and history, its coordinate variables,
and the attributes of ``status``, ``message`` and every output.

Workers turn a batch of result objects into arrays (:func:`sweeps.layout.pack_results`); the
client writes each batch to a part file (:func:`sweeps.partfiles.write_part`, atomically) and at
the end :mod:`sweeps.writers` assembles the parts into one compressed CF netCDF file or a Zarr
store with this module's metadata: one dimension per sweep axis (or ``sample`` / ``point``),
then the outputs' own dimensions (``layer``, ``side``, ``psi_deg``, ...).

The layout and the packing are :mod:`sweeps.layout`'s, the part files :mod:`sweeps.partfiles`'.
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from groovewear.sweeps.layout import Layout, dim_coord
from groovewear.sweeps.registry import (
    STATUS_FLAG_MEANINGS,
    STATUS_FLAG_VALUES,
    OutputSpec,
    dim_attrs,
)
from groovewear.sweeps.stores import LABEL_SUFFIX

__all__ = [
    "CoordVar",
    "MESSAGE_ATTRS",
    "STATUS_ATTRS",
    "auxiliary_coordinates",
    "command_line",
    "coordinate_variables",
    "extra_dims",
    "global_attributes",
    "groovewear_version",
    "history_line",
    "output_attrs",
    "utc_now",
]

if TYPE_CHECKING:  # (grid's designs come from sensitivity, which writes history lines)
    from groovewear.sweeps.config import Config
    from groovewear.sweeps.grid import Sweep


# --------------------------------------------------------------------------------------------
# the dataset's metadata


def global_attributes(
    config: Config, title: str, history: Sequence[str] | str | None = None
) -> dict[str, str]:
    """The provenance attributes of a sweep's or a study's dataset: conventions, title,
    source, version, creation time, the CF ``history`` (lines ``"timestamp: command"``, oldest
    first, when given), the resolved config (:attr:`Config.toml`) and its hash
    (:attr:`Config.sha256`)."""
    attrs = {
        "Conventions": "CF-1.10",
        "title": title,
        "source": "groovewear",
        "groovewear_version": groovewear_version(),
        "created": utc_now(),
    }
    if history:
        attrs["history"] = history if isinstance(history, str) else "\n".join(history)
    attrs["config"] = config.toml
    attrs["config_sha256"] = config.sha256
    return attrs


def utc_now() -> str:
    """The time now, as CF and ISO 8601 write it in UTC: ``2026-12-15T17:30:00Z``."""
    return _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def command_line() -> str | None:
    """This process's ``groovewear`` command line (run as ``groovewear`` or ``python -m
    groovewear``), for a file's ``history``; None when groovewear is called from Python."""
    import shlex
    import sys

    program = Path(sys.argv[0]).name if sys.argv and sys.argv[0] else ""
    parent = Path(sys.argv[0]).parent.name if sys.argv and sys.argv[0] else ""
    if program == "groovewear" or (program == "__main__.py" and parent in ("groovewear", "cli")):
        return shlex.join(["groovewear", *sys.argv[1:]])
    return None


def history_line(command: str) -> str:
    """One line of the CF ``history`` attribute: ``"<UTC time>: <command>"``, every credential
    of a URL in it (``--scheduler``, ``--storage``) masked (sweeps.config.mask_secrets)."""
    import shlex

    from groovewear.sweeps.config import mask_secrets

    try:
        words = shlex.split(command)
    except ValueError:  # unbalanced quotes: not a shell line
        words = command.split()
    urls = [w.partition("=")[2] if w.startswith("--") else w for w in words if "://" in w]
    return f"{utc_now()}: {' '.join(mask_secrets(command, urls).split())}"


def groovewear_version() -> str:
    """The installed distribution's version; the source tree's pyproject.toml when groovewear
    runs uninstalled from a checkout."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("groovewear")
    except PackageNotFoundError:
        import tomllib

        pyproject = Path(__file__).resolve().parent.parent / "pyproject.toml"
        try:
            return str(tomllib.loads(pyproject.read_text())["project"]["version"]) + "+source"
        except (OSError, KeyError, tomllib.TOMLDecodeError):
            return "unknown"


@dataclass(frozen=True)
class CoordVar:
    """A coordinate variable of the dataset: a dimension's (``dims == (name,)``) or an
    auxiliary one (a sampled parameter along ``sample``, a dimension's labels)."""

    name: str
    dims: tuple[str, ...]
    values: np.ndarray
    attrs: dict[str, Any]

    @property
    def is_text(self) -> bool:
        return self.values.dtype.kind in "USO"


def coordinate_variables(sweep: Sweep, layout: Layout, sizes: dict[str, int]) -> list[CoordVar]:
    """The coordinates of a sweep's dataset, in file order: the sweep axes (or the ``sample``
    / ``point`` index and the parameters along it), then the outputs' own dimensions.

    An output dimension whose values are words (``side``: loaded, other; ``region``) is a
    numeric index 0..n-1 (``units = "1"``) with the words in the auxiliary label variable
    ``<dim>_label`` (CF 1.10 section 6.1.1, string-valued coordinates): CF checkers test a
    dimension's coordinate for monotonic numbers, which words are not. groovewear's readers put
    the words back as the dimension's coordinate (:func:`sweeps.stores.with_labels`)."""
    out: list[CoordVar] = []
    if sweep.mode == "grid":
        for axis in sweep.axes:
            out.append(CoordVar(axis.name, (axis.name,), np.asarray(axis.values), axis.attrs))
    else:
        dim = sweep.dims[0]
        out.append(CoordVar(dim, (dim,), np.arange(sweep.n_points), dim_attrs(dim)))
        for name, values in sweep.coords().items():
            axis = next(a for a in sweep.axes if a.name == name)
            out.append(CoordVar(name, (dim,), np.asarray(values), axis.attrs))
    for dim in extra_dims(layout):
        values = dim_coord(dim, sizes[dim])
        attrs = dim_attrs(dim)
        if values.dtype.kind in "USO":
            index_attrs = {
                "units": "1",
                "long_name": f"{attrs.get('long_name', dim)} (index of {dim}{LABEL_SUFFIX})",
            }
            out.append(CoordVar(dim, (dim,), np.arange(values.size), index_attrs))
            labels = np.asarray([str(v) for v in values], dtype=object)
            label_attrs = {k: v for k, v in attrs.items() if k != "units"}
            out.append(CoordVar(dim + LABEL_SUFFIX, (dim,), labels, label_attrs))
        else:
            out.append(CoordVar(dim, (dim,), values, attrs))
    return out


def extra_dims(layout: Layout) -> list[str]:
    """The outputs' own dimensions (``layer``, ``side``, ...), in the order the outputs use
    them."""
    return list(dict.fromkeys(d for s in layout.specs for d in s.dims))


def auxiliary_coordinates(coords: Sequence[CoordVar], dims: Sequence[str]) -> str:
    """The CF ``coordinates`` attribute of a variable over ``dims``: the auxiliary coordinates
    (not a dimension's own) whose dimensions it has; "" when none."""
    return " ".join(c.name for c in coords if c.dims != (c.name,) and set(c.dims) <= set(dims))


def output_attrs(spec: OutputSpec) -> dict[str, Any]:
    """CF attributes of an output's variable (a bool output is a 0/1 flag)."""
    attrs: dict[str, Any] = {}
    if spec.dtype == "bool":
        attrs["flag_values"] = np.array([0, 1], dtype=np.int8)
        attrs["flag_meanings"] = "false true"
    attrs["units"] = spec.units
    attrs["long_name"] = spec.long_name
    return attrs


STATUS_ATTRS: dict[str, Any] = {
    "long_name": "evaluation status",
    "flag_values": STATUS_FLAG_VALUES,
    "flag_meanings": STATUS_FLAG_MEANINGS,
}
MESSAGE_ATTRS: dict[str, Any] = {
    "long_name": "reason for an infeasible or failed point (empty when ok)",
}
