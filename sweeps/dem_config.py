"""The ``[model.dem]`` config table: paper B's groove-edge DEM (docs/dem.md).

Keys carry their units; :func:`to_dem_params` converts to the SI
:class:`model.dem.parameters.DemParams`. ``preset = "reduced"`` starts from the small test
region (:func:`model.dem.parameters.reduced`) instead of paper B's; keys given explicitly
override the preset, and the keys left out are filled in with the preset's values when the table
is validated (:class:`sweeps.tables.DemTable`), so a DEM sweep's stored config holds them all.
Example::

    [model]
    fidelity = "dem"
    [model.dem]
    preset = "reduced"
    mass_scaling = 400
    tensile_strength_MPa = 1500
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from groovewear.sweeps.tables import DEM_FIELDS, DemTable, dem_default, dem_preset, validate_table

__all__ = ["dem_params_from_raw", "to_dem_params", "validate_dem_table"]


def to_dem_params(table: DemTable) -> Any:
    """Config units -> SI :class:`DemParams`: the preset, with the keys that differ from it.

    A key at its preset's value (every key the config left out) keeps the preset's SI value
    exactly, so a table read back from a dataset's stored config gives the same DemParams as the
    config it was written from (``0.06 mm * 1e-3`` is not ``6e-05 m`` to the last bit).
    """
    base = dem_preset(table.preset)
    changes: dict[str, Any] = {}
    for key, (name, to_si) in DEM_FIELDS.items():
        value = getattr(table, key)
        if value == dem_default(table.preset, key):
            continue
        if value is not None and to_si != 1:
            value = value * to_si
        changes[name] = value
    return dataclasses.replace(base, **changes)


def validate_dem_table(data: Any, source: str = "<config>") -> DemTable:
    """Validate a raw ``[model.dem]`` mapping; ConfigError names ``model.dem.<key>``."""
    return validate_table(DemTable, data, source, prefix=("model", "dem"))


def dem_params_from_raw(raw: Mapping[str, Any], source: str = "<config>") -> Any:
    """DemParams of a raw config's ``[model.dem]`` table (None when the table is absent)."""
    model = raw.get("model", {})
    if not isinstance(model, Mapping) or "dem" not in model:
        return None
    return to_dem_params(validate_dem_table(model["dem"], source))
