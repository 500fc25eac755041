"""The model's outputs at fixed points equal those saved before the speed work (issue 7).

tests/data/reference_outputs.json was written by benchmarks/make_reference.py from the model as it
was before any optimisation (the commit is recorded in the file); an optimisation must not change
any output by more than 1e-9 relative.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from groovewear.model import Params, evaluate
from groovewear.model.parameters import MATERIALS

# the reference predates the damage laws: it is the "threshold" law's (docs/model.md 11.3)
THRESHOLD = Params(ring=MATERIALS["steel-45"]).with_(numerics={"damage_law": "threshold"})
REFERENCE = json.loads((Path(__file__).parent / "data" / "reference_outputs.json").read_text())


def _decode(value):
    if isinstance(value, str) and value in ("inf", "-inf", "nan"):
        return float(value)
    if isinstance(value, dict):
        return {k: _decode(v) for k, v in value.items()}
    return value


@pytest.mark.parametrize("record", REFERENCE["points"], ids=lambda r: json.dumps(r["changes"]))
def test_outputs_equal_the_saved_reference(record: dict) -> None:
    params = THRESHOLD.with_(**_decode(record["changes"]))
    out = evaluate(params).to_dict()
    assert set(record["outputs"]) <= set(out)  # outputs added since are not in the file
    for name, expected in record["outputs"].items():
        got = out[name]
        if isinstance(expected, str):
            assert got == expected or str(got) == expected, name
            continue
        np.testing.assert_allclose(
            np.asarray(got, dtype=float),
            np.asarray(_decode(expected), dtype=float),
            rtol=1e-9,
            atol=1e-12,
            err_msg=name,
        )
