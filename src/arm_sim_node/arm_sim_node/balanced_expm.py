"""Matrix exponential for the plant's exact discretisation: balancing, scaling and squaring
with a degree-12 Taylor polynomial evaluated by Paterson-Stockmeyer (five products, no solve).

Why not scipy.linalg.expm: the drive matrices are badly scaled (1-norm ~2e5 at dt = 1 ms,
from Kf / Jl of the tool roll) though their eigenvalues are modest; balanced once with a
fixed diagonal similarity their norm is ~30-90, and a solve-free polynomial avoids this
machine's slow small LU. The result agrees with scipy to ~1e-13 relative (tests).

`top_rows` / `expm_top_rows`: the same algorithm, bit for bit, for the plant's block matrices
[[A dt, B dt], [0, 0]] (rows n: zero), any leading lane axes. Every power of such a matrix has
zero bottom rows and each polynomial part c [0 I] ones, so only the top n rows are formed:
top(X Y) = top(X) @ full(Y), the full product's first n rows; for a power (zero bottom rows)
X[:, :n] @ top(Y), and for a squaring X[:, :n] @ X plus X's right block (the identity's term).
Each drops only terms that are exactly zero or, added last, exactly the same: OpenBLAS sums
each element over k in order, so the results are the full algorithm's bit for bit
(tests/test_lanes.py checks it on plant matrices; a BLAS that reorders sums would fail it).
Products cost 5/8 (powers, squarings: 25/64) of the full ones in torque mode, elementwise passes
5/8. The plant (`plant.step_matrix`) and the lane batch both use it.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import matrix_balance

__all__ = ["BalancedExpm", "expm_top_rows"]

_TAYLOR = [1.0 / math.factorial(k) for k in range(13)]
_SCALED_NORM = 0.5  # after scaling; the degree-12 remainder is below 0.5^13 / 13! ~ 2e-14


def _squarings(norm: float) -> int:
    return max(0, int(math.ceil(math.log2(norm / _SCALED_NORM)))) if norm > _SCALED_NORM else 0


class BalancedExpm:
    """exp(M) for matrices with the sparsity and scale of `template` (balanced once, reused)."""

    def __init__(self, template: np.ndarray):
        _, (scale, _) = matrix_balance(template, permute=False, separate=True)
        self.scale = scale
        self._outer = np.outer(1.0 / scale, scale)  # D^-1 M D, elementwise
        self._unscale = np.outer(scale, 1.0 / scale)
        self._eye = np.eye(template.shape[0])
        self._work: dict = {}

    def __call__(self, m: np.ndarray) -> np.ndarray:
        a = m * self._outer
        norm = np.abs(a).sum(axis=0).max()
        s = max(0, int(math.ceil(math.log2(norm / _SCALED_NORM)))) if norm > _SCALED_NORM else 0
        if s:
            a = a * (0.5**s)
        c = _TAYLOR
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

    def top_rows(self, top: np.ndarray) -> np.ndarray:
        """exp(m)[:n] for m = [top; 0] (top n x N): ``self(m)[:n]`` bit for bit."""
        return expm_top_rows(top, self._outer, self._unscale, self._work)


def expm_top_rows(
    top: np.ndarray, outer: np.ndarray, unscale: np.ndarray, work: dict | None = None
) -> np.ndarray:
    """exp(m)[..., :n, :] for m = [top; 0], top (..., n, N), balanced by `outer` and `unscale`
    (each lane's BalancedExpm scaling, N x N, broadcast over the lanes), each lane with its own
    squaring count: `BalancedExpm.__call__` lane by lane, top rows only. `work` caches buffers."""
    lead, (n, size) = top.shape[:-2], top.shape[-2:]
    key = (lead, n, size)
    bufs = None if work is None else work.get(key)
    if bufs is None:
        eye_bottom = np.zeros((size - n, size))
        eye_bottom[:, n:] = np.eye(size - n)
        # full() operands: [top; bottom] with the bottom rows every power / polynomial part has
        bufs = {name: np.zeros(lead + (size, size)) for name in ("b2", "inner")}
        bufs["b2"][..., n:, :] = _TAYLOR[8] * eye_bottom
        bufs["inner"][..., n:, :] = _TAYLOR[4] * eye_bottom
        bufs["ident"] = np.eye(n, size)
        bufs["c4I"], bufs["c8I"] = _TAYLOR[4] * bufs["ident"], _TAYLOR[8] * bufs["ident"]
        if work is not None:
            work[key] = bufs
    a = top * outer[..., :n, :]
    norm = np.abs(a).sum(axis=-2).max(axis=-1)
    s = np.array([_squarings(x) for x in np.ravel(norm)], dtype=int).reshape(np.shape(norm))
    if lead == ():
        if s:
            a = a * (0.5 ** int(s))
    elif s.any():
        a = a * (0.5**s)[..., None, None]
    c = _TAYLOR
    ident = bufs["ident"]
    b2_full, inner_full = bufs["b2"], bufs["inner"]
    # powers: full(X) has zero bottom rows, so top(X Y) = X[:, :n] @ top(Y) (the same sums
    # without the trailing zero terms; bit for bit here, tested)
    a2 = a[..., :n] @ a
    a3 = a2[..., :n] @ a
    a4 = a2[..., :n] @ a2
    # The three sums of __call__, left to right as there, accumulated in place: c[0] = c[1] = 1
    # (1 x = x exactly), c I precomputed, a + b = b + a in IEEE arithmetic: the same roundings.
    tmp = np.empty_like(a)
    b0 = ident + a
    for coef, power in ((c[2], a2), (c[3], a3)):
        b0 += np.multiply(power, coef, out=tmp)
    b1 = np.multiply(a, c[5])
    b1 += bufs["c4I"]
    for coef, power in ((c[6], a2), (c[7], a3)):
        b1 += np.multiply(power, coef, out=tmp)
    b2 = b2_full[..., :n, :]
    np.multiply(a, c[9], out=b2)
    b2 += bufs["c8I"]
    for coef, power in ((c[10], a2), (c[11], a3), (c[12], a4)):
        b2 += np.multiply(power, coef, out=tmp)
    np.add(b1, np.matmul(a4, b2_full, out=tmp), out=inner_full[..., :n, :])
    r = b0 + a4 @ inner_full
    for k in range(int(np.max(s)) if np.size(s) else 0):
        if lead == () or bool((s > k).all()):
            r = _square_top(r, n)
        else:
            idx = s > k
            r[idx] = _square_top(r[idx], n)
    return r * unscale[..., :n, :]


def _square_top(r: np.ndarray, n: int) -> np.ndarray:
    """top(R R) for R = [r; 0 I]: r[:, :n] @ r, plus r's own right block (the identity's term,
    added last with the exact factor 1 as the full product's sum adds it: bit for bit, tested)."""
    out = r[..., :n] @ r
    out[..., n:] += r[..., n:]
    return out
