"""The facts the write side and the read side share, each defined once.

- **Outputs**: :func:`groovewear.model.outputs.output_specs` (units, long names, dims and dtype
  from the result classes' fields); the dataset writer reads them from there and keeps no list.
- **Dimensions**: :data:`SWEEP_DIMS` (the one dimension of sampled and listed sweeps) and
  :data:`EXTRA_DIMS` (the outputs' own dimensions, from ``model.outputs.DIM_COORDS``), with
  their CF attributes (:func:`dim_attrs`); :data:`RESERVED_DIMS` is both, which no axis may take.
- **Status codes**: :data:`STATUS_CODES` (``model.outputs``'s) and the CF ``flag_values`` /
  ``flag_meanings`` of the ``status`` variable.
- **Config keys**: CF units from a key's suffix (:func:`units_of`) and readable long names
  (:func:`long_name_of`), for grid coordinates, plots, queries and study results.

Only ``model.outputs`` (numpy) is imported: the query side stays free of the model's chain.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from groovewear.model import laws
from groovewear.model.outputs import DIM_COORDS, STATUS_CODES, OutputSpec, output_specs

__all__ = [
    "DIM_ATTRS",
    "EXTRA_DIMS",
    "RESERVED_DIMS",
    "STATUS_CODES",
    "STATUS_ERROR",
    "STATUS_FLAG_MEANINGS",
    "STATUS_FLAG_VALUES",
    "STATUS_INFEASIBLE",
    "STATUS_OK",
    "SWEEP_DIMS",
    "OutputSpec",
    "dim_attrs",
    "long_name_of",
    "output_specs",
    "units_of",
]

# --------------------------------------------------------------------------------------------
# status codes

STATUS_OK: int = STATUS_CODES["ok"]
STATUS_INFEASIBLE: int = STATUS_CODES["infeasible"]
STATUS_ERROR: int = STATUS_CODES["error"]
#: CF attributes of the ``status`` variable, in code order
STATUS_FLAG_VALUES: np.ndarray = np.array(sorted(STATUS_CODES.values()), dtype=np.int8)
STATUS_FLAG_MEANINGS: str = " ".join(sorted(STATUS_CODES, key=STATUS_CODES.__getitem__))

# --------------------------------------------------------------------------------------------
# dimensions

#: the single dimension of a sampled ("sobol", "lhs") or listed ("points") sweep
SWEEP_DIMS: tuple[str, ...] = ("sample", "point")
#: dimensions of outputs beyond the sweep points, in the order of ``model.outputs.DIM_COORDS``
EXTRA_DIMS: tuple[str, ...] = tuple(DIM_COORDS)
#: dimension names the dataset uses for its own purposes: no sweep axis may take one
RESERVED_DIMS: tuple[str, ...] = (*SWEEP_DIMS, *EXTRA_DIMS)

DIM_ATTRS: dict[str, dict[str, str]] = {
    "sample": {"units": "1", "long_name": "sample index"},
    "point": {"units": "1", "long_name": "point index"},
    "layer": {"units": "1", "long_name": "lattice layer (1 = surface)"},
    "side": {"long_name": "groove side edge"},
    "psi_deg": {"units": "degree", "long_name": "azimuth around the raceway"},
    "region": {"long_name": "region of the groove pass"},
    "pass_bin": {"units": "1", "long_name": "bin of the ball's travel over the groove"},
    "end": {"long_name": "groove end edge"},
}


def dim_attrs(dim: str) -> dict[str, str]:
    """CF attributes of a dimension's coordinate (a dimension of a new result class that is
    not listed here nor in ``model.outputs.DIM_ATTRS`` gets units "1" and its name as long
    name)."""
    from groovewear.model.outputs import DIM_ATTRS as MODEL_DIM_ATTRS

    default = MODEL_DIM_ATTRS.get(dim, {"units": "1", "long_name": dim.replace("_", " ")})
    return dict(DIM_ATTRS.get(dim, default))


# --------------------------------------------------------------------------------------------
# config keys

#: CF units of a config key by its suffix
KEY_UNITS: dict[str, str] = {
    "_mm": "mm",
    "_um": "um",
    "_deg": "degree",
    "_rpm": "rpm",
    "_N": "N",
    "_h": "h",
    "_g": "g",
    "_GPa": "GPa",
    "_MPa": "MPa",
    "_kg_m3": "kg m-3",
    "_J_m2": "J m-2",
    "_us": "us",
    "_HV": "kgf mm-2",  # the Vickers hardness number is the load over the indent's area
}
#: readable names of config paths (others are made from the path: ``"model layers"``)
KEY_LONG_NAMES: dict[str, str] = {
    "bearing.pitch_diameter_mm": "pitch diameter",
    "bearing.ball_diameter_mm": "ball diameter",
    "bearing.balls": "number of balls",
    "bearing.outer_curvature_mm": "outer raceway curvature radius",
    "bearing.inner_curvature_mm": "inner raceway curvature radius",
    "bearing.contact_angle_deg": "contact angle",
    "bearing.clearance_um": "radial clearance",
    "bearing.outer_ring_mass_g": "outer ring mass",
    "materials.ring": "ring material",
    "materials.ball": "ball material",
    "materials.ring.hardness_HV": "ring Vickers hardness",
    "materials.ball.hardness_HV": "ball Vickers hardness",
    "groove.span_deg": "groove span angle",
    "groove.center_deg": "groove centre azimuth",
    "groove.width_mm": "groove width",
    "groove.edge_radius_mm": "groove edge radius",
    "groove.depth_mm": "groove depth",
    "groove.slip": "slip in the groove",
    "operating.speed_rpm": "inner ring speed, revolutions per minute",
    "operating.radial_load_N": "radial load",
    "operating.duration_h": "test duration",
    "model.particle_diameter_mm": "lattice particle diameter",
    "model.layers": "number of lattice layers",
    "model.cage_steps": "cage positions per revolution",
    "model.bond_strength_N": "bond strength parameter",
    "model.damage_law": "damage law",
    # the damage laws' parameters: their names in the registry (model.laws)
    **{f"model.{k}": laws.parameter(k).long_name for k in laws.parameter_keys()},
    "model.fluctuation_sigma": "relative load fluctuation",
    "model.seed": "random seed",
}


def units_of(key: str) -> str:
    """CF ``units`` of a config key from its suffix (``span_deg`` -> ``"degree"``), else "1"
    (a dotted path works too: its last key counts)."""
    key = key.rsplit(".", 1)[-1]
    for suffix, units in KEY_UNITS.items():
        if key.endswith(suffix):
            return units
    return "1"


def long_name_of(path: str) -> str:
    """A readable name of a config path (``"groove.span_deg"`` -> ``"groove span angle"``)."""
    if path in KEY_LONG_NAMES:
        return KEY_LONG_NAMES[path]
    key = path.rsplit(".", 1)[-1]
    for suffix in KEY_UNITS:
        key = key.removesuffix(suffix)
    return f"{path.split('.')[0]} {key.replace('_', ' ')}"


def key_attrs(path: str) -> dict[str, Any]:
    """CF attributes of a coordinate that holds a config key's values."""
    return {"units": units_of(path), "long_name": long_name_of(path), "config_path": path}
