"""p*, the probability of starting a training episode from a bug state (the paper's formula).

Over the returns r_1..r_k of the last k training episodes from ordinary starts:

    r̂_i = r_i / M,   Δ = mean_i |r̂_{i+1} − r̂_i|,   p* = α(1 − Δ) clipped to [0, α].

Stable returns (small Δ) give a large p*: the policy has settled, so it is
time to train on its bugs; jumpy returns give a small one.

The normalisation M (``train.pstar_normalisation``):

- ``paper`` (default): M = max_j r_j, literally. When M < 0 the division
  flips the signs, but Δ, a mean of absolute differences, is still
  mean |r_{i+1} − r_i| / |M|. M = 0 is undefined in the paper; we take its
  limit M → 0: Δ = 0 if all returns are equal (perfectly stable, p* = α),
  Δ = ∞ otherwise (p* = 0).
- ``max_abs``: M = max_j |r_j|. Equal to ``paper`` whenever the largest
  return is also the largest in magnitude (in particular when all returns
  are >= 0); keeps r̂ in [−1, 1], so a policy whose returns are all negative
  but steady gets a large p*. All-zero returns give Δ = 0.

With fewer than two returns Δ is undefined and p* is 0 (no evidence yet:
train normally).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

NORMALISATIONS = ("paper", "max_abs")


def scale(returns: Sequence[float], normalisation: str = "paper") -> float:
    """M, the divisor of the normalised returns r̂_i = r_i / M."""
    if normalisation not in NORMALISATIONS:
        raise ValueError(f"normalisation must be one of {NORMALISATIONS}, got {normalisation!r}")
    r = np.asarray(returns, dtype=np.float64)
    if not r.size:
        return 0.0
    return float(np.max(r) if normalisation == "paper" else np.max(np.abs(r)))


def normalised(returns: Sequence[float], normalisation: str = "paper") -> np.ndarray:
    """r̂_i = r_i / M; raises ``ZeroDivisionError`` when M = 0 (see ``delta``)."""
    r = np.asarray(returns, dtype=np.float64)
    m = scale(r, normalisation)
    if m == 0:
        raise ZeroDivisionError("r̂ = r / M is undefined: M = 0")
    return r / m


def delta(returns: Sequence[float], normalisation: str = "paper") -> float:
    """Δ: the mean absolute change between consecutive normalised returns (needs two or more).

    M = 0: Δ = 0 if all returns are equal, else ∞ (the limit M → 0).
    """
    if len(returns) < 2:
        raise ValueError(f"Δ needs at least 2 returns, got {len(returns)}")
    r = np.asarray(returns, dtype=np.float64)
    if scale(r, normalisation) == 0:
        return 0.0 if np.all(r == r[0]) else float("inf")
    return float(np.mean(np.abs(np.diff(normalised(r, normalisation)))))


def p_star(returns: Sequence[float], alpha: float, normalisation: str = "paper") -> float:
    """p* = α(1 − Δ) clipped to [0, α]; 0 with fewer than two returns."""
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"α must be in [0, 1], got {alpha}")
    if len(returns) < 2:
        return 0.0
    return float(np.clip(alpha * (1.0 - delta(returns, normalisation)), 0.0, alpha))
