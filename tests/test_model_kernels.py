"""The compiled kernels (model/_kernels.py) against plain compositions of the lattice's own
operations, and the model's lazy, per-sample pruning against exhaustive evaluation (issue 7:
the speed work must not change results)."""

from __future__ import annotations

import numpy as np
import pytest

from model import Params
from model import _kernels as K
from model.lattice import Patch, Transfer
from model.wear import force_field


def _loop_envelopes(q, transfer, eps, depths, reduce_cols):
    """Envelopes by the layer-by-layer Transfer API: each field transferred alone, the maximum
    over positions taken per layer, sample by sample."""
    n, P, R, C = q.shape
    S, L = len(depths), transfer.layers
    env = np.zeros((n, S, L, R, 1 if reduce_cols else C))
    layer_max = np.zeros((S, L))
    for s, depth in enumerate(depths):
        F = q.copy()
        for m in range(depth):
            over = F.max(axis=1)  # (n, R, C)
            env[:, s, m] = over.max(axis=-1, keepdims=True) if reduce_cols else over
            layer_max[s, m] = over.max()
            if m < depth - 1:
                F = transfer.step(F, m, transfer.shares(m, None if eps is None else eps[s, m]))
    return env, layer_max


@pytest.mark.parametrize("reduce_cols", [True, False])
@pytest.mark.parametrize("fluctuate", [False, True])
def test_envelope_kernel_equals_the_layer_by_layer_transfer(reduce_cols, fluctuate) -> None:
    rng = np.random.default_rng(11)
    patch = Patch(rows=17, cols=15, row0=-8, col0=-7)
    layers = 7
    transfer = Transfer(patch, layers)
    q = np.zeros((3, 2, patch.rows, patch.cols))
    q[:, :, 6:11, 5:9] = rng.uniform(0.0, 4.0, (3, 2, 5, 4))  # support well inside the patch
    q[1, 1] = 0.0  # a field without force
    depths = np.array([7, 0, 3, 5]) if fluctuate else np.array([6])
    eps = rng.normal(0.0, 0.2, (4, layers - 1, patch.rows, patch.cols)) if fluctuate else None
    shares = transfer.equal_shares() if eps is None else transfer.shares_all(eps)
    env = np.zeros((3, len(depths), layers, patch.rows, 1 if reduce_cols else patch.cols))
    layer_max = np.zeros((len(depths), layers))
    K.envelopes(q, shares, depths, env, layer_max)
    want_env, want_max = _loop_envelopes(q, transfer, eps, depths, reduce_cols)
    np.testing.assert_allclose(env, want_env, rtol=1e-14, atol=0.0)
    np.testing.assert_allclose(layer_max, want_max, rtol=1e-14, atol=0.0)
    if fluctuate:  # a sample with depth 0 is left untouched
        assert not env[:, 1].any() and not layer_max[1].any()


def test_shares_of_all_layers_equal_the_per_layer_shares() -> None:
    patch = Patch(rows=9, cols=8, row0=-4, col0=-4)
    transfer = Transfer(patch, 5)
    eps = np.random.default_rng(3).normal(0.0, 0.4, (2, 4, 9, 8))
    every = transfer.shares_all(eps)
    for s in range(2):
        for m in range(4):
            np.testing.assert_array_equal(every[s, m], transfer.shares(m, eps[s, m]))
    np.testing.assert_array_equal(transfer.equal_shares()[0, 2], transfer.shares(2, None))


FLUCTUATING = Params().with_(
    numerics={"fluctuation_sigma": 0.05, "samples": 4, "seed": 5, "cage_steps": 12}
)


def _same(a, b) -> None:
    for name in ("shed_particles", "wear_mass_groove_mg", "broken_bond_fraction"):
        assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-12), name
    assert a.wear_depth_mm == b.wear_depth_mm
    np.testing.assert_allclose(a.shed_per_layer, b.shed_per_layer, rtol=1e-12)
    np.testing.assert_allclose(a.max_force_per_layer_N, b.max_force_per_layer_N, rtol=1e-12)


def test_per_sample_pruning_with_fluctuation_is_exact() -> None:
    # pruned (per sample: depth and load dominance) against every contact to full depth
    duration = FLUCTUATING.operating.duration
    pruned = force_field(FLUCTUATING).wear(duration)
    exhaustive = force_field(FLUCTUATING)
    exhaustive.envelopes.ensure(-np.inf)
    assert exhaustive.envelopes.raceway.depth.min() == FLUCTUATING.numerics.layers
    full = exhaustive.wear(duration)
    assert pruned.shed_particles > 0
    _same(pruned, full)


def test_wear_at_several_durations_does_not_depend_on_their_order() -> None:
    # the force field deepens lazily as the threshold falls; asking for a short duration first
    # and a long one after must give what a fresh field gives for the long one
    short, long = 600.0, 4 * 3600.0
    field = force_field(FLUCTUATING)
    first_short = field.wear(short)
    then_long = field.wear(long)
    _same(then_long, force_field(FLUCTUATING).wear(long))
    _same(first_short, force_field(FLUCTUATING).wear(short))
    assert then_long.shed_particles > first_short.shed_particles


@pytest.mark.parametrize("kind", ["normal", "uniform"])
def test_fluctuation_draws_are_the_generators_own_numbers(kind) -> None:
    # the draws are filled in place; they must be the numbers rng.normal(0, sigma) and
    # rng.uniform(-sigma, sigma) give, so that seeded results do not change
    from model.wear import _Fluctuation

    patch = Patch(rows=9, cols=7, row0=-4, col0=-3)
    fluct = _Fluctuation(patch, [np.random.default_rng([5, s]) for s in range(3)], 0.2, kind, 4)
    for s in range(3):
        rng = np.random.default_rng([5, s])
        size = (3, 9, 7)
        want = rng.normal(0.0, 0.2, size) if kind == "normal" else rng.uniform(-0.2, 0.2, size)
        np.testing.assert_array_equal(fluct.draws[s], want)
