"""The raceway's hcp lattice: geometry, first-layer forces, transfer, bond counts (docs/model.md 7-9).

Positions are rebuilt here from docs/model.md 7's geometry (hcp, layer 1 an A layer at the surface, ABAB
into the ring) and the transfer and bond counts are checked against brute force on them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from groovewear.model.groove import end_edge_shape
from groovewear.model.hertz import outer_race_shape
from groovewear.model.kinematics import kinematics
from groovewear.model.lattice import (
    HcpGeometry,
    Patch,
    Transfer,
    bonds_touching,
    cell_forces,
    cell_forces_grid,
    patch_around,
)
from groovewear.model.parameters import Params

D = 0.1e-3  # [m] paper A's particle diameter
GEOM = HcpGeometry(D)
H_R = math.sqrt(3) / 2 * D


def positions(patch: Patch, layers: int) -> np.ndarray:
    """(layers, rows, cols, 3) site positions (x across, y along rolling, z into the ring) [m].

    A layer: lattice row j at x = j h_r, column o at y = (o + (j mod 2)/2) d; a B layer sits in
    the hollows of the A layer's "up" triangles, at (h_r/3, d/2) from the A site."""
    j = patch.row0 + np.arange(patch.rows)[:, None]
    o = patch.col0 + np.arange(patch.cols)[None, :]
    x = np.broadcast_to(j * H_R, (patch.rows, patch.cols)).astype(float)
    y = (o + (j % 2) / 2.0) * D
    out = np.zeros((layers, patch.rows, patch.cols, 3))
    for m in range(layers):
        shift = (0.0, 0.0) if m % 2 == 0 else (H_R / 3, D / 2)
        out[m, ..., 0] = x + shift[0]
        out[m, ..., 1] = y + shift[1]
        out[m, ..., 2] = m * GEOM.layer_spacing
    return out


def brute_force_transfer(F0: np.ndarray, pos: np.ndarray, mask: np.ndarray | None = None):
    """Each particle passes its force in equal parts to the existing particles of the next
    layer at distance d (the three beneath it; fewer at a boundary). Returns (layers, ...)."""
    layers = pos.shape[0]
    shape = pos.shape[1:3]
    mask = np.ones((layers, *shape), bool) if mask is None else mask
    fields = [F0.copy()]
    for m in range(layers - 1):
        src = pos[m].reshape(-1, 3)
        dst_all = pos[m + 1].reshape(-1, 3)
        exists = mask[m + 1].ravel()
        tree = cKDTree(dst_all[exists])
        dst_index = np.nonzero(exists)[0]
        out = np.zeros(shape[0] * shape[1])
        F = fields[-1].ravel()
        for k in np.nonzero(F)[0]:
            recv = dst_index[tree.query_ball_point(src[k], 1.0001 * D)]
            if recv.size:
                out[recv] += F[k] / recv.size
        fields.append(out.reshape(shape))
    return np.array(fields)


def run_transfer(transfer: Transfer, F0: np.ndarray, eps_of_layer=None) -> np.ndarray:
    fields = [F0]
    for m in range(transfer.layers - 1):
        eps = None if eps_of_layer is None else eps_of_layer(m)
        fields.append(transfer.step(fields[-1], m, transfer.shares(m, eps)))
    return np.array(fields)


# ---------------------------------------------------------------------------------------------
# geometry (docs/model.md 7)


def test_geometry_constants() -> None:
    assert GEOM.row_spacing == pytest.approx(math.sqrt(3) / 2 * D, rel=1e-15)
    assert GEOM.layer_spacing == pytest.approx(D * math.sqrt(2 / 3), rel=1e-15)
    assert GEOM.cell_area == pytest.approx(math.sqrt(3) / 2 * D**2, rel=1e-15)
    assert GEOM.cell_volume == pytest.approx(D**3 / math.sqrt(2), rel=1e-15)
    assert GEOM.particle_mass(7810.0) == pytest.approx(7810.0 * D**3 / math.sqrt(2), rel=1e-15)
    # consistency: cell area times layer spacing is the cell volume; hcp packing fraction
    assert GEOM.cell_area * GEOM.layer_spacing == pytest.approx(GEOM.cell_volume, rel=1e-12)
    assert (math.pi * D**3 / 6) / GEOM.cell_volume == pytest.approx(math.pi / (3 * math.sqrt(2)))
    # about 1535 particles per row around the outer raceway at d = 0.1 mm
    p = Params()
    race_radius = p.bearing.pitch_diameter / 2 + p.bearing.ball_diameter / 2
    assert 2 * math.pi * race_radius / D == pytest.approx(1535, abs=1)


def test_neighbour_counts_12_inside_9_at_the_surface() -> None:
    patch = Patch(rows=12, cols=12, row0=-6, col0=-6)
    pos = positions(patch, 6)
    tree = cKDTree(pos.reshape(-1, 3))
    counts = np.array([len(n) - 1 for n in tree.query_ball_point(pos.reshape(-1, 3), 1.0001 * D)])
    counts = counts.reshape(6, 12, 12)
    # no pair closer than d: the spheres touch, never overlap
    assert tree.query_pairs(0.999 * D) == set()
    inner = (slice(3, 9), slice(3, 9))
    assert np.all(counts[0][inner] == 9)
    for m in range(1, 5):
        assert np.all(counts[m][inner] == 12)


def test_a_positions_of_a_patch() -> None:
    patch = Patch(rows=4, cols=3, row0=-2, col0=-1)
    x, y = patch.a_positions(GEOM)
    np.testing.assert_allclose(x, positions(patch, 1)[0, ..., 0], atol=1e-18)
    np.testing.assert_allclose(y, positions(patch, 1)[0, ..., 1], atol=1e-18)


# ---------------------------------------------------------------------------------------------
# transfer (docs/model.md 9)


@pytest.mark.parametrize("rows", [9, 8])  # patch_around always gives odd rows; a Patch may not
def test_every_transfer_target_is_a_neighbour_at_distance_d(rows: int) -> None:
    patch = Patch(rows=rows, cols=8, row0=-4, col0=-4)
    layers = 3
    pos = positions(patch, layers)
    transfer = Transfer(patch, layers)
    n = patch.rows * patch.cols
    unit = np.eye(n).reshape(n, patch.rows, patch.cols)  # one unit force per batch entry
    interior = 0
    for m in range(layers - 1):
        out = transfer.step(unit, m, transfer.shares(m, None))
        for k in range(n):
            src = pos[m].reshape(-1, 3)[k]
            recv = np.nonzero(out[k].ravel())[0]
            dist = np.linalg.norm(pos[m + 1].reshape(-1, 3)[recv] - src, axis=1)
            np.testing.assert_allclose(dist, D, rtol=1e-9)
            assert out[k].sum() == pytest.approx(1.0, rel=1e-12)
            if recv.size == 3:
                interior += 1
                np.testing.assert_allclose(out[k].ravel()[recv], 1 / 3, rtol=1e-12)
            else:  # at the patch boundary the force goes to the receivers left
                assert recv.size in (1, 2)
    assert interior > 0.5 * n * (layers - 1)


def test_stacking_test_vector() -> None:
    patch = Patch(rows=13, cols=13, row0=-6, col0=-6)
    layers = 4
    pos = positions(patch, layers)
    F0 = np.zeros((patch.rows, patch.cols))
    F0[6, 6] = 1.0
    fields = run_transfer(Transfer(patch, layers), F0)
    second = np.sort(fields[1][fields[1] > 0])
    np.testing.assert_allclose(second, [1 / 3] * 3, rtol=1e-12)
    third = fields[2]
    assert np.count_nonzero(third) == 7
    assert third[6, 6] == pytest.approx(1 / 3, rel=1e-12)  # A over A: directly below
    np.testing.assert_allclose(pos[2, 6, 6, :2], pos[0, 6, 6, :2], atol=1e-18)
    ring = third > 0
    ring[6, 6] = False
    np.testing.assert_allclose(third[ring], 1 / 9, rtol=1e-12)
    in_plane = np.linalg.norm(pos[2][ring][:, :2] - pos[2, 6, 6, :2], axis=1)
    np.testing.assert_allclose(in_plane, D, rtol=1e-9)  # its six in-plane neighbours
    fourth = fields[3]
    assert np.count_nonzero(fourth) == 12
    values = np.sort(fourth[fourth > 0])[::-1]
    np.testing.assert_allclose(values[:3], 5 / 27, rtol=1e-12)
    assert values[3] < 5 / 27
    np.testing.assert_allclose(values, [5 / 27] * 3 + [2 / 27] * 3 + [1 / 27] * 6, rtol=1e-12)
    # and the same from brute force on the positions
    np.testing.assert_allclose(fields, brute_force_transfer(F0, pos), atol=1e-15)


def _interior_field(patch: Patch, margin: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    F0 = np.zeros((patch.rows, patch.cols))
    inner = (patch.rows - 2 * margin, patch.cols - 2 * margin)
    F0[margin:-margin, margin:-margin] = rng.uniform(0.0, 10.0, inner)
    return F0


def test_transfer_equals_brute_force_on_a_random_field() -> None:
    patch = Patch(rows=17, cols=16, row0=-8, col0=-8)
    layers = 6
    F0 = _interior_field(patch, 4, seed=1)
    fields = run_transfer(Transfer(patch, layers), F0)
    np.testing.assert_allclose(
        fields, brute_force_transfer(F0, positions(patch, layers)), rtol=1e-12, atol=1e-12
    )


def test_transfer_at_the_patch_boundary_equals_brute_force() -> None:
    # forces reaching the patch edge: the particles pass them to the receivers that exist
    patch = Patch(rows=9, cols=8, row0=-4, col0=-4)
    layers = 5
    F0 = np.random.default_rng(2).uniform(0.0, 1.0, (9, 8))
    fields = run_transfer(Transfer(patch, layers), F0)
    np.testing.assert_allclose(
        fields, brute_force_transfer(F0, positions(patch, layers)), rtol=1e-12, atol=1e-12
    )
    np.testing.assert_allclose(fields.sum(axis=(1, 2)), F0.sum(), rtol=1e-12)


def _eps(kind: str, sigma: float, shape: tuple[int, ...], seed: int):
    rng = np.random.default_rng(seed)

    def draw(m: int) -> np.ndarray:
        if kind == "normal":
            return rng.normal(0.0, sigma, shape)
        return rng.uniform(-sigma, sigma, shape)

    return draw


@pytest.mark.parametrize(
    "kind, sigma", [("none", 0.0), ("normal", 0.1), ("normal", 0.8), ("uniform", 0.3)]
)
def test_force_is_conserved_on_every_layer(kind: str, sigma: float) -> None:
    patch = Patch(rows=21, cols=20, row0=-10, col0=-10)
    layers = 12
    F0 = _interior_field(patch, 3, seed=3)
    eps = None if kind == "none" else _eps(kind, sigma, (patch.rows, patch.cols), seed=4)
    fields = run_transfer(Transfer(patch, layers), F0, eps)
    np.testing.assert_allclose(fields.sum(axis=(1, 2)), F0.sum(), rtol=1e-12)
    assert np.all(fields >= 0.0)
    if kind != "none":  # the fluctuation does change the field
        plain = run_transfer(Transfer(patch, layers), F0)
        assert np.abs(fields[-1] - plain[-1]).max() > 1e-6


@pytest.mark.parametrize("sigma", [0.0, 0.2])
def test_force_is_conserved_with_a_mask_boundary(sigma: float) -> None:
    # an edge: the sites beyond x = 0 do not exist, in every layer
    patch = Patch(rows=17, cols=16, row0=-8, col0=-8)
    layers = 8
    pos = positions(patch, layers)
    mask = pos[..., 0] <= 1e-12
    F0 = np.where(mask[0], _interior_field(patch, 2, seed=5), 0.0)
    transfer = Transfer(patch, layers, mask=mask)
    eps = None if sigma == 0 else _eps("normal", sigma, (patch.rows, patch.cols), seed=6)
    fields = run_transfer(transfer, F0, eps)
    np.testing.assert_allclose(fields.sum(axis=(1, 2)), F0.sum(), rtol=1e-12)
    assert np.all(fields[~mask] == 0.0)
    if sigma == 0:
        np.testing.assert_allclose(
            fields, brute_force_transfer(F0, pos, mask), rtol=1e-12, atol=1e-12
        )


def test_boundary_particle_with_one_receiver_passes_its_whole_force() -> None:
    patch = Patch(rows=11, cols=10, row0=-4, col0=-5)
    layers = 2
    pos = positions(patch, layers)
    edge_x = 0.0  # lattice row 0 of the A layer
    mask = pos[..., 0] <= edge_x + 1e-12
    j, o = 4, 5  # A site at x = 0: two of its receivers at x = h_r/3 are gone
    assert pos[0, j, o, 0] == 0.0
    F0 = np.zeros((patch.rows, patch.cols))
    F0[j, o] = 2.5
    transfer = Transfer(patch, layers, mask=mask)
    out = transfer.step(F0, 0, transfer.shares(0, None))
    assert np.count_nonzero(out) == 1
    assert out.max() == pytest.approx(2.5, rel=1e-15)
    k = np.unravel_index(np.argmax(out), out.shape)
    assert np.linalg.norm(pos[1][k] - pos[0, j, o]) == pytest.approx(D, rel=1e-9)


def test_fluctuation_shares_sum_to_one_and_stay_in_range() -> None:
    patch = Patch(rows=12, cols=12, row0=-6, col0=-6)
    transfer = Transfer(patch, 3)
    eps = np.random.default_rng(7).normal(0.0, 0.5, (12, 12))
    for m in range(2):
        shares = transfer.shares(m, eps)
        assert shares.shape == (3, 12, 12)
        assert np.all((shares >= 0.0) & (shares <= 1.0))
        np.testing.assert_allclose(shares.sum(axis=0), 1.0, rtol=1e-12)
        # away from the boundary and clipping: 1/3 + c_i eps with c = (1, 0, -1), sum 0
        small = (np.abs(eps) < 1 / 3) & (transfer.shares(m, None) > 0).all(axis=0)
        np.testing.assert_allclose(shares[0][small] - shares[2][small], 2 * eps[small], rtol=1e-9)
        np.testing.assert_allclose(shares[1][small], 1 / 3, rtol=1e-9)


def test_layer_maximum_never_rises_without_fluctuation() -> None:
    patch = Patch(rows=25, cols=24, row0=-12, col0=-12)
    layers = 12
    for seed in range(3):
        F0 = _interior_field(patch, 7, seed=10 + seed)
        fields = run_transfer(Transfer(patch, layers), F0)
        layer_max = fields.max(axis=(1, 2))
        assert np.all(np.diff(layer_max) <= 1e-12 * layer_max[0])
        assert layer_max[-1] < layer_max[0]


# ---------------------------------------------------------------------------------------------
# first-layer forces (docs/model.md 8)


def _reference_contact() -> tuple[float, float, float, float]:
    p = Params().with_(bearing={"contact_angle": 0.0})
    b = p.bearing
    shape = outer_race_shape(
        b.ball_diameter, b.outer_curvature, kinematics(p).gamma, p.ball, p.ring
    )
    Q = 624.3
    a, bb = shape.semi_axes(Q)
    return Q, float(a), float(bb), float(shape.peak_pressure(Q))


def _end_edge_contact() -> tuple[float, float, float, float]:
    shape = end_edge_shape(Params())
    Q = 850.0
    a, bb = shape.semi_axes(Q)
    return Q, float(a), float(bb), float(shape.peak_pressure(Q))


def _impact_contact() -> tuple[float, float, float, float]:
    # a circle much smaller than one cell (an impact's contact, radius about 35 um)
    radius = 35e-6
    F = 41.8
    return F, radius, radius, 3 * F / (2 * math.pi * radius**2)


@pytest.mark.parametrize("contact", [_reference_contact, _end_edge_contact, _impact_contact])
@pytest.mark.parametrize(
    "offset", [(0.0, 0.0), (0.0, D / 4), (0.3 * H_R, 0.5 * D), (0.5 * H_R, 0.11 * D)]
)
def test_first_layer_forces_add_up_to_the_contact_load(contact, offset) -> None:
    Q, a, b, p0 = contact()
    patch = patch_around(a + abs(offset[0]) + H_R, b + abs(offset[1]) + D, 1, GEOM)
    x, y = patch.a_positions(GEOM)
    q = cell_forces(a, b, p0, x - offset[0], y - offset[1], GEOM.row_spacing, GEOM.d)
    assert np.all(q >= 0.0)
    assert q.sum() == pytest.approx(Q, rel=0.01)  # docs/model.md 8 invariant


@pytest.mark.parametrize("contact", [_reference_contact, _end_edge_contact, _impact_contact])
def test_cell_forces_on_a_patch_grid_equal_cell_by_cell(contact) -> None:
    # the model's patch form (shared antiderivatives) against the per-cell form
    Q, a, b, p0 = contact()
    positions = np.array([0.0, D / 4, D / 2])
    patch = patch_around(a + H_R, b + D / 2 + D, 1, GEOM)
    x, y = patch.a_positions(GEOM)
    grid = cell_forces_grid(
        np.full((1, 1, 1, 1), a),
        np.full((1, 1, 1, 1), b),
        np.full((1, 1, 1, 1), p0),
        x[None, None, :, :1],
        y[None, None, :, :1] - positions[None, :, None, None],
        patch.cols,
        GEOM.row_spacing,
        GEOM.d,
    )
    assert grid.shape == (1, 3, patch.rows, patch.cols)
    for k, y0 in enumerate(positions):
        single = cell_forces(a, b, p0, x, y - y0, GEOM.row_spacing, GEOM.d)
        np.testing.assert_allclose(grid[0, k], single, rtol=1e-9, atol=1e-12 * Q)
        assert grid[0, k].sum() == pytest.approx(Q, rel=0.01)


def _dense_cell_integral(a, b, p0, xc, yc, n=600) -> float:
    """Midpoint rule over the parallelogram cell spanned by (0, d) and (h_r, d/2)."""
    u = (np.arange(n) + 0.5) / n - 0.5
    U, V = np.meshgrid(u, u, indexing="ij")
    xs = xc + V * H_R
    ys = yc + U * D + V * D / 2
    p = p0 * np.sqrt(np.maximum(1 - (xs / a) ** 2 - (ys / b) ** 2, 0.0))
    return float(p.mean() * GEOM.cell_area)


def test_cell_forces_integrate_the_pressure_over_each_cell() -> None:
    Q, a, b, p0 = _reference_contact()
    for xc, yc in [(0.0, 0.0), (2 * H_R, D), (5 * H_R, 0.5 * D), (7 * H_R, 1.5 * D)]:
        q = float(cell_forces(a, b, p0, np.array(xc), np.array(yc), GEOM.row_spacing, GEOM.d))
        assert q == pytest.approx(_dense_cell_integral(a, b, p0, xc, yc), rel=2e-3, abs=1e-4 * Q)
    # the centre cell: about p0 A_p (docs/model.md 10: ~23 N for the most loaded raceway contact)
    q0 = float(cell_forces(a, b, p0, np.array(0.0), np.array(0.0), GEOM.row_spacing, GEOM.d))
    assert q0 == pytest.approx(p0 * GEOM.cell_area, rel=0.1)
    # a contact inside one cell puts its whole load on that particle
    F, r, _, p0i = _impact_contact()
    qi = float(cell_forces(r, r, p0i, np.array(0.0), np.array(0.0), GEOM.row_spacing, GEOM.d))
    assert qi == pytest.approx(F, rel=1e-3)


# ---------------------------------------------------------------------------------------------
# bond counts (docs/model.md 7, 12)


def _brute_force_bonds(shed: np.ndarray, patch: Patch, periodic: bool = False) -> int:
    layers = shed.shape[0]
    pos = positions(patch, layers).reshape(-1, 3)
    flags = shed.ravel()
    if not periodic:
        pairs = np.array(sorted(cKDTree(pos).query_pairs(1.0001 * D)))
    else:  # minimum image along the rolling direction
        period = patch.cols * D
        diff = pos[:, None, :] - pos[None, :, :]
        diff[..., 1] -= period * np.round(diff[..., 1] / period)
        dist = np.linalg.norm(diff, axis=-1)
        i, k = np.nonzero(np.triu(np.abs(dist - D) < 1e-4 * D, 1))
        pairs = np.stack([i, k], axis=1)
    return int((flags[pairs[:, 0]] | flags[pairs[:, 1]]).sum())


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("density", [0.05, 0.3, 1.0])
def test_bond_counts_against_brute_force(seed: int, density: float) -> None:
    patch = Patch(rows=9, cols=7, row0=-4, col0=-3)
    layers = 5
    shed = np.random.default_rng(seed).random((layers, patch.rows, patch.cols)) < density
    assert int(bonds_touching(shed)) == _brute_force_bonds(shed, patch)


@pytest.mark.parametrize("seed", [0, 1])
def test_periodic_bond_counts_against_brute_force(seed: int) -> None:
    patch = Patch(rows=6, cols=6, row0=-2, col0=0)
    layers = 4
    shed = np.random.default_rng(seed).random((layers, patch.rows, patch.cols)) < 0.3
    assert int(bonds_touching(shed, periodic_cols=True)) == _brute_force_bonds(
        shed, patch, periodic=True
    )


def test_uniform_field_stored_as_one_column() -> None:
    shed_1 = np.random.default_rng(3).random((4, 8, 1)) < 0.4
    for cols in (3, 6):
        wide = np.repeat(shed_1, cols, axis=-1)
        assert int(bonds_touching(wide, periodic_cols=True)) == cols * int(
            bonds_touching(shed_1, periodic_cols=True)
        )


def test_bond_counts_broadcast_over_leading_axes() -> None:
    shed = np.random.default_rng(4).random((3, 4, 6, 5)) < 0.3
    counts = bonds_touching(shed)
    assert counts.shape == (3,)
    assert [int(c) for c in counts] == [int(bonds_touching(s)) for s in shed]
