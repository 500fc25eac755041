"""Bond strength, the cycle threshold and the ring's hardness in the damage laws (docs/model.md
sections 10, 11 and 16.4).

Paper A's bond force Fn_h = kn_h delta_p^(3/2) with kn_h = 3 V E / (4 l0^2 (1 - 2 nu)) (A(10),
A(12)) is dimensionally inconsistent (N/m times m^(3/2)); its reported 36.8858 N at d = 0.1 mm
is reproduced by no unit choice we tried. The model therefore takes the strength as a parameter
(mode "strength_N") scaled with (d / d_ref)^2, and offers the paper's expression evaluated in SI
as mode "paper_eq12" (docs/model.md 10, deviation 5 of section 14).

The laws are calibrated on paper A's 45 steel rings (HV_ref = 200). The ring's hardness scales
the bond strength as a fatigue strength, F_b = F_b,ref (HV + 120) / (HV_ref + 120) (Murakami's
sigma_w = 1.43 (HV + 120)), and the impact coefficient as an erosion / Archard energy
coefficient, b = b_ref H_ref / H (docs/model.md 16.4, deviation 7 of section 14): an assumption,
exactly 1 for the calibration material.
"""

from __future__ import annotations

import math

import numpy as np

from groovewear.model.constants import D_REF, HV_REF
from groovewear.model.lattice import HcpGeometry
from groovewear.model.parameters import Material, Numerics

#: Murakami's offset of the fatigue limit over the Vickers hardness, sigma_w = 1.43 (HV + 120)
#: [MPa, HV in kgf/mm^2] (Murakami, Metal Fatigue, 2002, for a given defect size): the bond
#: strength's hardness scaling (docs/model.md 16.4) [HV].
FATIGUE_HV_OFFSET: float = 120.0


def bond_strength_factor(ring: Material) -> float:
    """F_b / F_b,ref = (HV + 120) / (HV_ref + 120) of the ring (docs/model.md 16.4): a bond's
    strength is a fatigue strength, which grows with hardness with an offset (Murakami); exactly
    1 for the calibration material, 45 steel at HV_ref = 200 [-]."""
    return (ring.hardness_HV + FATIGUE_HV_OFFSET) / (HV_REF + FATIGUE_HV_OFFSET)


def impact_coefficient_factor(ring: Material) -> float:
    """b / b_ref = H_ref / H of the ring (docs/model.md 16.4): the volume removed per joule of
    impact energy falls as the hardness rises (erosion, Hutchings; the energy form of Archard's
    law); exactly 1 for the calibration material, 45 steel at HV_ref = 200 [-]."""
    return HV_REF / ring.hardness_HV


def paper_eq12_strength(d: float, ring: Material) -> float:
    """A(10), A(12) evaluated in SI: kn_h delta_p^(3/2) with V = V_c = d^3/sqrt(2), l0 = d and
    delta_p = d/2 [N] (dimensionally inconsistent; for reference only)."""
    V = HcpGeometry(d).cell_volume
    kn_h = 3.0 * V * ring.E / (4.0 * d**2 * (1.0 - 2.0 * ring.nu))  # A(10)
    return kn_h * (d / 2.0) ** 1.5  # A(12)


def bond_strength(numerics: Numerics, ring: Material) -> float:
    """Initial bond strength F_b of the ring [N] for the configured mode (docs/model.md 10,
    16.4).

    "strength_N": F_b = F_b,ref (HV + 120) / (HV_ref + 120) (d / d_ref)^2, with F_b,ref =
    ``numerics.bond_strength`` the bond of the calibration material (45 steel) at d_ref.
    "paper_eq12": paper A's expression as written, whose only material dependence is its own
    (E and nu); not scaled by hardness.
    """
    d = numerics.particle_diameter
    if numerics.bond_strength_mode == "paper_eq12":
        return paper_eq12_strength(d, ring)
    # the equivalent bond stress F_b / d^2 stays fixed when the lattice is refined
    return numerics.bond_strength * bond_strength_factor(ring) * (d / D_REF) ** 2


def fatigue_threshold(
    F_b: float, cycles: np.ndarray | float, n0: float, exponent: float
) -> np.ndarray:
    """F_th(N) = F_b max(1, N / N_0)^(-1 / k_b) [N] (docs/model.md 11.3).

    ``exponent`` = inf gives paper A's static criterion F_th = F_b.
    """
    N = np.asanyarray(cycles, dtype=float)
    if math.isinf(exponent):
        return np.full_like(N, F_b)
    return F_b * np.maximum(1.0, N / n0) ** (-1.0 / exponent)
