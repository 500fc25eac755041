"""Physical constants and paper A's reference values, each defined here once (docs/model.md
sections 1, 2, 10 and 16); every other module imports them from here.

The module imports nothing of the model, so that any module (the parameters and the parameter
sets included) can use it without an import cycle.
"""

from __future__ import annotations

#: Standard gravity g [m/s^2]: the balls' weight G = m_b g (docs/model.md 2) and the entry
#: impact's acceleration a_c (docs/model.md 6).
GRAVITY: float = 9.80665

#: Paper A's particle diameter d, the default lattice spacing and the reference diameter d_ref
#: of the bond strength (docs/model.md 1, 10) [m].
D_REF: float = 0.1e-3

#: Paper A's bond strength F_b at d = d_ref [N]: the default of mode "strength_N", held fixed by
#: every calibration (docs/model.md 10, 13).
BOND_STRENGTH_REF: float = 36.8858

#: Vickers hardness number -> hardness [Pa]: H = 9.807e6 HV (1 kgf/mm^2 = 9.80665 N/mm^2,
#: rounded as in docs/model.md 16.1).
HV_TO_PA: float = 9.807e6

#: Vickers hardness of the calibration material, paper A's 45 steel rings [HV] (a handbook
#: value for normalised medium-carbon steel, not measured on paper A's specimens): the
#: reference of the damage laws' hardness scaling (docs/model.md 16.1, 16.4).
HV_REF: float = 200.0

__all__ = ["BOND_STRENGTH_REF", "D_REF", "GRAVITY", "HV_REF", "HV_TO_PA"]
