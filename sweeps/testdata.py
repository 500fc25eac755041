"""Wear-test data: reading a test CSV, paper A's test design, and the tests' parameters.

The test CSV has the columns of paper A's tests (shipped as ``groovewear/model/data/
paper_a_tests.csv``): test_piece, radial_load_N, speed_rpm, duration_h, wear_mg (required) and
mass_before_g (optional, for the wear rate). Used by ``groovewear calibrate`` and ``groovewear
validate`` (docs/model.md 13).
"""

from __future__ import annotations

import csv
import io
import math
from importlib import resources
from pathlib import Path

from groovewear.model import laws
from groovewear.model.calibration import WearTest
from groovewear.model.parameters import Params
from groovewear.sweeps.config import load_config, params_from_raw
from groovewear.sweeps.errors import ConfigError, existing_file

__all__ = [
    "PAPER_A_DESIGN",
    "REQUIRED_COLUMNS",
    "check_enough_tests",
    "default_data",
    "read_tests",
    "test_design",
]

REQUIRED_COLUMNS = ("test_piece", "radial_load_N", "speed_rpm", "duration_h", "wear_mg")
#: (above, at most) for each number of a test CSV: the ranges of the config's keys
DATA_RANGES: dict[str, tuple[float, float]] = {
    "radial_load_N": (0.0, 1.0e6),
    "speed_rpm": (0.0, 1.0e5),
    "duration_h": (0.0, 1.0e6),
    "wear_mg": (0.0, 1.0e9),
    "mass_before_g": (0.0, 1.0e9),
}
#: paper A's tests are run on 45 steel rings
PAPER_A_DESIGN = {"materials": {"ring": "steel-45"}}


def default_data() -> Path:
    """Paper A's tests (Tables 1 and 3), shipped with the package."""
    return Path(str(resources.files("groovewear.model") / "data" / "paper_a_tests.csv"))


def read_tests(path: str | Path) -> list[WearTest]:
    """Read a wear-test CSV; bad files raise ConfigError naming the row and column."""
    p = existing_file(path, "test data file")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{p}: not UTF-8 text (byte {exc.start}); save the CSV as UTF-8"
        ) from None
    with io.StringIO(text, newline="") as fh:
        reader = csv.DictReader(fh)
        columns = reader.fieldnames or []
        missing = [c for c in REQUIRED_COLUMNS if c not in columns]
        if missing:
            raise ConfigError(
                f"{p}: missing column(s) {', '.join(missing)}; required: {', '.join(REQUIRED_COLUMNS)}"
            )
        tests = []
        for line, row in enumerate(reader, start=2):
            values = {}
            for col in (*REQUIRED_COLUMNS[1:], "mass_before_g"):
                text = (row.get(col) or "").strip()
                if col == "mass_before_g" and not text:
                    values[col] = math.nan
                    continue
                try:
                    values[col] = float(text)
                except ValueError:
                    raise ConfigError(
                        f"{p}: line {line}, column {col}: not a number ({text!r})"
                    ) from None
                low, high = DATA_RANGES[col]
                if not (math.isfinite(values[col]) and low < values[col] <= high):
                    raise ConfigError(
                        f"{p}: line {line}, column {col} = {text}: must be a finite number "
                        f"above {low:g} and at most {high:g}"
                    )
            tests.append(
                WearTest(
                    name=row["test_piece"],
                    radial_load=values["radial_load_N"],
                    speed=values["speed_rpm"],
                    duration=values["duration_h"] * 3600.0,
                    wear_mass=values["wear_mg"] * 1e-6,
                    ring_mass=values["mass_before_g"] * 1e-3,
                )
            )
    if len(tests) < 2:
        raise ConfigError(f"{p}: need at least 2 tests to fit 2 parameters, got {len(tests)}")
    return tests


def check_enough_tests(tests: list[WearTest], law: str, data: Path) -> None:
    """A fit needs more tests than parameters (and one more for leave-one-out)."""
    spec = laws.get(law)
    # keys only tests at several durations identify are held (model.calibration.fit_law)
    n_free = (
        len(spec.keys)
        - len(spec.held)
        - (len(spec.needs_durations) if len({t.duration for t in tests}) == 1 else 0)
    )
    if len(tests) <= n_free:
        raise ConfigError(
            f"{data}: the {law} law fits {n_free} parameters: it needs at least {n_free + 1} "
            f"tests, got {len(tests)}"
        )


def test_design(config: str | None, overrides: list[str], law: str | None) -> Params:
    """The tests' design and numerics: ``config`` and its ``overrides`` (default: paper A's
    bearing with 45 steel rings), with ``law`` (when given) as the damage law."""
    raw = load_config(config, overrides)
    if not config:
        raw = {**PAPER_A_DESIGN, **raw}
    if law:
        raw = {**raw, "model": {**raw.get("model", {}), "damage_law": law}}
    return params_from_raw(raw, config or "<paper A tests>")
