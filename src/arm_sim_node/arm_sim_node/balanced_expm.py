"""Matrix exponential for the plant's exact discretisation: balancing, then scaling and squaring
with Bader, Blanes and Casas's degree-18 Taylor approximant T18 (five products, no solve).

Why not scipy.linalg.expm: the drive matrices are badly scaled (1-norm ~2e5 at dt = 1 ms,
from Kf / Jl of the tool roll) though their eigenvalues are modest; balanced once with a
fixed diagonal similarity their norm is ~30-90, and a solve-free polynomial avoids this
machine's slow small LU. The result agrees with scipy to ~1e-13 relative (tests).

T18: P. Bader, S. Blanes, F. Casas, "Computing the matrix exponential with an optimized Taylor
polynomial approximation", Mathematics 7 (2019) 1174, Eq. (14)-(15); the coefficients as
PyTorch's `compute_T18` carries them. It equals the Taylor polynomial to degree 18, so its
backward error is a power series from degree 19 and stays below the unit roundoff while the
scaled matrix's alpha_p(A) = max(||A^p||^(1/p), ||A^(p+1)||^(1/(p+1))) <= THETA18 (Al-Mohy and
Higham, SIAM J. Matrix Anal. Appl. 31 (2009) 970, Thm 4.2: valid for p(p-1) <= 19). The plant's
blocks are far from normal, so alpha is below the 1-norm: with the powers' norms it saves a
squaring (`squarings`). The degree-12 Paterson-Stockmeyer polynomial this replaced needed 4
squarings on a torque-mode block where T18 needs 2: 9 products against 7.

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

__all__ = ["T18", "THETA18", "squarings", "BalancedExpm"]

# T18's coefficients, rows B1..B5, columns (I, A, A^2, A^3, A^6):
# A9 = B1 B5 + B4, T18 = B2 + (B3 + A9) A9
T18 = np.array(
    [
        [0.0, -1.00365581030144618291e-01, -8.02924648241156932449e-03,
         -8.92138498045729985177e-04, 0.0],
        [0.0, 3.97849749499645077844e-01, 1.36783778460411720168e00,
         4.98289622525382669416e-01, -6.37898194594723280150e-04],
        [-1.09676396052962061844e01, 1.68015813878906206114e00, 5.71779846478865511061e-02,
         -6.98210122488052056106e-03, 3.34975017086070470649e-05],
        [-9.04316832390810593223e-02, -6.76404519071381882256e-02, 6.75961301770459654925e-02,
         2.95552570429315521194e-02, -1.39180257516060693404e-05],
        [0.0, 0.0, -9.23364619367118555360e-02, -1.69364939002081722752e-02,
         -1.40086798182036094347e-05],
    ]
)  # fmt: skip
THETA18 = 1.090863719290036  # the largest alpha(A) with T18's backward error below 2^-53


def squarings(norm1: float, norm2: float, norm3: float) -> int:
    """How many squarings s put alpha(A / 2^s) within THETA18, from the 1-norms of A, A^2, A^3:
    ||A^4|| <= min(||A^2||^2, ||A^3|| ||A||), ||A^5|| <= ||A^2|| ||A^3||; alpha_3 or alpha_4,
    whichever bound is smaller. Plain math, so the compiled kernel compiles this same function."""
    d3 = norm3 ** (1.0 / 3.0)
    d4 = min(norm2**0.5, (norm3 * norm1) ** 0.25)
    d5 = (norm2 * norm3) ** 0.2
    alpha = min(max(d3, d4), max(d4, d5))
    if not alpha > THETA18:  # NaN too: s = 0, and the NaN reaches the result
        return 0
    return int(math.ceil(math.log2(alpha / THETA18)))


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
        a2 = a @ a
        a3 = a2 @ a
        s = self.squarings(a, a2, a3)
        # powers of two: exactly the powers of a / 2^s
        a, a2, a3 = a * 0.5**s, a2 * 0.25**s, a3 * 0.125**s
        a6 = a3 @ a3
        b = [c[0] * self._eye + c[1] * a + c[2] * a2 + c[3] * a3 + c[4] * a6 for c in T18]
        a9 = b[0] @ b[4] + b[3]
        r = b[1] + (b[2] + a9) @ a9
        for _ in range(s):
            r = r @ r
        return r * self._unscale

    @staticmethod
    def squarings(a: np.ndarray, a2: np.ndarray, a3: np.ndarray) -> int:
        """`squarings` for the balanced a and its powers."""
        return squarings(*(float(np.abs(x).sum(axis=0).max()) for x in (a, a2, a3)))
