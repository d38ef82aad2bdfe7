"""Polynomial pole placement: the Diophantine equation a x + b y = c solved by a Sylvester matrix.

One solver serves the continuous (s) and the discrete (z) model-following designs of SPEC
section 4 (Astrom & Wittenmark; thesis Eqs. 3.14-3.24, 3.42-3.44). Polynomials are numpy
coefficient arrays, highest power first.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

__all__ = [
    "DesignError",
    "trim",
    "polymul",
    "sylvester_matrix",
    "solve_diophantine",
    "tustin_polynomials",
]


class DesignError(ValueError):
    """A pole-placement design that cannot be used; the message says why."""


def trim(p) -> np.ndarray:
    """Drop leading zero coefficients (keeps at least one)."""
    p = np.atleast_1d(np.asarray(p, dtype=float))
    nz = np.flatnonzero(p)
    return p[nz[0] :] if nz.size else p[-1:]


def polymul(a, b) -> np.ndarray:
    """The product of two polynomials, as ``np.polymul``: the convolution of the two after their
    leading zeros are dropped (the same values, bit for bit). ``np.polymul`` builds two
    ``np.poly1d`` for that, about 50 times the cost of the convolution on these short
    polynomials; the design code multiplies thousands of them."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.ndim != 1 or a.size == 0 or a[0] == 0.0:
        a = trim(a)
    if b.ndim != 1 or b.size == 0 or b[0] == 0.0:
        b = trim(b)
    return np.convolve(a, b)


@lru_cache(maxsize=8)
def _tustin_factors(n: int) -> tuple[np.ndarray, ...]:
    """(z - 1)^k (z + 1)^(n - k) for k = 0..n, highest power first (read-only)."""
    zm1, zp1 = np.array([1.0, -1.0]), np.array([1.0, 1.0])
    pow_m = [np.array([1.0])]
    pow_p = [np.array([1.0])]
    for _ in range(n):
        pow_m.append(polymul(pow_m[-1], zm1))
        pow_p.append(polymul(pow_p[-1], zp1))
    out = tuple(polymul(pow_m[k], pow_p[n - k]) for k in range(n + 1))
    for f in out:
        f.flags.writeable = False
    return out


def sylvester_matrix(a: np.ndarray, b: np.ndarray, deg_x: int, deg_y: int) -> np.ndarray:
    """Matrix S with S @ [x; y] = coefficients of a x + b y (highest first), deg a x = deg_x + deg
    a."""
    a, b = trim(a), trim(b)
    rows = max(len(a) - 1 + deg_x, len(b) - 1 + deg_y) + 1
    cols = []
    for k in range(deg_x + 1):  # x_k multiplies a * s^(deg_x - k)
        col = np.zeros(rows)
        shift = deg_x - k
        col[rows - len(a) - shift : rows - shift] = a
        cols.append(col)
    for k in range(deg_y + 1):
        col = np.zeros(rows)
        shift = deg_y - k
        col[rows - len(b) - shift : rows - shift] = b
        cols.append(col)
    return np.column_stack(cols)


def solve_diophantine(
    a, b, c, deg_x: int, deg_y: int, cond_limit: float = 1e13
) -> tuple[np.ndarray, np.ndarray]:
    """Solve a x + b y = c for x (degree deg_x) and y (degree deg_y).

    Raises DesignError when the Sylvester matrix is not square, is singular (a and b share a
    root, so the poles cannot be placed) or is too ill-conditioned to trust.
    """
    a, b, c = trim(a), trim(b), trim(c)
    syl = sylvester_matrix(a, b, deg_x, deg_y)
    n_rows, n_cols = syl.shape
    if n_rows != n_cols:
        raise DesignError(
            f"Sylvester matrix is {n_rows}x{n_cols}: degrees deg x={deg_x}, deg y={deg_y} do not "
            f"fit deg c={len(c) - 1}"
        )
    if len(c) > n_rows:
        raise DesignError(f"deg c = {len(c) - 1} exceeds deg(a x + b y) = {n_rows - 1}")
    rhs = np.zeros(n_rows)
    rhs[n_rows - len(c) :] = c
    # column scaling keeps the condition number meaningful across very different magnitudes
    scale = np.linalg.norm(syl, axis=0)
    if np.any(scale == 0.0):
        raise DesignError("Sylvester matrix is singular: a zero polynomial")
    scaled = syl / scale
    cond = np.linalg.cond(scaled)
    if not np.isfinite(cond) or cond > cond_limit:
        raise DesignError(
            f"Sylvester matrix is singular (condition {cond:.3g}): a and b share a root, the "
            f"poles cannot be placed"
        )
    sol = np.linalg.solve(scaled, rhs) / scale
    return sol[: deg_x + 1], sol[deg_x + 1 :]


def tustin_polynomials(num_s, den_s, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Tustin substitution s = (2/h)(z - 1)/(z + 1) of num_s/den_s (Eq. 3.37), deg num_s <= deg
    den_s.

    Both results are multiplied by (z + 1)^deg(den_s); a relative degree r leaves r zeros at z =
    -1.
    """
    num_s, den_s = trim(num_s), trim(den_s)
    n = len(den_s) - 1
    k_fac = 2.0 / h
    factors = _tustin_factors(n)  # (z - 1)^k (z + 1)^(n - k), computed once per degree

    def convert(p):
        out = np.zeros(n + 1)  # always n + 1 coefficients (leading ones may be zero)
        deg = len(p) - 1
        for i, coef in enumerate(p):
            k = deg - i  # power of s
            out = out + coef * k_fac**k * factors[k]  # np.polyadd of equal lengths: the same sum
        return out

    return convert(num_s), convert(den_s)
