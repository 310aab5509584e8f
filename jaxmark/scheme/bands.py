"""The detector's two degree bands (paper eqs 40-41) and the layout checks they need.

L_L = {1 <= n <= N_L} and L_H = {N_L < n <= N_H}, restricted to n + m even (mirror
symmetry), (0, 0) never. The detection ratio, the batch kernel and the tuner all take
their coefficients from here, so that they test the same ones.
"""

from __future__ import annotations

import math

import numpy as np

from jaxmark.scheme import keys as _keys

__all__ = ["band_masks", "check_bands", "n_max_from"]


def n_max_from(n_coef: int) -> int:
    n_max = math.isqrt(int(n_coef)) - 1
    if (n_max + 1) ** 2 != n_coef:
        raise ValueError(f"last axis must have (n_max+1)^2 entries, got {n_coef}")
    return n_max


def check_bands(n_low, n_high, n_max):
    for name, val in (("n_low", n_low), ("n_high", n_high)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)):
            raise TypeError(f"{name} must be an int")
    if not 1 <= n_low <= n_high <= n_max:
        raise ValueError(
            f"need 1 <= n_low <= n_high <= n_max, got n_low={n_low}, n_high={n_high}, n_max={n_max}"
        )


def band_masks(n_max: int, n_low: int, n_high: int) -> tuple[np.ndarray, np.ndarray]:
    """Boolean (n_coef,) masks of L_L and L_H (eqs 40-41) restricted to n + m even.

    L_L: 1 <= n <= n_low; L_H: n_low < n <= n_high. (0, 0) is in neither.
    """
    check_bands(n_low, n_high, n_max)
    n, _ = _keys.degree_order(n_max)
    used = _keys.watermark_mask(n_max)
    return used & (n <= n_low), used & (n > n_low) & (n <= n_high)
