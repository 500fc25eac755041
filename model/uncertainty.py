"""The calibration's uncertainty carried through the damage law (docs/model.md 13).

A surface law's parameters come from a least-squares fit on log wear (``model.calibration``)
with the covariance C = s^2 (J^T J)^-1 in the fit's coordinates (ln a, m, ln b for
``rate-impact``; ln N_0, beta, m_w, ln b for ``weibull``) and s^2 on nu = n - p degrees of
freedom. ``[model] uncertainty_samples = K`` draws K parameter sets from the multivariate t with
nu degrees of freedom about the configured values,

    theta_k = theta_hat + L z_k sqrt(nu / w_k),   z_k ~ N(0, I),  w_k ~ chi^2(nu),  L L^T = C,

which is the distribution of the estimate of a linear model with normal errors and unknown
variance (a normal with C ignores that s^2 itself is estimated from three residuals and covers
too little). Draws outside the fit's bounds are drawn again (a truncated t). Coordinates with
no variance (held in the fit, or at a bound) keep their configured values exactly.

The draws depend only on the law, its values, the covariance, K and ``uncertainty_seed``: every
point of a sweep or a study uses the same K draws (common random numbers), so the bands of
neighbouring points compare and a statistic over the draws is smooth in the design.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

from groovewear.model import laws
from groovewear.model.outputs import QUANTILES
from groovewear.model.parameters import Numerics

__all__ = [
    "QUANTILES",
    "LawDistribution",
    "band",
    "draw_values",
    "law_distribution",
    "parameter_draws",
]

#: Draws outside the fit's bounds are redrawn in at most this many rounds.
_MAX_ROUNDS = 200


@dataclass(frozen=True)
class LawDistribution:
    """The distribution of a surface law's parameters.

    Attributes
    ----------
    law : the damage law
    names : its ``[model]`` keys (the registry's ``model.laws.Law.keys``)
    log : whether each fit coordinate is the log of its key's value
    centre : (p,) the configured values in fit coordinates
    covariance : (p, p) their covariance in fit coordinates
    dof : degrees of freedom nu of the multivariate t
    lower, upper : (p,) the fit's bounds in fit coordinates (``model.laws.Law.bounds``)
    """

    law: str
    names: tuple[str, ...]
    log: tuple[bool, ...]
    centre: np.ndarray
    covariance: np.ndarray
    dof: int
    lower: np.ndarray
    upper: np.ndarray

    @property
    def free(self) -> np.ndarray:
        """(p,) the coordinates that are drawn: those with variance and a finite centre."""
        return (np.diag(self.covariance) > 0) & np.isfinite(self.centre)


def law_distribution(numerics: Numerics) -> LawDistribution:
    """The distribution of ``numerics``' damage law parameters: centred on its values, with its
    ``covariance`` and ``covariance_dof`` or, where those are None, the shipped fit's
    (the registry's ``model.laws.Law.covariance``), truncated to the registry's bounds.

    Raises
    ------
    ValueError
        The law has no covariance (``threshold``), or the covariance is not p x p.
    """
    law = numerics.damage_law
    spec = laws.get(law)
    if spec.covariance is None:
        drawable = [name for name, other in laws.LAWS.items() if other.covariance is not None]
        raise ValueError(
            f"damage law {law!r} has no calibrated covariance to draw from; "
            f"uncertainty_samples needs one of {', '.join(drawable)}"
        )
    shipped = spec.shipped_covariance(numerics.geometry_evolution)  # docs/model.md 17.4
    cov = np.array(
        numerics.covariance if numerics.covariance is not None else shipped["covariance"], float
    )
    dof = numerics.covariance_dof if numerics.covariance_dof is not None else shipped["dof"]
    log = spec.log
    values = spec.values(numerics)
    if cov.shape != (len(values), len(values)):
        raise ValueError(
            f"covariance: must be {len(values)} x {len(values)} for {law}, got {cov.shape}"
        )
    with np.errstate(divide="ignore"):
        centre = np.array([math.log(v) if lg and v > 0 else (-math.inf if lg else v)
                           for v, lg in zip(values, log, strict=True)])  # fmt: skip
    lower, upper = (np.asarray(b, float) for b in spec.bounds)  # the fit's bounds
    return LawDistribution(law, spec.keys, log, centre, cov, int(dof), lower, upper)


def draw_values(dist: LawDistribution, samples: int, seed: int) -> np.ndarray:
    """(samples, p) parameter values (the keys' units, in the order of ``dist.names``) drawn
    from the truncated multivariate t of ``dist``; reproducible from ``seed``.

    Raises
    ------
    ValueError
        The bounds reject nearly every draw (a centre far outside them).
    """
    free = dist.free
    p = dist.centre.size
    theta = np.tile(np.where(np.isfinite(dist.centre), dist.centre, 0.0), (samples, 1))
    if free.any():
        sub = dist.covariance[np.ix_(free, free)]
        eigval, eigvec = np.linalg.eigh(sub)
        root = eigvec * np.sqrt(np.maximum(eigval, 0.0))  # root @ root.T = sub
        rng = np.random.default_rng(seed)
        lo, hi = dist.lower[free], dist.upper[free]
        accepted = np.empty((0, int(free.sum())))
        for _ in range(_MAX_ROUNDS):
            z = rng.standard_normal((samples, int(free.sum())))
            w = rng.chisquare(dist.dof, samples) / dist.dof
            x = dist.centre[free] + (z @ root.T) / np.sqrt(w)[:, None]
            inside = np.all((x > lo) & (x < hi), axis=1)
            accepted = np.concatenate([accepted, x[inside]])
            if len(accepted) >= samples:
                break
        else:
            raise ValueError(
                f"{dist.law}: the fit's bounds reject nearly every draw of its parameters"
            )
        theta[:, free] = accepted[:samples]
    out = np.empty((samples, p))
    for j in range(p):
        if free[j]:
            out[:, j] = np.exp(theta[:, j]) if dist.log[j] else theta[:, j]
        else:  # held: the configured value exactly
            out[:, j] = math.exp(dist.centre[j]) if dist.log[j] else dist.centre[j]
    return out


@functools.lru_cache(maxsize=64)
def parameter_draws(numerics: Numerics) -> tuple[Numerics, ...]:
    """The ``uncertainty_samples`` parameter sets of ``numerics``' law (docs/model.md 13): each
    a copy of ``numerics`` with the drawn values and no draws of its own. Cached: every point
    with these numerics gets the same draws."""
    dist = law_distribution(numerics)
    values = draw_values(dist, numerics.uncertainty_samples, numerics.uncertainty_seed)
    base = replace(numerics, uncertainty_samples=0)
    return tuple(
        replace(base, **{name: float(v) for name, v in zip(dist.names, row, strict=True)})
        for row in values
    )


def band(draws: np.ndarray) -> np.ndarray:
    """The :data:`QUANTILES` of per-draw values ``(K, ...)`` over the draws, as ``(..., 3)``."""
    q = np.quantile(np.asarray(draws, float), QUANTILES, axis=0)
    return np.moveaxis(q, 0, -1)
