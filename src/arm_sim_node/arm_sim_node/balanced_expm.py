"""Matrix exponential for the plant's exact discretisation: balancing, scaling and squaring
with a degree-12 Taylor polynomial evaluated by Paterson-Stockmeyer (five products, no solve).

Why not scipy.linalg.expm: the drive matrices are badly scaled (1-norm ~2e5 at dt = 1 ms,
from Kf / Jl of the tool roll) though their eigenvalues are modest; balanced once with a
fixed diagonal similarity their norm is ~30-90, and a solve-free polynomial avoids this
machine's slow small LU. The result agrees with scipy to ~1e-13 relative (tests).

The plant steps with the same algorithm compiled (`plant_kernels.discretise`) for its block
matrices [[A dt, B dt], [0, 0]] (rows n: zero): every power of such a matrix has zero bottom
rows and each polynomial part c [0 I] ones, so only the top n rows are formed, every product
contracting over the n states only (top(X Y) = X[:, :n] @ top(Y) + c X[:, n:] on the right
block). That reorders a few sums: it agrees with this module to ~1e-13 of the largest entry
(tests/test_lanes.py). This module balances each mode's first block
(`FlexibleArmPlant.kernel_constants`) and is the reference the compiled one is tested against.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import matrix_balance

__all__ = ["TAYLOR", "SCALED_NORM", "BalancedExpm"]

TAYLOR = np.array([1.0 / math.factorial(k) for k in range(13)])  # 1/k!, the kernel's too
SCALED_NORM = 0.5  # after scaling; the degree-12 remainder is below 0.5^13 / 13! ~ 2e-14


class BalancedExpm:
    """exp(M) for matrices with the sparsity and scale of `template` (balanced once, reused)."""

    def __init__(self, template: np.ndarray):
        _, (scale, _) = matrix_balance(template, permute=False, separate=True)
        self.scale = scale
        self._outer = np.outer(1.0 / scale, scale)  # D^-1 M D, elementwise
        self._unscale = np.outer(scale, 1.0 / scale)
        self._eye = np.eye(template.shape[0])

    def __call__(self, m: np.ndarray) -> np.ndarray:
        a = m * self._outer
        norm = np.abs(a).sum(axis=0).max()
        s = max(0, int(math.ceil(math.log2(norm / SCALED_NORM)))) if norm > SCALED_NORM else 0
        if s:
            a = a * (0.5**s)
        c = TAYLOR
        ident = self._eye
        a2 = a @ a
        a3 = a2 @ a
        a4 = a2 @ a2
        b0 = c[0] * ident + c[1] * a + c[2] * a2 + c[3] * a3
        b1 = c[4] * ident + c[5] * a + c[6] * a2 + c[7] * a3
        b2 = c[8] * ident + c[9] * a + c[10] * a2 + c[11] * a3 + c[12] * a4
        r = b0 + a4 @ (b1 + a4 @ b2)
        for _ in range(s):
            r = r @ r
        return r * self._unscale
