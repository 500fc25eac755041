"""Property tests (hypothesis) of the model: invariants that hold for all inputs in range.

Each model evaluation costs 0.03-0.3 s, so the whole-model properties run few examples with
reduced numerics (fewer layers and cage steps); the component properties run more.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import entry_approach
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.special import ellipe, ellipk

from groovewear.model import evaluate, force_field
from groovewear.model.groove import edge_forces
from groovewear.model.hertz import contact_shape
from groovewear.model.lattice import Patch, Transfer, bonds_touching
from groovewear.model.parameters import MATERIALS, Params

FAST = {"layers": 6, "cage_steps": 6}
MODEL_SETTINGS = settings(
    max_examples=15, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
COMPONENT_SETTINGS = settings(max_examples=40, deadline=None, derandomize=True)

# the papers' ranges (docs/model.md 1): speed 3000..6000 rpm, load 1000..3000 N, a few hours
speeds = st.floats(3000.0, 6000.0)
loads = st.floats(1000.0, 3000.0)
hours = st.floats(0.0, 10.0)
designs = st.fixed_dictionaries(
    {
        "span": st.floats(math.radians(12.0), math.radians(40.0)),
        "width": st.floats(2.0e-3, 4.5e-3),
        "edge_radius": st.floats(0.1e-3, 0.5e-3),
    }
)


def _point(design: dict, speed: float, load: float, duration_h: float = 3.0, **numerics) -> Params:
    return Params().with_(
        groove=design,
        operating={"speed": speed, "radial_load": load, "duration": duration_h * 3600.0},
        numerics={**FAST, **numerics},
    )


def _wear(p: Params) -> float:
    result = evaluate(p)
    assert result.status == "ok", result.message
    assert result.wear_mass_mg >= 0.0
    return result.wear_mass_mg


@MODEL_SETTINGS
@given(design=designs, speed=speeds, load=loads, durations=st.lists(hours, min_size=2, max_size=6))
def test_wear_is_never_negative_and_never_falls_with_duration(design, speed, load, durations):
    field = force_field(_point(design, speed, load))
    wear = [field.wear(h * 3600.0).wear_mass_mg for h in sorted(durations)]
    assert all(w >= 0.0 for w in wear)
    assert all(later >= earlier for earlier, later in zip(wear, wear[1:], strict=False))


@MODEL_SETTINGS
@given(design=designs, load=loads, s1=speeds, s2=speeds)
def test_wear_never_falls_with_speed(design, load, s1, s2):
    low, high = sorted((s1, s2))
    assert _wear(_point(design, high, load)) >= _wear(_point(design, low, load))


def _parts(p: Params) -> dict[str, float]:
    """Wear by part [mg], the entry split into its end edge's quasi-static removal and its
    landing on the side edges (docs/model.md 16.5), with the unloading margin at the entry."""
    r = evaluate(p)
    assert r.status == "ok", r.message
    landing = r.removal_per_pass_impact_entry / r.removal_per_pass_entry * r.wear_mass_entry_mg
    drop, approach, _, _ = entry_approach(p)
    return {
        "total": r.wear_mass_mg,
        "raceway": r.wear_mass_raceway_mg,
        "side-loaded": r.wear_mass_side_mg[0],
        "side-other": r.wear_mass_side_mg[1],
        "exit": r.wear_mass_exit_mg,
        "entry end edge": r.wear_mass_entry_mg - landing,
        "landing": landing,
        "margin": drop - approach,
    }


def _never_falls_with_load(low: dict[str, float], high: dict[str, float]) -> None:
    """More radial load presses every contact harder, so every part's wear grows with it, but
    one: the entry's landing on the side edges (docs/model.md 16.5). While the groove unloads
    the ball (a margin at the entry) the landing speeds up with load (the longer descent along
    the fillet outweighs the shorter fall); once the margin is gone the ball meets the side
    edges while still pressed onto the fillet, the higher up it the larger the load, at its
    lower descent speed there, so the landing's energy falls with load, to none where the ball
    never leaves the raceway's level. Total wear never falls while the entry keeps its margin
    at the larger load (then at the smaller too: the approach grows with the load)."""
    for part in ("raceway", "side-loaded", "side-other", "exit", "entry end edge"):
        assert high[part] >= low[part] * (1 - 1e-12), part
    assert high["margin"] <= low["margin"]
    if high["margin"] > 0:
        assert high["landing"] >= low["landing"]
        assert high["total"] >= low["total"]


@MODEL_SETTINGS
@given(design=designs, speed=speeds, f1=loads, f2=loads)
def test_wear_never_falls_with_radial_load(design, speed, f1, f2):
    low, high = sorted((f1, f2))
    _never_falls_with_load(_parts(_point(design, speed, low)), _parts(_point(design, speed, high)))


def test_the_entry_landing_alone_falls_with_load_once_the_margin_is_gone():
    # docs/model.md 16.5 at paper A's design, 4000 rpm: the margin at the entry closes between
    # 2000 N and 2500 N; the landing grows with load before and falls after, every other part
    # grows throughout
    parts = [_parts(_point({}, 4000.0, load)) for load in (1500.0, 2000.0, 2500.0, 3000.0)]
    assert parts[1]["margin"] > 0 > parts[2]["margin"]
    landing = [p["landing"] for p in parts]
    assert landing[0] < landing[1] and landing[2] > landing[3] > 0
    for low, high in zip(parts, parts[1:], strict=False):
        _never_falls_with_load(low, high)


@settings(max_examples=5, deadline=None, derandomize=True)
@given(s1=speeds, s2=speeds, f1=loads, f2=loads)
def test_wear_monotone_at_the_default_numerics(s1, s2, f1, f2):
    # the same properties at the shipped numerics (12 layers, 36 cage steps), few examples
    default = {"layers": 12, "cage_steps": 36}
    design = {}
    (sl, sh), (fl, fh) = sorted((s1, s2)), sorted((f1, f2))
    base = _parts(_point(design, sl, fl, **default))
    assert _wear(_point(design, sh, fl, **default)) >= base["total"]
    # with load: every part but the entry's landing, and the total while the entry keeps its
    # margin (_never_falls_with_load, docs/model.md 16.5)
    _never_falls_with_load(base, _parts(_point(design, sl, fh, **default)))


@MODEL_SETTINGS
@given(design=designs, speed=speeds, load=loads, duration_h=hours)
def test_vanishing_fluctuation_gives_the_deterministic_wear(design, speed, load, duration_h):
    # the deterministic transfer (shared equal shares, contacts pruned by load dominance) and
    # the sampled one with a vanishing fluctuation (shares drawn per particle) give one wear
    pruned = evaluate(_point(design, speed, load, duration_h))
    full = evaluate(_point(design, speed, load, duration_h, fluctuation_sigma=1e-12))
    assert pruned.status == full.status == "ok"
    assert pruned.shed_particles == pytest.approx(full.shed_particles, rel=1e-12)
    assert pruned.wear_mass_groove_mg == pytest.approx(full.wear_mass_groove_mg, rel=1e-12)
    assert pruned.broken_bond_fraction == pytest.approx(full.broken_bond_fraction, rel=1e-12)
    assert pruned.wear_depth_mm == pytest.approx(full.wear_depth_mm, rel=1e-12)
    np.testing.assert_allclose(pruned.shed_per_layer, full.shed_per_layer, rtol=1e-12)
    np.testing.assert_allclose(pruned.max_force_per_layer_N, full.max_force_per_layer_N, rtol=1e-9)


# ---------------------------------------------------------------------------------------------
# components


curvature = st.floats(-200.0, 5000.0)


@COMPONENT_SETTINGS
@given(r1=st.floats(100.0, 5000.0), r2=st.floats(100.0, 5000.0), s1=curvature, s2=curvature)
def test_hertz_shape_solves_its_equations(r1, r2, s1, s2):
    # point contacts only: not conformal, not line-like
    assume(r1 + r2 + s1 + s2 > 0 and abs((r1 - r2) + (s1 - s2)) / (r1 + r2 + s1 + s2) < 0.9999)
    shape = contact_shape(r1, r2, s1, s2, MATERIALS["si3n4"], MATERIALS["bearing-steel"])
    k = shape.k
    assert k >= 1.0
    if k > 1.0 + 1e-9:
        m = 1 - 1 / k**2
        F = ((k**2 + 1) * ellipe(m) - 2 * ellipk(m)) / ((k**2 - 1) * ellipe(m))
        assert F == pytest.approx(shape.F_rho, abs=1e-8)
    Q = 100.0
    a, b = shape.semi_axes(Q)
    assert a / b == pytest.approx(k, rel=1e-9)
    # the pressure p0 sqrt(1 - x^2/a^2 - y^2/b^2) integrates to the load
    assert 2 / 3 * math.pi * a * b * shape.peak_pressure(Q) == pytest.approx(Q, rel=1e-12)
    # Q = K delta^(3/2)
    assert shape.stiffness * float(shape.approach(Q)) ** 1.5 == pytest.approx(Q, rel=1e-9)


@COMPONENT_SETTINGS
@given(
    P=st.floats(0.0, 1e4),
    phi=st.floats(math.radians(5.0), math.radians(80.0)),
    alpha_fraction=st.floats(0.0, 0.999),
)
def test_edge_forces_balance_the_load(P, phi, alpha_fraction):
    alpha = alpha_fraction * phi  # phi > alpha: both edges in contact
    N1, N2 = (float(v) for v in edge_forces(P, phi, alpha))
    assert N1 >= N2 >= 0.0
    axial = (N1 - N2) * math.sin(phi)
    radial = (N1 + N2) * math.cos(phi)
    assert axial == pytest.approx(P * math.sin(alpha), rel=1e-9, abs=1e-9)
    assert radial == pytest.approx(P * math.cos(alpha), rel=1e-9, abs=1e-9)


@COMPONENT_SETTINGS
@given(
    seed=st.integers(0, 2**32 - 1),
    sigma=st.floats(0.0, 1.0),
    kind=st.sampled_from(["normal", "uniform"]),
    layers=st.integers(2, 10),
)
def test_transfer_conserves_force(seed, sigma, kind, layers):
    patch = Patch(rows=15, cols=14, row0=-8, col0=-7)
    rng = np.random.default_rng(seed)
    F = rng.uniform(0.0, 5.0, (patch.rows, patch.cols))
    total = F.sum()
    transfer = Transfer(patch, layers)
    for m in range(layers - 1):
        eps = None
        if sigma > 0:
            shape = (patch.rows, patch.cols)
            eps = (
                rng.normal(0, sigma, shape)
                if kind == "normal"
                else rng.uniform(-sigma, sigma, shape)
            )
        F = transfer.step(F, m, transfer.shares(m, eps))
        assert F.sum() == pytest.approx(total, rel=1e-12)
        assert np.all(F >= 0.0)


@COMPONENT_SETTINGS
@given(seed=st.integers(0, 2**32 - 1), p=st.floats(0.0, 1.0))
def test_more_shed_particles_never_touch_fewer_bonds(seed, p):
    rng = np.random.default_rng(seed)
    u = rng.random((4, 7, 6))
    fewer, more = u < 0.5 * p, u < p
    assert int(bonds_touching(more)) >= int(bonds_touching(fewer))
    assert int(bonds_touching(np.zeros_like(more))) == 0
