"""The compiled kernels (model/_kernels.py) against plain compositions of the lattice's own
operations, and the model's lazy, per-sample pruning against exhaustive evaluation (issue 7:
the speed work must not change results)."""

from __future__ import annotations

import numpy as np
import pytest

from groovewear.model import Params
from groovewear.model import _kernels as K
from groovewear.model.lattice import Patch, Transfer
from groovewear.model.wear import force_field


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
def test_fluctuation_draws_only_where_force_can_reach(kind) -> None:
    # eps is drawn, per sample, layer by layer and row by row, for the particles that force
    # from the loaded window can reach: one more row and column up and left after an A layer,
    # down and right after a B layer
    from groovewear.model.envelopes import Fluctuation

    patch = Patch(rows=15, cols=13, row0=-8, col0=-6)
    window = (6, 9, 5, 8)  # rows 6:9, columns 5:8 carry first-layer force
    rngs = [np.random.default_rng([5, s]) for s in range(3)]
    fluct = Fluctuation(patch, window, rngs, 0.2, kind, 6)
    boxes = [(6, 9, 5, 8), (5, 9, 4, 8), (5, 10, 4, 9), (4, 10, 3, 9), (4, 11, 3, 10)]
    np.testing.assert_array_equal(fluct.boxes, boxes)
    n = sum((r1 - r0) * (c1 - c0) for r0, r1, c0, c1 in boxes)
    for s in range(3):
        rng = np.random.default_rng([5, s])
        want = rng.normal(0.0, 0.2, n) if kind == "normal" else rng.uniform(-0.2, 0.2, n)
        got = np.concatenate(
            [fluct.draws[s, m, r0:r1, c0:c1].ravel() for m, (r0, r1, c0, c1) in enumerate(boxes)]
        )
        np.testing.assert_array_equal(got, want)
    # the reach is where the transfer takes force: a unit force anywhere in the window of
    # layer 1 stays inside the boxes on every layer
    transfer = Transfer(patch, 6)
    F = np.zeros((patch.rows, patch.cols))
    F[6:9, 5:8] = 1.0
    for m, (r0, r1, c0, c1) in enumerate(boxes):
        inside = np.zeros_like(F, dtype=bool)
        inside[r0:r1, c0:c1] = True
        assert F[~inside].sum() == 0.0 and F[inside].sum() == pytest.approx(9.0, rel=1e-12)
        F = transfer.step(F, m, transfer.shares(m, None))


def test_allocator_keeps_freed_memory_unless_the_user_set_it(monkeypatch) -> None:
    import ctypes
    import sys

    from groovewear.model import _alloc

    monkeypatch.setenv("MALLOC_MMAP_THRESHOLD_", "131072")
    assert _alloc.keep_freed_memory() is False  # the user's setting is left alone
    monkeypatch.delenv("MALLOC_MMAP_THRESHOLD_")
    glibc = sys.platform.startswith("linux") and hasattr(ctypes.CDLL(None), "mallopt")
    assert _alloc.keep_freed_memory() is glibc
