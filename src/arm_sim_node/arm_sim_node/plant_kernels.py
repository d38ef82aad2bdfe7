"""The plant's two hot loops compiled (numba), over any number of lanes: the exact
discretisation (every inertia refresh) and the 1 ms tick.

The single plant (`plant.FlexibleArmPlant`) is the one-lane case of the lanes
(`lanes.PlantLanes`): both call these functions, so a lane equals its single run bit for bit
whatever batch it runs in. The exponential is balanced_expm.py's algorithm (its constants and
squaring count), every product contracting over the states only (so a few sums in another
order: within 1e-12 of it, tests/test_lanes.py); the matrix products are BLAS dgemm/dgemv
(scipy's, called with row strides, so no slice is copied). Why compiled: in numpy a lane's
refresh made ~40 array passes and calls, ~2x its BLAS time, and a tick ~15 calls of ~1 us each
(see docs/speed.md).

Arrays are C-contiguous float64 with the lane axis first; every output is written in place.
"""

from __future__ import annotations

import numpy as np
from llvmlite import binding
from numba import njit, types
from numba.extending import get_cython_function_address

from .balanced_expm import T18, squarings

__all__ = ["discretise", "tick", "STEPPED", "BAD_COMMAND", "LEFT_SCREEN"]


def _blas(name: str, n_args: int):
    """scipy's BLAS `name` as an external symbol: resolved when the module loads, so the
    compiled kernels can be cached on disk (a ctypes pointer would be baked into them)."""
    symbol = f"rrcsim_{name}"
    binding.add_symbol(symbol, get_cython_function_address("scipy.linalg.cython_blas", name))
    return types.ExternalFunction(symbol, types.void(*([types.voidptr] * n_args)))


_dgemm = _blas("dgemm", 13)
_dgemv = _blas("dgemv", 11)


@njit(cache=True)
def _mm(a, b, c, m, k, n, lda, ldb, ldc, ints, dbls, trans):
    """c[:m, :n] = a[:m, :k] @ b[:k, :n] (row-major, row strides lda, ldb, ldc in elements)."""
    # row-major C = A B is column-major C^T = B^T A^T: dgemm('N', 'N', n, m, k, B, A)
    ints[0], ints[1], ints[2], ints[3], ints[4], ints[5] = n, m, k, ldb, lda, ldc
    _dgemm(
        trans[0:1].ctypes,
        trans[0:1].ctypes,
        ints[0:1].ctypes,
        ints[1:2].ctypes,
        ints[2:3].ctypes,
        dbls[0:1].ctypes,
        b.ctypes,
        ints[3:4].ctypes,
        a.ctypes,
        ints[4:5].ctypes,
        dbls[1:2].ctypes,
        c.ctypes,
        ints[5:6].ctypes,
    )


@njit(cache=True)
def _mv(a, x, y, m, n, ints, dbls, trans):
    """y[:m] = a[:m, :n] @ x[:n] (row-major a, contiguous)."""
    # row-major a is column-major a^T (n x m, lda n): y = (a^T)^T x, dgemv('T', n, m)
    ints[0], ints[1], ints[2], ints[3] = n, m, n, 1
    _dgemv(
        trans[1:2].ctypes,
        ints[0:1].ctypes,
        ints[1:2].ctypes,
        dbls[0:1].ctypes,
        a.ctypes,
        ints[2:3].ctypes,
        x.ctypes,
        ints[3:4].ctypes,
        dbls[1:2].ctypes,
        y.ctypes,
        ints[3:4].ctypes,
    )


@njit(cache=True)
def _blas_args():
    ints = np.zeros(6, np.int32)
    dbls = np.array([1.0, 0.0])
    trans = np.array([ord("N"), ord("T")], np.uint8)
    return ints, dbls, trans


_squarings = njit(cache=True)(squarings)


@njit(cache=True)
def _norm1(x, colsum):
    """The 1-norm of [x; 0] (its largest column sum)."""
    n, size = x.shape
    colsum[:] = 0.0
    for i in range(n):
        for j in range(size):
            colsum[j] += abs(x[i, j])
    return colsum.max()


@njit(cache=True)
def _expm_top_rows(a, factor, scale, out, w, colsum, inverse, ints, dbls, trans):
    """out = exp([factor top; 0])[:n] for a = top (n x N, overwritten), balanced by the
    similarity diag(scale) (N,): `balanced_expm.BalancedExpm.__call__`'s algorithm (T18, scaling
    and squaring), forming only the top rows. w: work (9, n, N); colsum, inverse: work (N,).
    Loops are branch-free so that they vectorise, and fused where the roundings allow."""
    n, size = a.shape
    c = T18
    # BalancedExpm's outer / unscale products formed on the fly, the same roundings (a lane's
    # two 35 x 56 matrices, 31 KB, read once a refresh, were a third of its constants)
    for j in range(size):
        inverse[j] = 1.0 / scale[j]
        colsum[j] = 0.0
    for i in range(n):
        for j in range(size):
            v = (a[i, j] * factor) * (inverse[i] * scale[j])
            a[i, j] = v
            colsum[j] += abs(v)
    norm1 = colsum.max()
    a2, a3, a6 = w[0], w[1], w[2]
    # Every power and polynomial part is [top; bottom], the bottom rows zero (powers) or c [0 I]:
    # top(X Y) = X[:, :n] @ top(Y) + X[:, n:] @ bottom(Y), the second term c X[:, n:] on the
    # right block, so every product contracts over n only.
    _mm(a, a, a2, n, n, size, size, size, size, ints, dbls, trans)
    _mm(a2, a, a3, n, n, size, size, size, size, ints, dbls, trans)
    _mm(a3, a3, a6, n, n, size, size, size, size, ints, dbls, trans)
    s = _squarings(norm1, _norm1(a2, colsum), _norm1(a3, colsum))
    # the powers of a / 2^s: these by powers of two, exact (and so in any order)
    f1 = 0.5**s
    f2, f3 = f1 * f1, f1 * f1 * f1
    f6 = f3 * f3
    b1, b2, b3, b4, b5, tmp = w[3], w[4], w[5], w[6], w[7], w[8]
    # B_k = c_k0 I + c_k1 a + c_k2 a2 + c_k3 a3 + c_k6 a6 (zero coefficients left out; bottom
    # rows c_k0 [0 I]: only B3's and B4's are nonzero)
    for i in range(n):
        for j in range(size):
            x1, x2, x3, x6 = a[i, j] * f1, a2[i, j] * f2, a3[i, j] * f3, a6[i, j] * f6
            b1[i, j] = (c[0, 1] * x1 + c[0, 2] * x2) + c[0, 3] * x3
            b2[i, j] = ((c[1, 1] * x1 + c[1, 2] * x2) + c[1, 3] * x3) + c[1, 4] * x6
            b3[i, j] = ((c[2, 1] * x1 + c[2, 2] * x2) + c[2, 3] * x3) + c[2, 4] * x6
            b4[i, j] = ((c[3, 1] * x1 + c[3, 2] * x2) + c[3, 3] * x3) + c[3, 4] * x6
            b5[i, j] = (c[4, 2] * x2 + c[4, 3] * x3) + c[4, 4] * x6
        b3[i, i] += c[2, 0]
        b4[i, i] += c[3, 0]
    # A9 = B1 B5 + B4 (B5's bottom rows zero; A9's are B4's, c_30 [0 I])
    a9 = a2
    _mm(b1, b5, a9, n, n, size, size, size, size, ints, dbls, trans)
    for i in range(n):
        for j in range(size):
            a9[i, j] += b4[i, j]
            b3[i, j] += a9[i, j]  # B3 + A9, bottom rows (c_20 + c_30) [0 I]
    # T18 = B2 + (B3 + A9) A9
    _mm(b3, a9, tmp, n, n, size, size, size, size, ints, dbls, trans)
    r = b2
    for i in range(n):
        for j in range(n, size):
            tmp[i, j] += b3[i, j] * c[3, 0]
        for j in range(size):
            r[i, j] += tmp[i, j]
    for _ in range(s):
        # top(R R) for R = [r; 0 I]: r[:, :n] @ r, plus r's right block (the identity's term)
        _mm(r, r, tmp, n, n, size, size, size, size, ints, dbls, trans)
        for i in range(n):
            for j in range(n, size):
                tmp[i, j] += r[i, j]
        r, tmp = tmp, r
    for i in range(n):
        for j in range(size):
            out[i, j] = r[i, j] * (scale[i] * inverse[j])


@njit(cache=True)
def discretise(minv, a_const, b_const, link_x, link_u, qd_rows, dt_s, scale, step):
    """Every lane's tick matrix S = [Phi Gamma] = exp([A B; 0 0] dt)[:n] with M^-1 = minv frozen
    in A and B (analog_model.py's `AnalogStack.matrices`).

    minv (L, 7, 7) 1/(kg m^2); a_const (L, n, n), b_const (L, n, m), link_x (L, 7, n),
    link_u (L, 7, m): each lane's `AnalogStack`; qd_rows (7,); dt_s (s); scale (L, n + m): each
    lane's balancing (`BalancedExpm.scale`); step (L, n, n + m) is written."""
    lanes, n, m = b_const.shape
    size = n + m
    ints, dbls, trans = _blas_args()
    top = np.empty((n, size))
    coupling = np.empty((7, size))
    w = np.empty((9, n, size))
    colsum, inverse = np.empty(size), np.empty(size)
    for lane in range(lanes):
        # A, B with minv frozen in the qd rows (minv @ link_x, minv @ link_u: BLAS as numpy)
        _mm(minv[lane], link_x[lane], coupling, 7, 7, n, 7, n, size, ints, dbls, trans)
        _mm(minv[lane], link_u[lane], coupling[:, n:], 7, 7, m, 7, m, size, ints, dbls, trans)
        for i in range(n):
            for j in range(n):
                top[i, j] = a_const[lane, i, j]
            for j in range(m):
                top[i, n + j] = b_const[lane, i, j]
        for k in range(7):
            i = qd_rows[k]
            for j in range(size):
                top[i, j] = top[i, j] + coupling[k, j]
        _expm_top_rows(top, dt_s, scale[lane], step[lane], w, colsum, inverse, ints, dbls, trans)


# `tick` status per lane
STEPPED, BAD_COMMAND, LEFT_SCREEN = 0, 1, 2


@njit(cache=True)
def tick(
    step,
    ts_cols,
    ts_vals,
    state,
    h,
    cmd,
    bound,
    dac_lsb,
    friction,
    disturbance,
    check_index,
    mid,
    half,
    out,
    status,
):
    """One 1 ms tick of every lane: plant.py's `FlexibleArmPlant.step` after the refresh.

    step (L, n, N): each lane's S; ts_cols, ts_vals (L, 7, K): the transducer torques
    Ts = ts_x x + ts_u u as K (column, value) terms a row, columns of [x (n) | u (21)]
    (`KernelConstants`: 4 terms, Kf (g - q) + Bf (g' - q'), where the 7 dense rows of S they
    replace were a sixth of the tick's memory traffic); state (L, N + 14): [x (n) | u (21) |
    Ts (7) | h_prev (7)], updated; h (L, 7) N m: this tick's h(q, q'); cmd (L, 7): the
    commands as sent (each lane's loop unit); bound (L, 7): a lane whose |cmd| exceeds it (NaN
    too) is not stepped; dac_lsb (L, 7): the DAC's step (0: ideal); friction (L, 8): [gear
    Coulomb friction (7) N m | its smoothing w rad/s], held over the tick as -Fc tanh(gd / w);
    disturbance (L, 7) N m on the links; check_index, mid, half: the safety screen on
    [q, q', Ts] (`FlexibleArmPlant._check_index`); out (L, n + 7): work, [x | Ts]; status (L,):
    written, STEPPED, BAD_COMMAND (state untouched) or LEFT_SCREEN (stepped, a limit passed or
    NaN). Returns how many lanes are not STEPPED (the caller looks at `status` only then: a
    numpy any() on it cost ~3 us a tick, 3% of a 64-lane batch)."""
    lanes, n, size = step.shape
    ints, dbls, trans = _blas_args()
    stopped = 0
    for lane in range(lanes):
        bad = False
        for j in range(7):
            if not abs(cmd[lane, j]) <= bound[lane, j]:
                bad = True
        if bad:
            status[lane] = BAD_COMMAND
            stopped += 1
            continue
        z = state[lane]
        w = friction[lane, 7]
        for j in range(7):
            c = cmd[lane, j]
            lsb = dac_lsb[lane, j]
            z[n + j] = np.rint(c / lsb) * lsb if lsb > 0.0 else c  # DAC, then zero-order hold
            hj = h[lane, j]
            # link bias input: -h held at its extrapolated mid-tick value (second order in dt),
            # the tick-average of h_k + (t - t_k)(h_k - h_{k-1})/dt, plus the disturbance
            z[n + 7 + j] = (disturbance[lane, j] - 1.5 * hj) + 0.5 * z[size + 7 + j]
            z[size + 7 + j] = hj
            if friction[lane, j] != 0.0:  # gear-side Coulomb friction, smoothed
                z[n + 14 + j] = -friction[lane, j] * np.tanh(z[21 + j] / w)
        o = out[lane]
        _mv(step[lane], z, o, n, size, ints, dbls, trans)
        for j in range(7):  # Ts of the new x and this tick's u (u before x is overwritten)
            acc = 0.0
            for k in range(ts_cols.shape[2]):
                col = ts_cols[lane, j, k]
                acc += ts_vals[lane, j, k] * (o[col] if col < n else z[col])
            o[n + j] = acc
        for i in range(n):
            z[i] = o[i]
        for j in range(7):
            z[size + j] = o[n + j]
        ok = True
        for k in range(check_index.shape[0]):
            if not abs(o[check_index[k]] - mid[lane, k]) <= half[lane, k]:
                ok = False
        status[lane] = STEPPED if ok else LEFT_SCREEN
        stopped += not ok
    return stopped
