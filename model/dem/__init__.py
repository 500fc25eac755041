"""Paper B's groove-edge DEM (docs/dem.md): a bonded-particle simulation of one ball pass.

``evaluate_dem(params) -> DemResult`` is the evaluator of ``[model] fidelity = "dem"``.
"""

from groovewear.model.dem.outputs import DemResult
from groovewear.model.dem.parameters import DemParams, reduced
from groovewear.model.dem.simulate import evaluate_dem

__all__ = ["DemParams", "DemResult", "evaluate_dem", "reduced"]
