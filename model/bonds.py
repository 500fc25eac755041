"""Bond strength and the cycle threshold (docs/model.md sections 10 and 11).

Paper A's bond force Fn_h = kn_h delta_p^(3/2) with kn_h = 3 V E / (4 l0^2 (1 - 2 nu)) (A(10),
A(12)) is dimensionally inconsistent (N/m times m^(3/2)); its reported 36.8858 N at d = 0.1 mm
is reproduced by no unit choice we tried. The model therefore takes the strength as a parameter
(mode "strength_N") scaled with (d / d_ref)^2, and offers the paper's expression evaluated in SI
as mode "paper_eq12" (docs/model.md 10, deviation 5 of section 14).
"""

from __future__ import annotations

import math

import numpy as np
from groovewear.model.constants import D_REF
from groovewear.model.lattice import HcpGeometry
from groovewear.model.parameters import Material, Numerics


def paper_eq12_strength(d: float, ring: Material) -> float:
    """A(10), A(12) evaluated in SI: kn_h delta_p^(3/2) with V = V_c = d^3/sqrt(2), l0 = d and
    delta_p = d/2 [N] (dimensionally inconsistent; for reference only)."""
    V = HcpGeometry(d).cell_volume
    kn_h = 3.0 * V * ring.E / (4.0 * d**2 * (1.0 - 2.0 * ring.nu))  # A(10)
    return kn_h * (d / 2.0) ** 1.5  # A(12)


def bond_strength(numerics: Numerics, ring: Material) -> float:
    """Initial bond strength F_b [N] for the configured mode (docs/model.md 10)."""
    d = numerics.particle_diameter
    if numerics.bond_strength_mode == "paper_eq12":
        return paper_eq12_strength(d, ring)
    # the equivalent bond stress F_b / d^2 stays fixed when the lattice is refined
    return numerics.bond_strength * (d / D_REF) ** 2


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
