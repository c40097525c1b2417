"""Bayesian inverse reinforcement learning over the human's health weight (spec §5).

The posterior over the grid W = {0, 1/(G−1), …, 1} is kept in log space (rows = participants):
L(w) = τ + (1 − τ)·q_{aʰ}(w) if aʰ = aʳ, else (1 − τ)·q_{aʰ}(w); b ← normalise(b · L).
τ is the participant's most recent trust rating *before* the choice, never an oracle trust.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import betaln, logsumexp

from trustgame.engine.behavior import log_q


def weight_grid(size: int) -> np.ndarray:
    """The grid of candidate health weights, 0..1 inclusive."""
    if size < 2:
        raise ValueError(f"grid_size: must be an integer ≥ 2 (got {size!r})")
    return np.linspace(0.0, 1.0, size)


def log_prior(grid: np.ndarray, beta: tuple[float, float] | None = None) -> np.ndarray:
    """Normalised log prior over the grid: uniform, or Beta(a, b) evaluated at the (clipped) grid points."""
    if beta is None:
        return np.full(grid.shape, -np.log(grid.size))
    a, b = beta
    g = np.clip(grid, 1e-3, 1 - 1e-3)
    lp = (a - 1) * np.log(g) + (b - 1) * np.log1p(-g) - betaln(a, b)
    return lp - logsumexp(lp)


def log_likelihood(grid: np.ndarray, d: ArrayLike, recommendation: ArrayLike, action: ArrayLike,
                   tau: ArrayLike, kappa: float, hl: float, tc: float) -> np.ndarray:
    """log L(w) for each row (participant) and grid point: shape (R, G)."""
    d = np.asarray(d, float)[:, None]
    rec = np.asarray(recommendation)[:, None]
    act = np.asarray(action)[:, None]
    tau = np.asarray(tau, float)[:, None]
    lq0, lq1 = log_q(grid[None, :], d, kappa, hl, tc)
    lq_act = np.where(act == 1, lq1, lq0)
    log_disuse = np.log1p(-tau) + lq_act
    agreed = np.logaddexp(np.log(tau), log_disuse)
    return np.where(act == rec, agreed, log_disuse)


def update(log_post: np.ndarray, grid: np.ndarray, d: ArrayLike, recommendation: ArrayLike, action: ArrayLike,
           tau: ArrayLike, kappa: float, hl: float, tc: float) -> np.ndarray:
    """One Bayesian update of the (R, G) log posterior; returns a new normalised log posterior."""
    lp = log_post + log_likelihood(grid, d, recommendation, action, tau, kappa, hl, tc)
    return lp - logsumexp(lp, axis=1, keepdims=True)


def posterior(log_post: np.ndarray) -> np.ndarray:
    """Probabilities from a normalised log posterior."""
    return np.exp(log_post)


def posterior_mean(log_post: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """ŵ: the posterior mean, the estimate used everywhere (spec §5).

    An elementwise product and row sum, not ``@``: BLAS may sum differently for different batch shapes,
    and a row must give the same ŵ alone or in a batch.
    """
    return (np.exp(log_post) * grid).sum(axis=-1)
