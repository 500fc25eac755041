"""The model's outputs (docs/model.md section 12): one dataclass whose fields carry units and names.

This is the one registry of outputs in the project: the dataset writer of ``sweeps``, the
command line and the optimiser read every output's name, units, long name, extra dimension and
dtype from the field metadata (:func:`output_specs`, :class:`OutputSpec`), and the coordinates,
units and long names of the extra dimensions from :data:`DIM_COORDS` and :data:`DIM_ATTRS`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

#: Integer status codes, stored in datasets as a CF flag variable.
STATUS_CODES: dict[str, int] = {"ok": 0, "infeasible": 1, "error": 2}

#: Labels of the ``side`` dimension of the two groove side-edge outputs.
SIDES: tuple[str, str] = ("loaded", "other")

#: Azimuths of the optional profiles [deg]: a fixed grid so that profiles of different
#: designs share one coordinate.
PSI_DEG: np.ndarray = np.arange(-180.0, 180.0, 0.5)

#: Labels of the ``end`` dimension of the per-end-edge outputs of the worn geometry (docs/model.md
#: 17.3): the groove's entry and exit end edges.
ENDS: tuple[str, str] = ("entry", "exit")

#: Regions of the groove pass (paper B's DEM split).
REGIONS: tuple[str, str, str] = ("entry", "middle", "exit")

#: Probabilities of the uncertainty bands' ``quantile`` dimension: the 5 %, 50 % and 95 % values
#: of a wear output over the damage law's parameter draws (``[model] uncertainty_samples``).
QUANTILES: tuple[float, float, float] = (0.05, 0.5, 0.95)

#: The outputs that have an uncertainty band ``<name>_band`` (over ``quantile``, after their own
#: dims) when ``[model] uncertainty_samples`` > 0: the wear outputs, which the damage law's
#: parameters set (the force field's outputs do not depend on them).
BAND_OUTPUTS: tuple[str, ...] = (
    "wear_mass_mg",
    "wear_mass_raceway_mg",
    "wear_mass_groove_mg",
    "wear_mass_entry_mg",
    "wear_mass_exit_mg",
    "wear_mass_impact_mg",
    "wear_mass_side_mg",
    "wear_rate",
    "wear_depth_mm",
    "wear_depth_mean_um",
)

#: Coordinate values of the outputs' extra dimensions; None means 1..n (n the array length).
#: A result class with other dims registers them here.
DIM_COORDS: dict[str, Any] = {
    "layer": None,
    "side": np.array(SIDES),
    "psi_deg": PSI_DEG,
    "region": np.array(REGIONS),
    "end": np.array(ENDS),  # the worn geometry's end edges (docs/model.md 17.3)
    "pass_bin": None,  # the DEM's bins of the ball's travel (model.dem.outputs)
    "quantile": np.array(QUANTILES),  # the uncertainty bands' (docs/model.md 13)
}


#: Units and long names of the outputs' extra dimensions (the CF attributes of their coordinate
#: variables); a result class with other dims registers them here, as in :data:`DIM_COORDS`.
DIM_ATTRS: dict[str, dict[str, str]] = {
    "layer": {"units": "1", "long_name": "lattice layer (1 = surface)"},
    "side": {"long_name": "groove side edge"},
    "psi_deg": {"units": "degree", "long_name": "azimuth around the raceway"},
    "region": {"long_name": "region of the groove pass"},
    "end": {"long_name": "groove end edge"},
    "pass_bin": {"units": "1", "long_name": "bin of the ball's travel through the pass"},
    "quantile": {
        "units": "1",
        "long_name": "probability of the quantile over the damage law's parameter draws",
    },
}


@dataclass(frozen=True)
class OutputSpec:
    """What a writer needs of one output.

    Attributes
    ----------
    name : the variable's name (the result's field)
    units : CF units ("1" for counts and ratios)
    long_name : CF long name
    dims : its extra dimensions beyond the point's: () for a scalar, else one of
        :data:`DIM_COORDS` ("layer", "side", "psi_deg", "region", "pass_bin")
    dtype : "f8" (NaN when missing) or "bool" (stored as a 0/1 flag, False when missing)
    """

    name: str
    units: str
    long_name: str
    dims: tuple[str, ...]
    dtype: str

    @property
    def dim(self) -> str | None:
        """The extra dimension, None for a scalar output."""
        return self.dims[0] if self.dims else None

    @property
    def band(self) -> bool:
        """An uncertainty band (over ``quantile``, only with ``uncertainty_samples`` > 0)."""
        return "quantile" in self.dims

    @property
    def profile(self) -> bool:
        """An optional profile around the raceway (over ``psi_deg``, only with ``profiles``)."""
        return self.dims == ("psi_deg",)

    @property
    def fill_value(self) -> float | bool:
        """The value of a missing output (an infeasible or failed point)."""
        return False if self.dtype == "bool" else math.nan

    @property
    def attrs(self) -> dict[str, Any]:
        """CF attributes of the stored variable: units and long name, and for a bool output
        its 0/1 flag values and meanings."""
        out: dict[str, Any] = {"units": self.units, "long_name": self.long_name}
        if self.dtype == "bool":
            out.update(flag_values=np.array([0, 1], dtype=np.int8), flag_meanings="false true")
        return out


def _band_field(of: Any) -> Any:
    """The uncertainty band of the output field ``of`` (declared above it with
    :func:`output_field`): its 5, 50 and 95 % values over ``quantile``, in its units."""
    meta = of.metadata
    long_name = f"{meta['long_name']}: quantile over the calibration's parameter draws"
    return output_field(meta["units"], long_name, (*meta["dims"], "quantile"))


def output_field(units: str, long_name: str, dims: tuple[str, ...] = (), dtype: str = "f8") -> Any:
    default: Any = math.nan if dims == () and dtype == "f8" else None
    if dtype == "bool":
        default = False
    return field(
        default=default,
        metadata={"units": units, "long_name": long_name, "dims": dims, "dtype": dtype},
    )


@dataclass(frozen=True)
class WearResult:
    """Outputs of one evaluation. Scalars are floats; per-layer fields are arrays over ``layer``
    (layer 1 is the surface), per-side over ``side`` (:data:`SIDES`), profiles over ``psi_deg``
    (:data:`PSI_DEG`, present only when ``profiles`` is on).
    """

    status: str = "ok"
    message: str = ""
    # wear (sections 11, 12)
    wear_mass_mg: float = output_field("mg", "wear mass (shed particles times particle mass)")
    wear_mass_raceway_mg: float = output_field("mg", "wear mass shed by raceway contacts")
    wear_mass_groove_mg: float = output_field(
        "mg", "wear mass shed at groove edges, ends and impacts"
    )
    wear_mass_entry_mg: float = output_field(
        "mg", "wear mass of the groove entry end edge (quasi-static and impact)"
    )
    wear_mass_exit_mg: float = output_field(
        "mg", "wear mass of the groove exit end edge (quasi-static and impact)"
    )
    wear_mass_impact_mg: float = output_field(
        "mg", "wear mass removed by the entry and exit impacts (part of the end edges' wear)"
    )
    wear_mass_side_mg: Any = output_field(
        "mg", "wear mass of the groove side edges, loaded and other", ("side",)
    )
    wear_rate: float = output_field("1", "wear mass over outer ring mass (paper A's wear rate)")
    broken_bond_fraction: float = output_field("1", "bonds touching a shed particle over all bonds")
    wear_depth_mm: float = output_field(
        "mm", "deepest quasi-static removal: layers removed from one column times h"
    )
    wear_depth_mean_um: float = output_field(
        "um", "mean quasi-static removal depth over the worn track (columns losing >= 0.01 layer)"
    )
    shed_particles: float = output_field("1", "number of shed (removed) particles")
    shed_per_layer: Any = output_field(
        "1", "particles removed from each lattice layer (quasi-static removal)", ("layer",)
    )
    # expected removal per ball pass over the groove, by part (section 11.1)
    removal_per_pass_entry: float = output_field(
        "1", "particles removed per ball pass at the groove entry end edge (with its impact)"
    )
    removal_per_pass_exit: float = output_field(
        "1", "particles removed per ball pass at the groove exit end edge (with its impact)"
    )
    removal_per_pass_side_loaded: float = output_field(
        "1", "particles removed per ball pass at the groove's loaded side edge"
    )
    removal_per_pass_side_other: float = output_field(
        "1", "particles removed per ball pass at the groove's other side edge"
    )
    removal_per_pass_impact_entry: float = output_field(
        "1", "particles removed per ball pass by the impact at the groove entry"
    )
    removal_per_pass_impact_exit: float = output_field(
        "1", "particles removed per ball pass by the impact at the groove exit"
    )
    max_force_per_layer_N: Any = output_field(
        "N", "largest particle force per lattice layer", ("layer",)
    )
    # contacts (sections 3, 4, 8)
    max_contact_load_N: float = output_field("N", "largest ball-raceway contact load")
    max_p0_GPa: float = output_field(
        "GPa",
        "largest carried peak contact pressure (raceway, edges, impacts), at most the ring's "
        "hardness (truncated Hertz field)",
    )
    contact_p0_elastic_GPa: float = output_field(
        "GPa", "largest elastic Hertz peak pressure (raceway, edges, impacts)"
    )
    plastic_ratio_raceway: float = output_field(
        "1", "raceway elastic peak pressure over the onset of flow 1.6 Y (> 1: yields)"
    )
    plastic_ratio_side: float = output_field(
        "1", "groove side-edge elastic peak pressure over the onset of flow 1.6 Y (> 1: yields)"
    )
    plastic_ratio_entry: float = output_field(
        "1",
        "groove entry elastic peak pressure (end edge, landing) over the onset of flow 1.6 Y",
    )
    plastic_ratio_exit: float = output_field(
        "1", "groove exit elastic peak pressure (end edge, impact) over the onset of flow 1.6 Y"
    )
    q_max_N: float = output_field("N", "largest first-layer particle force")
    # bonds and cycles (sections 10, 11)
    bond_strength_N: float = output_field("N", "initial bond strength F_b")
    threshold_N: float = output_field(
        "N",
        "surface force that removes one layer in the duration (threshold law: bond strength "
        "after the duration's passes F_th(N))",
    )
    cycles: float = output_field("1", "ball passes over one raceway point in the duration")
    # groove (sections 5, 6)
    groove_drop_um: float = output_field("um", "radial drop of a ball into the groove recess")
    edge_angle_deg: float = output_field("degree", "edge contact half-angle phi")
    edge_force_N: Any = output_field(
        "N", "largest side-edge contact force in the groove", ("side",)
    )
    end_edge_load_entry_N: float = output_field(
        "N", "quasi-static load over the groove entry end edge"
    )
    end_edge_load_exit_N: float = output_field(
        "N", "quasi-static load over the groove exit end edge"
    )
    impact_force_entry_N: float = output_field(
        "N", "peak impact force on each side edge as the ball lands after the groove entry"
    )
    impact_force_exit_N: float = output_field(
        "N", "peak impact force on the exit end fillet as the ball climbs out of the groove"
    )
    impact_speed_entry_m_s: float = output_field(
        "m s-1", "normal speed of the ball landing on the side edges after the groove entry"
    )
    impact_speed_exit_m_s: float = output_field(
        "m s-1", "normal speed of the ball striking the exit end fillet"
    )
    impact_p0_entry_GPa: float = output_field(
        "GPa", "carried peak pressure of the landing impact after the groove entry"
    )
    impact_p0_exit_GPa: float = output_field(
        "GPa", "carried peak pressure of the impact at the groove exit"
    )
    restitution_entry: float = output_field(
        "1", "coefficient of restitution of the landing after the groove entry (Thornton)"
    )
    restitution_exit: float = output_field(
        "1", "coefficient of restitution of the impact at the groove exit (Thornton)"
    )
    impact_work_entry_uJ: float = output_field(
        "uJ", "first-pass plastic work of the landing after the groove entry"
    )
    impact_work_exit_uJ: float = output_field(
        "uJ", "first-pass plastic work of the impact at the groove exit"
    )
    entry_landing_mm: float = output_field(
        "mm", "distance from the entry fillet's centre at which the ball lands on the side edges"
    )
    groove_clearance_margin_um: float = output_field(
        "um", "groove drop minus the largest approach of a ball in the groove (> 0: unloaded)"
    )
    ball_unloaded_in_groove: bool = output_field(
        "1", "ball carries no radial load anywhere inside the groove", dtype="bool"
    )
    # the worn geometry at the end of the run (docs/model.md 17.3; with geometry_evolution
    # false, the new groove's)
    edge_recession_mm: Any = output_field(
        "mm", "distance the worn end edge has receded into the ring", ("end",)
    )
    edge_radius_final_mm: Any = output_field(
        "mm", "equivalent radius of the end edge's sharpest contact at the end of the run", ("end",)
    )
    edge_plastic_depth_um: Any = output_field(
        "um", "deepest plastic run-in of the end edge (flow, no mass lost)", ("end",)
    )
    edge_lip_volume_mm3: Any = output_field(
        "mm3", "volume the end edge's run-in pushed into a lip", ("end",)
    )
    groove_drop_final_um: float = output_field(
        "um", "radial drop of a ball into the groove at the end of the run (side edges worn)"
    )
    unloading_margin_final_um: float = output_field(
        "um", "unloading margin of the groove ball at the end of the run (< 0: loaded)"
    )
    groove_life_h: float = output_field(
        "h", "first time the groove stopped unloading its ball (the duration if it never did)"
    )
    groove_loaded_h: float = output_field("h", "time the groove ball spent loaded in the run")
    # optional profiles around the raceway
    contact_load_N: Any = output_field("N", "outer contact load around the raceway", ("psi_deg",))
    contact_a_mm: Any = output_field(
        "mm", "contact semi-major axis around the raceway", ("psi_deg",)
    )
    contact_b_mm: Any = output_field(
        "mm", "contact semi-minor axis around the raceway", ("psi_deg",)
    )
    contact_p0_GPa: Any = output_field(
        "GPa", "Hertz peak pressure around the raceway", ("psi_deg",)
    )
    # uncertainty bands of the wear outputs (BAND_OUTPUTS), only with uncertainty_samples > 0
    wear_mass_mg_band: Any = _band_field(wear_mass_mg)
    wear_mass_raceway_mg_band: Any = _band_field(wear_mass_raceway_mg)
    wear_mass_groove_mg_band: Any = _band_field(wear_mass_groove_mg)
    wear_mass_entry_mg_band: Any = _band_field(wear_mass_entry_mg)
    wear_mass_exit_mg_band: Any = _band_field(wear_mass_exit_mg)
    wear_mass_impact_mg_band: Any = _band_field(wear_mass_impact_mg)
    wear_mass_side_mg_band: Any = _band_field(wear_mass_side_mg)
    wear_rate_band: Any = _band_field(wear_rate)
    wear_depth_mm_band: Any = _band_field(wear_depth_mm)
    wear_depth_mean_um_band: Any = _band_field(wear_depth_mean_um)
    #: not an output: each BAND_OUTPUTS output's value for each of the K parameter draws, (K,)
    #: or (K, 2) for the side edges, for statistics of sums over points (the optimiser's
    #: ``statistic``); None without uncertainty_samples
    draws: Any = field(default=None, repr=False, compare=False)
    #: not an output: the worn geometry of a marched run (docs/model.md 17) for ``groovewear
    #: evaluate --plot``: per end edge the profile (x [mm], the new and the worn surface [um])
    #: and the wear mass against time; None without geometry_evolution
    worn_geometry: Any = field(default=None, repr=False, compare=False)

    @classmethod
    def failed(cls, status: str, message: str, layers: int, profiles: bool = False) -> WearResult:
        """A result with every output missing (NaN), for an infeasible or failed point."""
        sizes = {"layer": layers, "side": len(SIDES), "psi_deg": PSI_DEG.size, "end": len(ENDS)}
        return cls(status=status, message=message, **missing_arrays(cls, sizes, profiles))

    def to_dict(self, profiles: bool | None = None) -> dict[str, Any]:
        """Outputs by name (status and message included); profiles left out when absent, and
        the uncertainty bands (``<name>_band``, over :data:`QUANTILES`) when absent."""
        out: dict[str, Any] = {"status": self.status, "message": self.message}
        for spec in output_specs(profiles=True, bands=True):
            value = getattr(self, spec.name)
            if spec.profile and (value is None or profiles is False):
                continue
            if spec.band and value is None:
                continue
            out[spec.name] = value
        return out


def rescaled_bands(result: WearResult, values: dict) -> dict:
    """The uncertainty bands and draws of ``result`` (docs/model.md 13) moved to the central
    values ``values`` of its :data:`BAND_OUTPUTS`: each band and draw times value / result's value
    (element by element; 0 where the result's value is 0). With the march of docs/model.md 17
    the draws are the fixed geometry's: this keeps their relative spread about the march's
    values (17.3). Empty when ``result`` has no bands."""
    if result.draws is None:
        return {}
    out: dict = {}
    draws = {}
    for name in BAND_OUTPUTS:
        old = np.asarray(getattr(result, name), float)
        new = np.asarray(values.get(name, old), float)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(old != 0.0, new / old, 0.0)
        out[f"{name}_band"] = np.asarray(getattr(result, f"{name}_band"), float) * ratio[..., None]
        draws[name] = np.asarray(result.draws[name], float) * ratio
    out["draws"] = draws
    return out


def missing_arrays(result_type: type, sizes: dict[str, int], profiles: bool = True) -> dict:
    """NaN arrays for every output of ``result_type`` with a dimension, sized by ``sizes``
    (scalars keep their NaN defaults): the outputs of an infeasible or failed point."""
    return {
        spec.name: np.full(tuple(sizes[d] for d in spec.dims), np.nan)
        for spec in output_specs(profiles=profiles, result_type=result_type)
        if spec.dims
    }


def output_specs(
    profiles: bool = True, result_type: type = WearResult, bands: bool = False
) -> list[OutputSpec]:
    """Units, long names, dims and dtype of every output field of ``result_type`` (a dataclass
    whose outputs are declared with :func:`output_field`), in declaration order; the profiles
    (over ``psi_deg``) only with ``profiles``, the uncertainty bands (over ``quantile``) only
    with ``bands``."""
    specs = []
    for f in fields(result_type):
        if "units" not in f.metadata:
            continue
        if not profiles and tuple(f.metadata["dims"]) == ("psi_deg",):
            continue
        if not bands and "quantile" in f.metadata["dims"]:
            continue
        specs.append(
            OutputSpec(
                f.name,
                f.metadata["units"],
                f.metadata["long_name"],
                f.metadata["dims"],
                f.metadata["dtype"],
            )
        )
    return specs
