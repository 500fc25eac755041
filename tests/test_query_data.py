"""Results datasets of known values for the query and plot tests, and checks of their layout.

:func:`write_standin_dataset` writes the results-dataset layout of the README ("Sweeps") with plain
xarray from :func:`model.standin.evaluate_standin`, so every number in it is a closed form.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import xarray as xr

from groovewear.model.outputs import DIM_COORDS, PSI_DEG, SIDES, STATUS_CODES, output_specs
from groovewear.model.parameters import Numerics, Params
from groovewear.model.standin import evaluate_standin, standin_wear_mg

LAYERS = 4

# config key -> (units, long_name, config path, Params table, field, factor to SI)
AXES = {
    "speed_rpm": ("rpm", "inner ring speed", "operating.speed_rpm", "operating", "speed", 1.0),
    "radial_load_N": (
        "N",
        "radial load",
        "operating.radial_load_N",
        "operating",
        "radial_load",
        1.0,
    ),
    "span_deg": ("degree", "groove span angle", "groove.span_deg", "groove", "span", math.pi / 180),
    "width_mm": ("mm", "groove width", "groove.width_mm", "groove", "width", 1e-3),
}


def standin_params(point: dict[str, float], profiles: bool = False) -> Params:
    tables: dict[str, dict[str, float]] = {}
    for key, value in point.items():
        _, _, _, table, name, factor = AXES[key]
        tables.setdefault(table, {})[name] = value * factor
    base = Params(numerics=Numerics(layers=LAYERS, profiles=profiles))
    return base.with_(**tables)


def standin_dataset(
    axes: dict[str, list[float]],
    failed: tuple[dict[str, float], ...] = (),
    profiles: bool = False,
    title: str = "standin sweep",
    config_sha256: str = "0" * 64,
) -> xr.Dataset:
    """A results dataset over the grid ``axes`` (config key -> values) from the stand-in.

    Points in ``failed`` get status error, NaN outputs and a message.
    """
    names = list(axes)
    shape = tuple(len(axes[n]) for n in names)
    specs = output_specs(profiles=profiles)
    data: dict[str, np.ndarray] = {}
    for spec in specs:
        extra = tuple(LAYERS if d == "layer" else len(DIM_COORDS[d]) for d in spec.dims)
        dtype = "int8" if spec.dtype == "bool" else "f8"
        data[spec.name] = np.zeros(shape + extra, dtype=dtype)
    status = np.zeros(shape, dtype="int8")
    message = np.full(shape, "", dtype=object)
    failed_keys = [tuple(f[n] for n in names) for f in failed]
    for index in itertools.product(*(range(s) for s in shape)):
        point = {n: axes[n][i] for n, i in zip(names, index, strict=True)}
        result = evaluate_standin(standin_params(point, profiles))
        if tuple(point[n] for n in names) in failed_keys:
            status[index] = STATUS_CODES["error"]
            message[index] = "forced failure for the tests"
            for spec in specs:
                data[spec.name][index] = 0 if spec.dtype == "bool" else np.nan
            continue
        status[index] = STATUS_CODES[result.status]
        message[index] = result.message
        for spec in specs:
            data[spec.name][index] = getattr(result, spec.name)
    coords: dict[str, xr.Variable] = {}
    for n in names:
        units, long_name, path, *_ = AXES[n]
        coords[n] = xr.Variable(
            n,
            np.asarray(axes[n], dtype=float),
            {"units": units, "long_name": long_name, "config_path": path},
        )
    coords["layer"] = xr.Variable(
        "layer",
        np.arange(1, LAYERS + 1),
        {"units": "1", "long_name": "lattice layer (1 = surface)"},
    )
    coords["side"] = xr.Variable("side", np.array(SIDES), {"long_name": "groove side"})
    if profiles:
        coords["psi_deg"] = xr.Variable(
            "psi_deg", PSI_DEG, {"units": "degree", "long_name": "azimuth from the load line"}
        )
    variables = {
        spec.name: xr.Variable(
            (*names, *spec.dims),
            data[spec.name],
            {"units": spec.units, "long_name": spec.long_name},
        )
        for spec in specs
    }
    variables["ball_unloaded_in_groove"].attrs.update(
        flag_values=np.array([0, 1], dtype="int8"), flag_meanings="false true"
    )
    variables["status"] = xr.Variable(
        names,
        status,
        {
            "long_name": "point status",
            "flag_values": np.array([0, 1, 2], dtype="int8"),
            "flag_meanings": "ok infeasible error",
        },
    )
    variables["message"] = xr.Variable(names, message.astype(str), {"long_name": "status message"})
    attrs = {
        "Conventions": "CF-1.10",
        "title": title,
        "groovewear_version": "0.1.0",
        "created": "2026-12-13T00:00:00Z",
        "config": '[model]\nfidelity = "standin"\n',
        "config_sha256": config_sha256,
        "source": "groovewear",
    }
    # coordinates first in the file, as sweeps.dataset writes them: netCDF-C 4.10.1 crashes on a
    # second open of a file whose string coordinate (side) is defined after a variable using it
    ds = xr.Dataset(coords=coords, attrs=attrs)
    for name, variable in variables.items():
        ds[name] = variable
    return ds


def write_standin_dataset(path: Path, **kwargs) -> Path:
    standin_dataset(**kwargs).to_netcdf(path)
    return path


GRID = {
    "speed_rpm": [3000.0, 4000.0, 5000.0, 6000.0],
    "radial_load_N": [1000.0, 2000.0],
    "span_deg": [12.0, 16.0, 20.0, 24.0, 28.0, 32.0, 36.0],
}
FAILED = (
    {"speed_rpm": 6000.0, "radial_load_N": 2000.0, "span_deg": 20.0},
    {"speed_rpm": 6000.0, "radial_load_N": 2000.0, "span_deg": 24.0},
    {"speed_rpm": 3000.0, "radial_load_N": 1000.0, "span_deg": 12.0},
)


def test_fixture_values_are_the_standin_closed_form(tmp_path):
    path = write_standin_dataset(tmp_path / "grid.nc", axes=GRID, failed=FAILED)
    ds = xr.load_dataset(path)  # plain xarray, no groovewear import needed to read it
    value = ds["wear_mass_mg"].sel(speed_rpm=5000.0, radial_load_N=2000.0, span_deg=28.0)
    width_mm, edge_mm = Params().groove.width * 1e3, Params().groove.edge_radius * 1e3
    assert float(value) == standin_wear_mg(5000.0, 2000.0, 28.0, width_mm, edge_mm)
    assert ds["status"].dtype == np.int8 and int((ds["status"] != 0).sum()) == 3
    assert ds["max_force_per_layer_N"].dims == ("speed_rpm", "radial_load_N", "span_deg", "layer")
    assert ds["edge_force_N"].sel(side="other").dims == ("speed_rpm", "radial_load_N", "span_deg")
    assert ds.attrs["source"] == "groovewear" and ds["span_deg"].attrs["units"] == "degree"
    ds.close()
