"""groovewear's wear model (MODEL.md): pure, vectorised numpy/scipy functions in SI units."""

from model.outputs import WearResult, output_specs
from model.parameters import MATERIALS, Bearing, Groove, Material, Numerics, Operating, Params
from model.wear import ForceField, evaluate, evaluate_batch, force_field

__all__ = [
    "MATERIALS",
    "Bearing",
    "ForceField",
    "Groove",
    "Material",
    "Numerics",
    "Operating",
    "Params",
    "WearResult",
    "evaluate",
    "evaluate_batch",
    "force_field",
    "output_specs",
]
