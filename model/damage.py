"""Damage laws: from a force field and a duration to removed material (docs/model.md 11).

Every law has one interface, ``law(field, cycles, numerics) -> Removal``: a duration-free force
field (the surface columns of :class:`SurfaceColumns` and, for ``threshold``, the lattice
envelopes of model.wear) and the number of ball passes N in the duration give the expected
removal per part, per layer, the depth and the broken bonds.

- ``rate-impact`` (11.1, the default): Miner accumulation with a Basquin exponent on exposed
  particles, ``n_c = a N (F1_c / F_b)^m`` layers from column c, plus impact removal
  ``b N E_end`` at each end edge.
- ``weibull`` (11.2): each exposed particle has a Weibull life ``P(N) = 1 - exp(-(N/N_0)^beta
  (F1/F_b)^m_w)``; a failed particle exposes the next, which starts a fresh life, so the
  expected layers removed are the renewal function of that life at N.
- ``threshold`` (11.3): paper A's bond criterion with a fatigue threshold on the transferred
  lattice forces; see :func:`threshold`.

The first two act on the layer-1 peak force of each surface column (a column is one surface
particle of a loaded patch, standing for ``weight`` ring particles). Removal is progressive: a
removed particle exposes the one beneath, which takes the same surface force.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.special import gamma as gamma_function

from groovewear.model import _kernels, _kernels_chain, laws
from groovewear.model.bonds import fatigue_threshold, impact_coefficient_factor
from groovewear.model.parameters import Numerics

#: Parts of the surface: raceway contacts, the groove's loaded and other side edge, the entry and
#: the exit end edge.
PARTS: tuple[str, ...] = ("raceway", "side-loaded", "side-other", "entry", "exit")

#: Bonds broken per particle removed progressively: a removal n layers deep over an area of A
#: surface particles touches 6 A n bonds (each removed particle has 12 bonds, 9 at the surface,
#: 3 reach below the removal; bonds counted once) -- exact for a removal wider than a particle.
BONDS_PER_REMOVED_PARTICLE = 6.0

#: A column counts as worn for the mean depth when it loses at least this many layers.
WORN_LAYERS = 0.01


@dataclass
class SurfaceColumns:
    """The surface columns of every loaded patch: layer-1 peak forces and what they stand for.

    Attributes
    ----------
    force : (n,) layer-1 peak force of each column over the ball positions [N]
    weight : (n,) ring particles each column stands for [-]
    part : (n,) index into :data:`PARTS`
    impact_energy : (2,) kinetic energy of the ball's normal motion at the entry and the exit
        end edge, 1/2 m_b v^2, per pass [J]
    """

    force: np.ndarray
    weight: np.ndarray
    part: np.ndarray
    impact_energy: np.ndarray
    _cache: dict = field(default_factory=dict, repr=False)

    def powered(self, exponent: float, F_b: float) -> _Powered:
        """(F1 / F_b)^exponent of every column, sorted, with the sums the laws need (cached:
        a force field's columns are powered once, whatever the durations)."""
        key = (exponent, F_b)
        if key not in self._cache:
            self._cache[key] = _Powered(self, exponent, F_b)
        return self._cache[key]


class _Powered:
    """Columns with g_c = (F1_c / F_b)^k, ascending, and suffix sums of w and w g."""

    def __init__(
        self,
        columns: SurfaceColumns,
        exponent: float,
        F_b: float,
        g: np.ndarray | None = None,
        order: np.ndarray | None = None,
    ):
        """``g``: the powered columns if the caller computes (F1 / F_b)^exponent its own way;
        ``order``: a permutation sorting them ascending (default the stable one)."""
        if g is None:
            g = (columns.force / F_b) ** exponent
        if order is None:
            # the stable ascending order: a fast sort, then each run of equal g by index
            order = np.argsort(g)
            _kernels_chain.stable_ties(order, g)
        n = g.size
        self.g, self.w = np.empty(n), np.empty(n)
        self.part = np.empty(n, dtype=columns.part.dtype)
        # suffix sums: sum over columns i..n-1 (g ascending), with a zero past the end
        self.sw, self.swg = np.empty(n + 1), np.empty(n + 1)
        weight = np.ascontiguousarray(columns.weight, dtype=float)
        part = np.ascontiguousarray(columns.part)
        # np.bincount(part, minlength=len(PARTS))'s length: more bins where part holds larger
        # indices (group indices of callers that sum by other groups), none negative
        bins = len(PARTS)
        if n:
            if part.min() < 0:
                raise ValueError("column parts must be non-negative")
            bins = max(bins, int(part.max()) + 1)
        self.part_sums = np.zeros(bins)
        _kernels_chain.powered_sums(
            g, weight, part, order, self.g, self.w, self.part, self.sw, self.swg, self.part_sums
        )
        self.g_max = float(self.g[-1]) if self.g.size else 0.0

    def above(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """(sum of w, sum of w g) over the columns with g >= t."""
        i = np.searchsorted(self.g, t, side="left")
        return self.sw[i], self.swg[i]


@dataclass(frozen=True)
class Removal:
    """Expected removal after N passes (mean over fluctuation samples where there are any).

    Attributes
    ----------
    parts : particles removed by the quasi-static contacts of each part of :data:`PARTS`
    impact : (2,) particles removed by the impacts at the entry and the exit end edge
    per_layer : (layers,) particles removed from each lattice layer (quasi-static removal)
    deepest : largest number of layers removed from one column [-]
    mean_depth : mean layers removed over the worn columns (>= 0.01 layer) [-]
    broken_bonds : bonds touching a removed particle [-]
    reference_force : surface force that removes one layer in the duration (threshold law:
        the bond strength after the passes, F_th(N)) [N]
    """

    parts: np.ndarray
    impact: np.ndarray
    per_layer: np.ndarray
    deepest: float
    mean_depth: float
    broken_bonds: float
    reference_force: float

    @property
    def total(self) -> float:
        return float(self.parts.sum() + self.impact.sum())

    @classmethod
    def nothing(cls, layers: int, reference_force: float) -> Removal:
        """No removal: before the first pass (docs/model.md 11, common to all laws)."""
        return cls(
            np.zeros(len(PARTS)), np.zeros(2), np.zeros(layers), 0.0, 0.0, 0.0, reference_force
        )


# ---------------------------------------------------------------------------------------------
# rate-impact (docs/model.md 11.1)


def rate_impact(field: Any, cycles: float, numerics: Numerics) -> Removal:
    """Miner accumulation on exposed particles plus impact energy (docs/model.md 11.1).

    ``n_c = a N (F1_c / F_b)^m`` expected layers removed from column c, and
    ``n_imp,end = b N E_end`` particles at each end edge. Exactly linear in N.
    """
    a, m = numerics.rate_coefficient, numerics.rate_exponent
    b = numerics.impact_coefficient_used * impact_coefficient_factor(field.params.ring)  # 16.4
    cols: SurfaceColumns = field.surface
    F_b = field.F_b
    layers = numerics.layers
    reference = F_b * (a * cycles) ** (-1.0 / m) if cycles > 0 else math.inf
    if cycles < 1.0:
        return Removal.nothing(layers, reference)
    pw = cols.powered(m, F_b)
    A = a * cycles  # n_c = A g_c
    k = np.arange(layers + 1, dtype=float)
    sw, swg = pw.above(k / A)  # over columns with n_c >= k
    # layer k (1-based) of a column is removed as far as n_c - (k - 1) in [0, 1]
    per_layer = sw[1:] + A * (swg[:-1] - swg[1:]) - k[:-1] * (sw[:-1] - sw[1:])
    worn_w, worn_wg = pw.above(WORN_LAYERS / A)
    mean_depth = A * worn_wg / worn_w if worn_w > 0 else 0.0
    parts = A * pw.part_sums
    impact = b * cycles * cols.impact_energy
    return Removal(
        parts=parts,
        impact=impact,
        per_layer=per_layer,
        deepest=A * pw.g_max,
        mean_depth=float(mean_depth),
        broken_bonds=BONDS_PER_REMOVED_PARTICLE * float(parts.sum() + impact.sum()),
        reference_force=float(reference),
    )


@dataclass(frozen=True)
class DrawnRemoval:
    """The removal of K parameter draws of a surface law (docs/model.md 13): the parts of
    :class:`Removal` the wear outputs need, with the draws as first axis.

    Attributes
    ----------
    parts : (K, len(PARTS)) particles removed by the quasi-static contacts of each part
    impact : (K, 2) particles removed by the impacts at the entry and the exit
    deepest : (K,) largest number of layers removed from one column
    mean_depth : (K,) mean layers removed over the worn columns
    """

    parts: np.ndarray
    impact: np.ndarray
    deepest: np.ndarray
    mean_depth: np.ndarray

    @property
    def total(self) -> np.ndarray:
        return self.parts.sum(axis=1) + self.impact.sum(axis=1)


def rate_impact_draws(
    field: Any, cycles: float, a: np.ndarray, m: np.ndarray, b: np.ndarray
) -> DrawnRemoval:
    """:func:`rate_impact` for K parameter sets (a_k, m_k, b_k) at once, on one force field
    (the arithmetic of :func:`rate_impact` over a (K, columns) array, equal to it to rounding;
    the per-layer removal and the bonds are not computed; ``b``: the calibration material's,
    scaled here to the field's ring as in :func:`rate_impact`)."""
    a, m, b = (np.asarray(v, float) for v in (a, m, b))
    b = b * impact_coefficient_factor(field.params.ring)  # docs/model.md 16.4
    cols: SurfaceColumns = field.surface
    K = a.size
    if cycles < 1.0:
        zero = np.zeros(K)
        return DrawnRemoval(np.zeros((K, len(PARTS))), np.zeros((K, 2)), zero, zero)
    A = a * cycles  # n_c = A g_c
    if K and np.all(m == m[0]):
        # one exponent for every draw (rate-impact holds m, docs/model.md 13): the powered
        # columns g_c of all draws are one row, so the draws need its part sums once and, for
        # the worn columns g_c >= 0.01 / A_k, its suffix sums (the same columns as the (K,
        # columns) comparison: the same g values; the sums to rounding)
        one = _one_exponent(cols, field.F_b, float(m[0]))
        parts = A[:, None] * one.part_sums[None, :]
        i = np.searchsorted(one.g, WORN_LAYERS / A, side="left")
        worn_w, worn_wg = one.sw[i], one.swg[i]
        with np.errstate(invalid="ignore", divide="ignore"):
            mean_depth = np.where(worn_w > 0, A * worn_wg / worn_w, 0.0)
        deepest = A * one.g_max if cols.force.size else np.zeros(K)
        impact = (b * cycles)[:, None] * cols.impact_energy[None, :]
        return DrawnRemoval(parts, impact, deepest, mean_depth)
    key = ("draws", field.F_b)
    if key not in cols._cache:  # ln(F1 / F_b) and each part's weights, once per field
        with np.errstate(divide="ignore"):
            log_g = np.log(cols.force / field.F_b)
        by_part = np.zeros((cols.force.size, len(PARTS)))
        by_part[np.arange(cols.force.size), cols.part] = cols.weight
        cols._cache[key] = (log_g, by_part, float(log_g.max(initial=-np.inf)))
    log_g, by_part, log_g_max = cols._cache[key]
    g = np.exp(m[:, None] * log_g[None, :])  # (K, columns): (F1 / F_b)^m_k
    parts = A[:, None] * (g @ by_part)
    worn = g >= (WORN_LAYERS / A)[:, None]
    worn_w = worn @ cols.weight
    worn_wg = np.einsum("kc,kc,c->k", worn, g, cols.weight)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_depth = np.where(worn_w > 0, A * worn_wg / worn_w, 0.0)
    deepest = A * np.exp(m * log_g_max) if cols.force.size else np.zeros(K)
    impact = (b * cycles)[:, None] * cols.impact_energy[None, :]
    return DrawnRemoval(parts, impact, deepest, mean_depth)


def _one_exponent(cols: SurfaceColumns, F_b: float, m: float) -> _Powered:
    """The columns powered by one exponent m for :func:`rate_impact_draws`, cached on the
    columns: g_c = exp(m ln(F1_c / F_b)) as in its (K, columns) array, ascending (ties in
    np.argsort's order), with :class:`_Powered`'s suffix and part sums."""
    key = ("draws", F_b, "one", m)
    if key not in cols._cache:
        with np.errstate(divide="ignore"):
            g = np.exp(m * np.log(cols.force / F_b))
        cols._cache[key] = _Powered(cols, m, F_b, g=g, order=np.argsort(g))
    return cols._cache[key]


# ---------------------------------------------------------------------------------------------
# weibull (docs/model.md 11.2)

#: Renewal tables: life times u (in units of the Weibull scale) on a uniform grid up to U_MAX;
#: past it the renewal function's asymptote u / mu + (sigma^2 / mu^2 - 1) / 2 serves.
_U_MAX = 64.0
_U_STEPS = 8192


@dataclass(frozen=True)
class RenewalTable:
    """Renewal function of a Weibull life (shape beta, unit scale) on a uniform grid.

    ``at_least[k - 1](u)`` is the probability that at least k lives have ended by time u (the
    k-fold convolution of the life distribution), ``expected(u)`` their sum, the expected
    number of renewals: here the expected layers removed from a column.
    """

    beta: float
    u: np.ndarray
    expected_grid: np.ndarray
    at_least_grid: np.ndarray  # (layers, grid)
    mean: float
    variance: float

    @property
    def onset(self) -> np.ndarray:
        """(layers,): for each k, the largest grid time at which F^{*k} is still below 1e-15."""
        if not hasattr(self, "_onset"):
            reached = self.at_least_grid > 1e-15
            first = np.where(reached.any(axis=1), np.argmax(reached, axis=1), self.u.size - 1)
            object.__setattr__(self, "_onset", self.u[np.maximum(first - 1, 0)])
        return self._onset

    def expected(self, u: np.ndarray) -> np.ndarray:
        """H(u): interpolated on the grid; below its first step the first two lives'
        series F(u) + u^(2 beta) Gamma(beta+1)^2 / Gamma(2 beta+1) (the density near 0 is
        beta s^(beta-1)); past it the asymptote u/mu + (sigma^2/mu^2 - 1)/2."""
        u = np.asarray(u, float)
        out = np.interp(u, self.u, self.expected_grid)
        small = u < self.u[1]
        if np.any(small):
            beta = self.beta
            two = math.exp(2.0 * math.lgamma(beta + 1.0) - math.lgamma(2.0 * beta + 1.0))
            series = -np.expm1(-(u**beta)) + two * u ** (2.0 * beta)
            out = np.where(small, series, out)
        far = u > self.u[-1]
        asymptote = u / self.mean + 0.5 * (self.variance / self.mean**2 - 1.0)
        return np.where(far, asymptote, out)

    def at_least(self, k: int, u: np.ndarray) -> np.ndarray:
        """P(at least k lives ended by u): exact for k = 1, interpolated on the grid, and past
        it the renewal central limit theorem (count ~ normal, mean u/mu, variance
        u sigma^2/mu^3, with a continuity correction)."""
        u = np.asarray(u, float)
        if k == 1:
            return -np.expm1(-(u**self.beta))
        out = np.interp(u, self.u, self.at_least_grid[k - 1])
        far = u > self.u[-1]
        if np.any(far):
            from scipy.special import ndtr

            mean = u / self.mean
            sd = np.sqrt(np.maximum(u, 1e-300) * self.variance / self.mean**3)
            out = np.where(far, ndtr((mean - (k - 0.5)) / sd), out)
        return out


@functools.lru_cache(maxsize=512)
def renewal_table(beta: float, layers: int = 64) -> RenewalTable:
    """Tabulate the renewal function of a Weibull(beta) life (docs/model.md 11.2).

    F^{*k}(u) = integral F^{*(k-1)}(u - s) dF(s) on a uniform grid (trapezoidal rule in the
    convolution, the cell masses of F exact), by FFT convolution; k up to where F^{*k} is
    below 1e-15 on the whole grid.
    """
    # here, not at module level: scipy.signal (and the scipy.stats it imports) costs each process
    # that imports the model about 1 s of CPU, and only the weibull law's table needs it
    from scipy.signal import fftconvolve

    u = np.linspace(0.0, _U_MAX, _U_STEPS + 1)
    cdf = -np.expm1(-(u**beta))
    mass = np.diff(cdf)  # dF over each cell
    mean = float(gamma_function(1.0 + 1.0 / beta))
    variance = float(gamma_function(1.0 + 2.0 / beta)) - mean**2
    expected = np.zeros_like(u)
    at_least = np.zeros((layers, u.size))
    current = cdf
    k = 1
    while True:
        expected += current
        if k <= layers:
            at_least[k - 1] = current
        if current[-1] < 1e-15 or k > 4 * _U_MAX / mean + 200:
            break
        # F^{*(k+1)}(u_i) = sum_j 1/2 (F^{*k}(u_{i-j}) + F^{*k}(u_{i-j+1})) dF_j
        mid = 0.5 * (current[:-1] + current[1:])
        nxt = np.zeros_like(u)
        nxt[1:] = fftconvolve(mid, mass)[: u.size - 1]
        current = np.clip(nxt, 0.0, 1.0)
        k += 1
    return RenewalTable(beta, u, expected, at_least, mean, variance)


#: Shapes of the tables that :func:`renewal` interpolates between.
BETA_STEP = 0.05


class Renewal:
    """The renewal function of a Weibull life of any shape beta: the table of beta where beta is
    on the grid of step :data:`BETA_STEP`, else interpolated in beta between the tables of its
    two grid neighbours. What is interpolated is the ratio of each quantity to the first life's
    distribution F(u)^k of this very beta (H / F, P_k / F^k): a ratio near 1 where few lives
    have ended and smooth in beta, where H itself, about u^beta there, is not (within 1e-4 of
    the exact table at beta = 2.52: docs/model.md 11.2). The model and the calibration both use
    it, so a fitted beta reproduces the fit's prediction, a least-squares fit sees a function
    continuous in beta, and a fit needs only the tables of the shapes it visits."""

    def __init__(self, beta: float):
        k = beta / BETA_STEP
        lo = math.floor(k + 1e-9)
        self.beta = beta
        self.t = max(k - lo, 0.0)
        self.below = renewal_table(round(lo * BETA_STEP, 10))
        self.above = renewal_table(round((lo + 1) * BETA_STEP, 10)) if self.t > 1e-9 else None
        self.onset = (
            self.below.onset
            if self.above is None
            else np.minimum(self.below.onset, self.above.onset)
        )

    def _blend(self, method: str, power: int, *args) -> np.ndarray:
        low = getattr(self.below, method)(*args)
        if self.above is None:
            return low
        u = np.asarray(args[-1], float)
        high = getattr(self.above, method)(*args)
        with np.errstate(invalid="ignore", divide="ignore"):
            first = [-(np.expm1(-(u**b)) ** power) for b in (self.below.beta, self.above.beta)]
            ratio = (1.0 - self.t) * low / first[0] + self.t * high / first[1]
        mine = -(np.expm1(-(u**self.beta)) ** power)
        return np.where(u > 0, np.nan_to_num(ratio, nan=1.0) * mine, 0.0)

    def expected(self, u: np.ndarray) -> np.ndarray:
        """H(u), the expected lives ended by u."""
        return self._blend("expected", 1, u)

    def at_least(self, k: int, u: np.ndarray) -> np.ndarray:
        """P(at least k lives ended by u)."""
        if k == 1:
            return -np.expm1(-(np.asarray(u, float) ** self.beta))
        return self._blend("at_least", k, k, u)


def renewal_expected(beta: float, u: np.ndarray) -> np.ndarray:
    """H(u) for any shape beta (:class:`Renewal`)."""
    return renewal(beta).expected(u)


@functools.lru_cache(maxsize=256)
def renewal(beta: float) -> Renewal:
    return Renewal(beta)


def weibull(field: Any, cycles: float, numerics: Numerics) -> Removal:
    """Probabilistic failure of exposed particles, renewed layer after layer (docs/model.md
    11.2): expected layers removed from column c, H(u_c) with u_c = (N / N_0) (F1_c/F_b)^(m_w /
    beta) the time in units of the column's Weibull scale; impacts as in rate-impact."""
    n0, beta, mw = numerics.weibull_n0, numerics.weibull_beta, numerics.weibull_exponent
    b = numerics.impact_coefficient_used * impact_coefficient_factor(field.params.ring)  # 16.4
    cols: SurfaceColumns = field.surface
    F_b = field.F_b
    layers = numerics.layers
    # the force whose characteristic life is N: (N / N_0)^beta (F / F_b)^m_w = 1
    reference = F_b * (cycles / n0) ** (-beta / mw) if cycles > 0 else math.inf
    if cycles < 1.0:
        return Removal.nothing(layers, reference)
    table = renewal(beta)
    pw = cols.powered(mw / beta, F_b)
    u = (cycles / n0) * pw.g  # ascending
    n = table.expected(u)
    parts = np.bincount(pw.part, weights=pw.w * n, minlength=len(PARTS))
    per_layer = np.zeros(layers)
    per_layer[0] = float(np.dot(pw.w, table.at_least(1, u)))
    for k in range(2, layers + 1):
        # columns sorted by u: only those past the first grid point where k lives can have
        # ended contribute to layer k (the rest hold under 1e-15 each)
        first = int(np.searchsorted(u, table.onset[k - 1]))
        if first == u.size:
            break  # no column reaches this layer, nor any deeper one
        per_layer[k - 1] = float(np.dot(pw.w[first:], table.at_least(k, u[first:])))
    worn = n >= WORN_LAYERS
    worn_w = float(pw.w[worn].sum())
    mean_depth = float(np.dot(pw.w[worn], n[worn]) / worn_w) if worn_w > 0 else 0.0
    impact = b * cycles * cols.impact_energy
    return Removal(
        parts=parts,
        impact=impact,
        per_layer=per_layer,
        deepest=float(n[-1]) if n.size else 0.0,
        mean_depth=mean_depth,
        broken_bonds=BONDS_PER_REMOVED_PARTICLE * float(parts.sum() + impact.sum()),
        reference_force=float(reference),
    )


# ---------------------------------------------------------------------------------------------
# threshold (docs/model.md 11.3)


def threshold(field: Any, cycles: float, numerics: Numerics) -> Removal:
    """Paper A's bond criterion with a fatigue threshold (docs/model.md 11.3): a particle has
    shed once its largest force after the transfer down the lattice exceeds
    F_th(N) = F_b max(1, N / N_0)^(-1 / k_b). Counts, not expectations; with fluctuation, the
    mean over the samples. The mean depth is the shed volume over the area of the shed surface
    particles (shed layers times h below them)."""
    layers = numerics.layers
    F_th = float(
        fatigue_threshold(field.F_b, cycles, numerics.fatigue_n0, numerics.fatigue_exponent)
    )
    if cycles < 1.0:  # before the first ball pass nothing has loaded the raceway
        return Removal.nothing(layers, F_th)
    envelopes = field.envelopes
    n_samples = envelopes.samples
    envelopes.ensure(F_th)
    shed_layer = np.zeros((n_samples, layers))
    parts = np.zeros((n_samples, len(PARTS)))
    broken = np.zeros(n_samples)
    deepest = np.zeros(n_samples)
    layer_index = np.arange(1, layers + 1)
    race, side = envelopes.raceway, envelopes.side
    n_align = envelopes.local.shape[0] // max(len(envelopes.local_ends), 1)
    w = envelopes.weight
    sets = [
        (PARTS.index("raceway"), race.rows[..., None], race.layer_max, True, w),
        (PARTS.index("side-loaded"), side.rows[..., None], side.layer_max, True, w),
        (PARTS.index("side-other"), side.rows[..., None], side.layer_max, True, w),
    ]
    for j, end in enumerate(envelopes.local_ends):
        local = envelopes.local[j * n_align : (j + 1) * n_align]
        sets.append(
            (PARTS.index(end), local, envelopes.local_layer_max, False, envelopes.local_weight)
        )
    # rows of the contacts transferred (a row shared by copies counts once per contact)
    side_done = side.computed()
    loaded = side_done < side.loaded  # the first contacts of the side set are the loaded edge's
    computed = [
        race.slot[race.computed()],
        side.slot[side_done[loaded]],
        side.slot[side_done[~loaded]],
    ] + [None] * (len(sets) - 3)
    for (part, env, layer_max, periodic, w), idx in zip(sets, computed, strict=True):
        above = layer_max > F_th  # (samples, layers): nothing deeper than these sheds
        depth = np.where(above.any(axis=1), layers - np.argmax(above[:, ::-1], axis=1), 0)
        if not depth.any():
            continue
        idx = np.arange(env.shape[0]) if idx is None else idx
        per_layer = np.zeros((idx.size, n_samples, layers), dtype=np.int64)
        bonds = np.zeros((idx.size, n_samples), dtype=np.int64)
        _kernels.shed_stats(env, idx, F_th, depth, periodic, per_layer, bonds)
        counts = per_layer.sum(axis=0)  # (samples, layers)
        shed_layer += counts * w
        parts[:, part] += counts.sum(axis=1) * w
        broken += bonds.sum(axis=0) * w
        deepest = np.maximum(deepest, np.max(np.where(counts > 0, layer_index, 0), axis=1))
    per_layer_mean = shed_layer.mean(axis=0)
    surface = float(per_layer_mean[0])
    total = float(parts.mean(axis=0).sum())
    return Removal(
        parts=parts.mean(axis=0),
        impact=np.zeros(2),
        per_layer=per_layer_mean,
        deepest=float(deepest.mean()),
        mean_depth=total / surface if surface > 0 else 0.0,
        broken_bonds=float(broken.mean()),
        reference_force=F_th,
    )


#: ``[model] damage_law`` -> the law (every law registered in model.laws).
LAWS: Mapping[str, Any] = laws.LawView(lambda law: law.resolve("function"))


def removal(field: Any, cycles: float, numerics: Numerics) -> Removal:
    """The configured damage law applied to a force field after ``cycles`` passes."""
    return laws.get(numerics.damage_law).resolve("function")(field, cycles, numerics)


__all__ = [
    "LAWS",
    "PARTS",
    "DrawnRemoval",
    "Removal",
    "RenewalTable",
    "SurfaceColumns",
    "rate_impact",
    "rate_impact_draws",
    "removal",
    "Renewal",
    "renewal",
    "renewal_expected",
    "renewal_table",
    "threshold",
    "weibull",
]
