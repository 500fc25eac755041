"""Write tests/data/reference_outputs.json: model outputs at a fixed set of points.

Run before a change that must not alter results (speed work, refactors); the test
tests/test_model_reference.py compares the current model against the file within 1e-9 relative.

    python benchmarks/make_reference.py
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np

from groovewear.model import Params, evaluate
from groovewear.model.parameters import MATERIALS

# the reference points are those of the "threshold" law (docs/model.md 11.3), whose outputs
# predate the other damage laws
THRESHOLD = Params(ring=MATERIALS["steel-45"]).with_(numerics={"damage_law": "threshold"})

POINTS: list[dict] = [
    {},
    {"operating": {"speed": 3000.0}},
    {"operating": {"radial_load": 3000.0, "speed": 4000.0}},
    {"operating": {"duration": 600.0}},
    {"groove": {"span": math.radians(36.0)}},
    {"groove": {"width": 2.0e-3, "edge_radius": 0.5e-3}},
    {"groove": {"center": math.radians(10.0)}},
    {"bearing": {"contact_angle": 0.0}},
    {"bearing": {"clearance": 10e-6}},
    {"numerics": {"fatigue_exponent": math.inf}},
    {"numerics": {"fatigue_exponent": 3.0, "fatigue_n0": 1e3}},
    {"numerics": {"layers": 6, "cage_steps": 12}},
    {
        "numerics": {
            "fluctuation_sigma": 0.05,
            "samples": 3,
            "seed": 7,
            "layers": 8,
            "cage_steps": 12,
        }
    },
    {"numerics": {"profiles": True, "cage_steps": 12}},
]


def encode(value):
    if isinstance(value, np.ndarray):
        return [encode(v) for v in value.tolist()]
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    return value


def main() -> None:
    commit = subprocess.run(
        ["git", "rev-parse", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    records = []
    for changes in POINTS:
        params = THRESHOLD.with_(**changes)
        out = evaluate(params).to_dict()
        records.append(
            {"changes": encode(changes), "outputs": {k: encode(v) for k, v in out.items()}}
        )
    path = Path(__file__).resolve().parents[1] / "tests" / "data" / "reference_outputs.json"
    path.write_text(json.dumps({"commit": commit, "points": records}, indent=1))
    print(f"wrote {len(records)} points to {path} (model at {commit[:10]})")


if __name__ == "__main__":
    main()
