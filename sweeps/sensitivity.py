"""Global sensitivity analysis of a sweep: Sobol' indices from a Saltelli design, and Morris
screening (docs/analysis.md).

A sweep with ``[sweep] mode = "saltelli"`` or ``"morris"`` draws its points with SALib
(:func:`design`), so that the same samples can be analysed afterwards. The dataset stores the
full config, whose ``[sweep]`` table *is* the design (mode, samples, seed, levels, ranges in
their order); :func:`stored_design` reads it back, draws the design again and checks it against
the inputs stored along ``sample``, so indices are recomputed from the file alone.

- :func:`sobol_indices`: first-order ``S1`` and total ``ST`` indices (Saltelli 2010's and
  Jansen's estimators, as SALib's ``sobol.analyze``) with bootstrap confidence intervals.
- :func:`morris_indices`: ``mu_star`` (mean absolute elementary effect, with its bootstrap
  interval), ``mu`` and ``sigma`` (Morris 1991; Campolongo et al. 2007).

Both return an :class:`xarray.Dataset` over ``(output, input)``.
"""

from __future__ import annotations

import json
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from groovewear.sweeps.errors import ConfigError, DatasetError

__all__ = [
    "MODES",
    "Design",
    "design",
    "design_size",
    "morris_indices",
    "sensitivity",
    "sobol_indices",
    "stored_design",
    "write_indices",
]

#: the sweep modes whose samples a sensitivity analysis reads
MODES = ("saltelli", "morris")
#: Morris: grid levels per input unless ``[sweep] levels`` says otherwise (Saltelli et al. 2008
#: recommend 4 levels with 10 to 50 trajectories)
DEFAULT_LEVELS = 4


@dataclass(frozen=True)
class Design:
    """A sensitivity design: the mode, ``samples`` (Saltelli's base sample size N, or Morris's
    trajectories r), the seed, Morris's levels, and the inputs (config path, coordinate name,
    bounds) in the config's order."""

    mode: str
    samples: int
    seed: int
    levels: int
    paths: tuple[str, ...]
    names: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]

    @property
    def problem(self) -> dict[str, Any]:
        """SALib's problem definition."""
        return {
            "num_vars": len(self.names),
            "names": list(self.names),
            "bounds": [list(b) for b in self.bounds],
        }

    @property
    def n_points(self) -> int:
        return design_size(self.mode, self.samples, len(self.names))


def design_size(mode: str, samples: int, inputs: int) -> int:
    """Points of a design: Saltelli N (D + 2) (first-order and total indices), Morris
    r (D + 1)."""
    return samples * (inputs + 2) if mode == "saltelli" else samples * (inputs + 1)


def check_design(mode: str, samples: int, levels: int, source: str) -> None:
    """One-line errors for a design that SALib would draw badly: Saltelli's N a power of two
    (the Sobol' sequence is balanced only there), Morris's levels even and >= 2."""
    if mode == "saltelli" and (samples < 2 or samples & (samples - 1)):
        raise ConfigError(
            f'{source}: sweep.samples: mode = "saltelli" needs a power of two >= 2 (the '
            f"Sobol' sequence is balanced only there), e.g. 256 or 512; got {samples}"
        )
    if mode == "morris" and (levels < 2 or levels % 2):
        raise ConfigError(
            f'{source}: sweep.levels: mode = "morris" needs an even number of levels >= 2, '
            f"e.g. 4; got {levels!r}"
        )


def design(d: Design) -> np.ndarray:
    """The design's points, ``(n_points, inputs)``, in the inputs' units: SALib's Saltelli
    scheme on a scrambled Sobol' sequence (``calc_second_order=False``), or Morris
    trajectories on a ``levels``-level grid; the same for the same seed."""
    if d.mode == "saltelli":
        from SALib.sample import sobol as sobol_sample

        return sobol_sample.sample(
            d.problem, d.samples, calc_second_order=False, scramble=True, seed=d.seed
        )
    from SALib.sample import morris as morris_sample

    return morris_sample.sample(d.problem, d.samples, num_levels=d.levels, seed=d.seed)


def _ranges(node: dict[str, Any], prefix: str = "") -> list[tuple[str, tuple[float, float]]]:
    out = []
    for key, value in node.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict) and set(value) == {"start", "stop"}:
            out.append((path, (float(value["start"]), float(value["stop"]))))
        elif isinstance(value, dict):
            out += _ranges(value, f"{path}.")
    return out


def design_of(table: dict[str, Any], source: str) -> Design:
    """The design of a config's ``[sweep]`` table in a sensitivity mode."""
    mode = table.get("mode")
    if mode not in MODES:
        raise DatasetError(
            f"{source}: not a sensitivity design (sweep mode {mode!r}); run the sweep with "
            f'[sweep] mode = "saltelli" or "morris"'
        )
    axes = _ranges({k: v for k, v in table.items() if isinstance(v, dict)})
    return Design(
        mode=mode,
        samples=int(table["samples"]),
        seed=int(table.get("seed", 0)),
        levels=int(table.get("levels", DEFAULT_LEVELS)),
        paths=tuple(p for p, _ in axes),
        names=tuple(p.rsplit(".", 1)[-1] for p, _ in axes),
        bounds=tuple(b for _, b in axes),
    )


def stored_design(ds: xr.Dataset, source: str = "dataset") -> tuple[Design, np.ndarray]:
    """The design a results file was swept on, and its points, checked against the inputs
    stored along ``sample`` (DatasetError if they differ: the file is not this design's)."""
    if "config" not in ds.attrs:
        raise DatasetError(f"{source}: no config attribute: not a groovewear sweep")
    table = tomllib.loads(ds.attrs["config"]).get("sweep", {})
    d = design_of(table, source)
    points = design(d)
    if "sample" not in ds.dims or ds.sizes["sample"] != len(points):
        raise DatasetError(
            f"{source}: the {d.mode} design has {len(points)} points, the file "
            f"{ds.sizes.get('sample', 0)} samples"
        )
    names = []
    for j, (path, name) in enumerate(zip(d.paths, d.names, strict=True)):
        # an axis whose key is also an output's name is stored as <table>_<key>
        name = next((n for n in (name, "_".join(path.split(".")[-2:])) if n in ds.coords), name)
        if name not in ds.coords or not np.allclose(
            ds[name].values, points[:, j], rtol=1e-9, atol=0.0
        ):
            raise DatasetError(f"{source}: the stored {name} is not the {d.mode} design's")
        names.append(name)
    return replace(d, names=tuple(names)), points


def _outputs(ds: xr.Dataset, names: Sequence[str], source: str) -> dict[str, np.ndarray]:
    if not names:
        raise DatasetError("--var: name at least one output to analyse, e.g. --var wear_mass_mg")
    out = {}
    ok = ds["status"].values == 0 if "status" in ds else np.ones(ds.sizes["sample"], bool)
    for name in names:
        if name not in ds.data_vars:
            valid = ", ".join(v for v in ds.data_vars if ds[v].dims == ("sample",))
            raise DatasetError(f"--var {name}: unknown variable; valid: {valid}")
        var = ds[name]
        if var.dims != ("sample",) or var.dtype.kind not in "fiu":
            raise DatasetError(f"--var {name}: not a numeric output of one value per point")
        y = var.values.astype(float)
        bad = ~(ok & np.isfinite(y))
        if bad.any():
            raise DatasetError(
                f"{source}: {int(bad.sum())} of {y.size} points have no finite {name} (status "
                "not ok): the indices need every point of the design; narrow the ranges to "
                "feasible designs"
            )
        out[name] = y
    return out


def _indices_dataset(
    d: Design, columns: dict[str, dict[str, np.ndarray]], attrs: dict[str, Any], ds: xr.Dataset
) -> xr.Dataset:
    outputs = list(columns)
    first = columns[outputs[0]]
    data = {
        key: (("output", "input"), np.array([columns[o][key] for o in outputs], dtype=float))
        for key in first
    }
    out = xr.Dataset(data, coords={"output": outputs, "input": list(d.names)})
    out["input_path"] = ("input", list(d.paths), {"long_name": "config path of the input"})
    out["input_low"] = (
        "input",
        [b[0] for b in d.bounds],
        {"long_name": "lower bound of the input's range (in input_units)"},
    )
    out["input_high"] = (
        "input",
        [b[1] for b in d.bounds],
        {"long_name": "upper bound of the input's range (in input_units)"},
    )
    out["input_units"] = (
        "input",
        [str(ds[n].attrs.get("units", "")) if n in ds.coords else "" for n in d.names],
        {"long_name": "units of the input"},
    )
    out.attrs.update(
        {
            "Conventions": "CF-1.10",
            "title": f"{d.mode} sensitivity indices",
            "source": "groovewear sensitivity",
            "design": json.dumps(
                {"mode": d.mode, "samples": d.samples, "seed": d.seed, "levels": d.levels}
            ),
            "config_sha256": ds.attrs.get("config_sha256", ""),
            **attrs,
        }
    )
    return out


#: per method: its design's mode, its indices with their long names, and their units (None:
#: the output's units per unit of the scaled input)
_INDICES = {
    "sobol": (
        "saltelli",
        {
            "S1": "first-order Sobol' index",
            "S1_conf": "half-width of the S1 confidence interval",
            "ST": "total Sobol' index",
            "ST_conf": "half-width of the ST confidence interval",
        },
        "1",
    ),
    "morris": (
        "morris",
        {
            "mu": "mean elementary effect",
            "mu_star": "mean absolute elementary effect",
            "sigma": "standard deviation of the elementary effects",
            "mu_star_conf": "half-width of the mu_star confidence interval",
        },
        None,
    ),
}


def _analyse(
    method: str,
    ds: xr.Dataset,
    names: Sequence[str],
    *,
    resamples: int = 1000,
    confidence: float = 0.95,
    seed: int = 0,
    source: str = "dataset",
) -> xr.Dataset:
    from SALib.analyze import morris, sobol

    mode, long, units = _INDICES[method]
    d, points = stored_design(ds, source)
    if d.mode != mode:
        what = "Sobol' indices need" if method == "sobol" else "Morris screening needs"
        raise DatasetError(f"{source}: {what} a {mode} design, this is {d.mode}")
    salib = {"num_resamples": resamples, "conf_level": confidence, "seed": seed}
    columns = {}
    for name, y in _outputs(ds, names, source).items():
        if method == "sobol":
            s = sobol.analyze(d.problem, y, calc_second_order=False, **salib)
        else:
            s = morris.analyze(d.problem, points, y, num_levels=d.levels, **salib)
        columns[name] = {k: np.asarray(s[k], dtype=float) for k in long}
    attrs = {
        "bootstrap_resamples": resamples,
        "confidence_level": confidence,
        "bootstrap_seed": seed,
    }
    out = _indices_dataset(d, columns, attrs, ds)
    for key, text in long.items():
        out[key].attrs["long_name"] = text
        if units:
            out[key].attrs["units"] = units
    return out


def sobol_indices(ds: xr.Dataset, names: Sequence[str], **options: Any) -> xr.Dataset:
    """First-order and total Sobol' indices of each output in ``names`` with their bootstrap
    confidence intervals; ``options``: ``resamples`` (1000), ``confidence`` (0.95) for the
    intervals' half-widths, ``seed`` (0) of the bootstrap, ``source`` (the file, for messages)."""
    return _analyse("sobol", ds, names, **options)


def morris_indices(ds: xr.Dataset, names: Sequence[str], **options: Any) -> xr.Dataset:
    """Morris screening of each output in ``names``: ``mu_star`` with its bootstrap interval,
    ``mu`` and ``sigma`` of the elementary effects, per unit of the input scaled to [0, 1];
    ``options`` as :func:`sobol_indices`'."""
    return _analyse("morris", ds, names, **options)


def sensitivity(
    ds: xr.Dataset, names: Sequence[str], *, source: str = "dataset", **options: Any
) -> xr.Dataset:
    """Sobol' indices of a saltelli design or Morris screening of a morris design."""
    mode = tomllib.loads(ds.attrs.get("config", "")).get("sweep", {}).get("mode")
    if mode == "morris":
        return morris_indices(ds, names, source=source, **options)
    return sobol_indices(ds, names, source=source, **options)


def write_indices(indices: xr.Dataset, path: str | Path, command: str | None = None) -> None:
    """Write the indices as a CF-1.10 netCDF file: ``output`` and ``input`` as integer indices
    with their words in ``output_label`` and ``input_label`` (CF 1.10 section 6.1.1, as the
    sweep files' ``side``; :func:`groovewear.sweeps.stores.with_labels` turns them back into
    the coordinates), text as char arrays, and a ``history`` line of ``command`` (default: the
    command line, or this call)."""
    from groovewear.sweeps.dataset import command_line, history_line

    out = indices.copy()
    for dim, what in (("output", "analysed output"), ("input", "sensitivity input")):
        words = [str(v) for v in out[dim].values]
        out = out.assign_coords(
            {
                dim: (
                    dim,
                    np.arange(len(words), dtype=np.int32),
                    {"units": "1", "long_name": f"{what} (index of {dim}_label)"},
                ),
                f"{dim}_label": (dim, words, {"long_name": what}),
            }
        )
    if command is None:
        command = command_line() or f"groovewear.sweeps.sensitivity.write_indices({str(path)!r})"
    line = history_line(command)
    previous = out.attrs.get("history")
    out.attrs["history"] = f"{previous}\n{line}" if previous else line
    encoding: dict[str, dict[str, Any]] = {name: {"_FillValue": None} for name in out.coords}
    for name, var in out.variables.items():
        if var.dtype.kind in "OUS":
            encoding[name] = {
                "dtype": "S1",
                "_Encoding": "utf-8",
                "char_dim_name": f"{name}_strlen",
                "_FillValue": None,
            }
    out.to_netcdf(path, encoding=encoding)


def plot_indices(indices: xr.Dataset, path: str) -> None:
    """A bar chart per output: S1 and ST with their intervals (Sobol'), or mu_star with its
    interval and sigma (Morris), one bar group per input."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    outputs = list(indices["output"].values)
    inputs = list(indices["input"].values)
    fig = Figure(figsize=(1.2 + 1.1 * len(inputs), 2.8 * len(outputs)), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(outputs), 1, squeeze=False)[:, 0]
    x = np.arange(len(inputs))
    sobol = "S1" in indices
    for ax, output in zip(axes, outputs, strict=True):
        row = indices.sel(output=output)
        if sobol:
            for shift, key, label in ((-0.2, "S1", "first order S1"), (0.2, "ST", "total ST")):
                ax.bar(
                    x + shift,
                    row[key].values,
                    0.4,
                    yerr=row[f"{key}_conf"].values,
                    capsize=3,
                    label=label,
                )
            ax.set_ylabel("Sobol' index")
            ax.set_ylim(min(0.0, float(np.nanmin(row["S1"].values)) - 0.05), 1.05)
        else:
            ax.bar(
                x - 0.2,
                row["mu_star"].values,
                0.4,
                yerr=row["mu_star_conf"].values,
                capsize=3,
                label="mu*",
            )
            ax.bar(x + 0.2, row["sigma"].values, 0.4, label="sigma")
            ax.set_ylabel("elementary effect")
        ax.set_xticks(x, inputs)
        ax.set_title(str(output))
        ax.axhline(0.0, color="0.5", lw=0.5)
        ax.legend(fontsize="small")
    fig.savefig(path, dpi=120)
