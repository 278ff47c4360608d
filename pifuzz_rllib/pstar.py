"""p*, the probability of starting a training episode from a bug state (the paper's formula).

Over the returns r_1..r_k of the last k training episodes from ordinary starts:

    r̂_i = r_i / max_j r_j,   Δ = mean_i |r̂_{i+1} − r̂_i|,   p* = α(1 − Δ) clipped to [0, α].

Stable returns (small Δ) give a large p*: the policy has settled, so it is
time to train on its bugs; jumpy returns give a small one.

**Normalisation when returns are negative.** Dividing by ``max r`` breaks
when ``max r <= 0`` (LunarLander and BipedalWalker returns often are): the
sign flips or the division is by zero. We divide by the largest *magnitude*
instead:

    r̂_i = r_i / max_j |r_j|.

This is the paper's formula whenever the largest return is also the largest
in magnitude (in particular whenever all returns are >= 0), keeps r̂ in
[−1, 1] and is invariant to the scale of the rewards, like the paper's. If
every return is 0 the returns are perfectly stable: Δ = 0. With fewer than
two returns Δ is undefined and p* is 0 (no evidence yet: train normally).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def normalised(returns: Sequence[float]) -> np.ndarray:
    """r̂_i = r_i / max_j |r_j| (all zeros stay zeros)."""
    r = np.asarray(returns, dtype=np.float64)
    scale = np.max(np.abs(r)) if r.size else 0.0
    return r / scale if scale > 0 else np.zeros_like(r)


def delta(returns: Sequence[float]) -> float:
    """Δ: the mean absolute change between consecutive normalised returns (needs two or more)."""
    if len(returns) < 2:
        raise ValueError(f"Δ needs at least 2 returns, got {len(returns)}")
    return float(np.mean(np.abs(np.diff(normalised(returns)))))


def p_star(returns: Sequence[float], alpha: float) -> float:
    """p* = α(1 − Δ) clipped to [0, α]; 0 with fewer than two returns."""
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"α must be in [0, 1], got {alpha}")
    if len(returns) < 2:
        return 0.0
    return float(np.clip(alpha * (1.0 - delta(returns)), 0.0, alpha))
