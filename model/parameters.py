"""Model inputs: bearing, materials, groove, operating point and numerics, in SI units.

Every structure is an immutable dataclass; ``model.evaluate`` takes a :class:`Params`.
The defaults are the papers' bearing and test point (docs/model.md section 1):

.. [A] "Characterization of Bond Fracture in Discrete Groove Wear of Cageless Ball Bearings"
   (paper A): groove defaults, 45 steel test rings, particle size, bond strength.
.. [B] Zhou, Zhang, Zhao, Wang (2023). "Characterization of Microscopic Damage Evolution of
   Functional Groove in Cageless Bearings". Machines 11(5), 506. doi:10.3390/machines11050506
   (paper B): bearing geometry (Table 1) and materials (Table 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Literal

from groovewear.model import laws
from groovewear.model.constants import D_REF, GRAVITY, HV_REF, HV_TO_PA
from groovewear.model.parameter_sets import PAPER_A_FATIGUE

if TYPE_CHECKING:
    from groovewear.model.dem.parameters import DemParams

__all__ = [
    "GRAVITY",
    "MATERIALS",
    "RESTITUTION_BALL",
    "RESTITUTION_CUSTOM",
    "RESTITUTION_RING",
    "Bearing",
    "Groove",
    "Material",
    "Numerics",
    "Operating",
    "Params",
]

#: Coefficients of restitution of paper B, Table 2 ("collision recovery factor"): bearing-steel
#: rings 0.56, Si3N4 balls 0.45. Only the DEM uses them (docs/dem.md); the analytic model does
#: not.
RESTITUTION_RING: float = 0.56
RESTITUTION_BALL: float = 0.45
#: Restitution of a material given by its constants alone (a config's ``[materials] ring = {E_GPa
#: = ..., nu = ...}`` table without ``restitution``): 0.5, a round value between paper B's two,
#: from no source; kept so that such configs run as before.
RESTITUTION_CUSTOM: float = 0.5


@dataclass(frozen=True)
class Material:
    """An isotropic elastic material with a hardness (docs/model.md 1, 16.1).

    Attributes
    ----------
    name : str
    E : float
        Young's modulus [Pa].
    nu : float
        Poisson's ratio [-].
    density : float
        Density [kg/m^3].
    restitution : float
        Coefficient of restitution used by the DEM [-] (default: paper B's ring,
        :data:`RESTITUTION_RING`).
    hardness_HV : float
        Vickers hardness HV [HV] (docs/model.md 16.1). It limits the ring's contact pressures
        (16.2, 16.3) and scales the damage laws' bond strength and impact coefficient (16.4).
        The presets carry typical handbook values, not measured on the papers' specimens.
        Default: the calibration material's 200 HV (``constants.HV_REF``, paper A's 45 steel),
        so that a material built in code without it keeps the calibrated laws unscaled; a
        config's custom ring table must give it (``materials.ring.hardness_HV``). ``math.inf``:
        a material that does not flow (a config's custom ball without ``hardness_HV``).
    """

    name: str
    E: float
    nu: float
    density: float
    restitution: float = RESTITUTION_RING
    hardness_HV: float = HV_REF

    @property
    def hardness(self) -> float:
        """Vickers hardness H = 9.807e6 HV [Pa] (docs/model.md 16.1)."""
        return HV_TO_PA * self.hardness_HV


#: Material presets with their sources (docs/model.md section 1).
#: The hardnesses are typical handbook values (docs/model.md 16.1), not measured on the papers'
#: specimens: neither paper gives one.
MATERIALS: dict[str, Material] = {
    # paper B, Table 2: GCr15 bearing steel rings; 750 HV: through-hardened high-carbon
    # chromium steel (GCr15 / 100Cr6 / 52100, 60-64 HRC), handbook value
    "bearing-steel": Material(
        "bearing-steel",
        E=207e9,
        nu=0.30,
        density=7810.0,
        restitution=RESTITUTION_RING,
        hardness_HV=750.0,
    ),
    # paper A: 45 steel test rings (paper A gives no restitution: paper B's ring value);
    # 200 HV: normalised medium-carbon steel, handbook value; the calibration material
    "steel-45": Material(
        "steel-45",
        E=209e9,
        nu=0.269,
        density=7850.0,
        restitution=RESTITUTION_RING,
        hardness_HV=HV_REF,
    ),
    # paper B, Table 2: silicon nitride balls; 1500 HV, handbook value (treated as elastic:
    # it does not flow in these contacts)
    "si3n4": Material(
        "si3n4",
        E=310e9,
        nu=0.29,
        density=3120.0,
        restitution=RESTITUTION_BALL,
        hardness_HV=1500.0,
    ),
}


@dataclass(frozen=True)
class Bearing:
    """Bearing geometry (paper B, Table 1).

    Attributes
    ----------
    pitch_diameter : float
        dm [m].
    ball_diameter : float
        Dw [m].
    balls : int
        Z [-].
    outer_curvature : float
        Outer raceway groove curvature radius ro [m].
    inner_curvature : float
        Inner raceway groove curvature radius ri [m].
    contact_angle : float
        Nominal contact angle alpha [rad].
    clearance : float
        Radial clearance Pd [m].
    outer_ring_mass : float
        Mass of the outer ring, the reference of paper A's wear rate [kg].
    """

    pitch_diameter: float = 42.5e-3
    ball_diameter: float = 6.35e-3
    balls: int = 14
    outer_curvature: float = 3.38e-3
    inner_curvature: float = 3.38e-3
    contact_angle: float = math.radians(15.0)
    clearance: float = 0.0
    outer_ring_mass: float = 97.66e-3


@dataclass(frozen=True)
class Groove:
    """Discrete groove geometry (paper A defaults, docs/model.md section 1).

    Attributes
    ----------
    span : float
        Circumferential span angle theta [rad].
    center : float
        Azimuth of the groove centre psi_g from the load line [rad].
    width : float
        Axial width of the recess at the raceway surface w [m].
    edge_radius : float
        Edge fillet radius r_e [m].
    depth : float
        Recess depth h_g [m].
    slip : float
        Orbital slip s_g of a ball in the groove [-].
    """

    span: float = math.radians(24.0)
    center: float = 0.0
    width: float = 3.0e-3
    edge_radius: float = 0.2e-3
    depth: float = 0.5e-3
    slip: float = 0.0


@dataclass(frozen=True)
class Operating:
    """Operating point (outer ring fixed, gravity along the load line).

    Attributes
    ----------
    speed : float
        Inner ring speed n_i [rpm].
    radial_load : float
        Radial load Fr [N].
    duration : float
        Running time t [s].
    """

    speed: float = 6000.0
    radial_load: float = 2000.0
    duration: float = 3.0 * 3600.0


BondStrengthMode = Literal["strength_N", "paper_eq12"]
#: a registered damage law's name (``model.laws.names()``; the config checks it)
DamageLaw = str
FluctuationKind = Literal["normal", "uniform"]


@dataclass(frozen=True)
class Numerics:
    """Lattice and model-form parameters.

    Attributes
    ----------
    particle_diameter : float
        d [m] (paper A: 0.1 mm).
    layers : int
        Lattice depth M [-].
    cage_steps : int
        Cage angle steps over one ball pitch [-].
    position_substeps : int
        Ball positions per particle spacing along the rolling direction (step d / n) [-].
    fluctuation_sigma : float
        Standard deviation (normal) or half-width (uniform) of the transfer fluctuation eps [-].
    fluctuation_kind : str
        "normal" or "uniform".
    samples : int
        Independent fluctuation realisations; outputs are their mean [-].
    seed : int
        Seed of the fluctuation generator.
    bond_strength_mode : str
        "strength_N" (a given strength scaled with (d/d_ref)^2) or "paper_eq12".
    bond_strength : float
        F_b at d_ref = 0.1 mm [N] (mode "strength_N"; default paper A's 36.8858 N,
        ``constants.BOND_STRENGTH_REF``).
    fatigue_n0 : float
        N_0: passes before the bond strength starts to fall [-] (default: fitted to paper A's
        tests, :data:`model.parameter_sets.PAPER_A_FATIGUE`).
    fatigue_exponent : float
        k_b: fatigue exponent; infinity gives paper A's static criterion [-] (default: fitted).
    damage_law : str
        "rate-impact" (default), "weibull" or "threshold" (docs/model.md 11); the fatigue
        parameters above belong to "threshold".
    rate_coefficient : float
        a: expected layers removed per pass at F1 = F_b, law "rate-impact" [1/pass].
    rate_exponent : float
        m: Basquin exponent of the surface force, law "rate-impact" [-].
    impact_coefficient : float or None
        b: particles removed per joule of impact energy, laws "rate-impact" and "weibull"
        [1/J]; None: the chosen law's calibrated value.
    weibull_n0 : float
        N_0: characteristic life at F1 = F_b, law "weibull" [passes].
    weibull_beta : float
        beta: Weibull shape of a particle's life, law "weibull" [-].
    weibull_exponent : float
        m_w: force exponent of the life, law "weibull" [-].
    profiles : bool
        Return the load profile around the raceway.
    uncertainty_samples : int
        K: parameter sets of the damage law drawn from the calibration's distribution; every
        wear output gains its 5 %, 50 % and 95 % values over them (0: none, docs/model.md 13) [-].
    uncertainty_seed : int
        Seed of the K draws (the same draws for every point with the same law and values).
    covariance : tuple of tuples or None
        Covariance of the law's parameters in its fit coordinates
        (``model.laws.Law.coordinates``); None: the shipped fit's (``model.laws.Law.covariance``).
    covariance_dof : int or None
        Degrees of freedom of the fit's residual variance (n tests - fitted parameters), of the
        multivariate t the draws come from; None: the shipped fit's.
    geometry_evolution : bool
        March the worn geometry over the run (docs/model.md 17, ``model.evolution``); False:
        the groove's shape held for the whole duration (sections 5 to 12).
    """

    particle_diameter: float = D_REF
    layers: int = 12
    cage_steps: int = 36
    position_substeps: int = 4
    fluctuation_sigma: float = 0.0
    fluctuation_kind: FluctuationKind = "normal"
    samples: int = 1
    seed: int = 0
    bond_strength_mode: BondStrengthMode = "strength_N"
    bond_strength: float = float(PAPER_A_FATIGUE["bond_strength_N"])
    # the damage laws' parameters: their shipped values (model.laws, the parameter sets)
    fatigue_n0: float = laws.default("fatigue_n0")
    fatigue_exponent: float = laws.default("fatigue_exponent")
    damage_law: DamageLaw = laws.DEFAULT_LAW
    rate_coefficient: float = laws.default("rate_coefficient")
    rate_exponent: float = laws.default("rate_exponent")
    impact_coefficient: float | None = None
    weibull_n0: float = laws.default("weibull_n0")
    weibull_beta: float = laws.default("weibull_beta")
    weibull_exponent: float = laws.default("weibull_exponent")
    profiles: bool = False
    uncertainty_samples: int = 0
    uncertainty_seed: int = 0
    covariance: tuple[tuple[float, ...], ...] | None = None
    covariance_dof: int | None = None
    geometry_evolution: bool = False  # docs/model.md 17

    @property
    def impact_coefficient_used(self) -> float:
        """b of the chosen law: the given value, else the law's calibrated one [1/J]."""
        if self.impact_coefficient is not None:
            return self.impact_coefficient
        return laws.impact_default(self.damage_law)


@dataclass(frozen=True)
class Params:
    """All inputs of one model evaluation, SI units."""

    bearing: Bearing = field(default_factory=Bearing)
    ring: Material = field(default_factory=lambda: MATERIALS["bearing-steel"])
    ball: Material = field(default_factory=lambda: MATERIALS["si3n4"])
    groove: Groove = field(default_factory=Groove)
    operating: Operating = field(default_factory=Operating)
    numerics: Numerics = field(default_factory=Numerics)
    dem: DemParams | None = None  # paper B's DEM (docs/dem.md); None: its defaults

    def with_(self, **tables: dict) -> Params:
        """Copy with fields of the named sub-structures replaced, e.g.
        ``p.with_(operating={"speed": 3000.0})``."""
        changes = {name: replace(getattr(self, name), **values) for name, values in tables.items()}
        return replace(self, **changes)
