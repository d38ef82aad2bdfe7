"""The plant's matrix exponential (`balanced_expm`, compiled in `plant_kernels`) against
references that share none of its code: the Taylor series (T18's coefficients), an 80-bit
Taylor sum with scaling and squaring (its result), and the scaling rule's own bound."""

import math

import numpy as np
import pinocchio as pin
import pytest

from arm_sim_node import plant_kernels
from arm_sim_node.balanced_expm import T18, THETA18, BalancedExpm, squarings
from arm_sim_node.plant import FlexibleArmPlant, PlantConfig, symmetric

POSE = np.array([0.0, -1.2, 0.1, 1.4, 0.2, 1.3, 0.1])


def _polynomial(coef_row: np.ndarray) -> np.polynomial.Polynomial:
    """c_0 + c_1 x + c_2 x^2 + c_3 x^3 + c_6 x^6 (a row of T18: columns I, A, A^2, A^3, A^6)."""
    full = np.zeros(7)
    full[[0, 1, 2, 3, 6]] = coef_row
    return np.polynomial.Polynomial(full)


def test_t18_is_the_taylor_polynomial_to_degree_18():
    """T18 expanded is exactly of degree 18 and each coefficient is 1/k! to 2e-15 relative
    (measured: <= 8.5e-16); a typo in any of its 21 coefficients moves one far past that."""
    b1, b2, b3, b4, b5 = (_polynomial(row) for row in T18)
    a9 = b1 * b5 + b4
    t18 = (b2 + (b3 + a9) * a9).coef
    taylor = np.array([1.0 / math.factorial(k) for k in range(19)])
    assert len(t18) == 19
    assert np.all(np.abs(t18 - taylor) <= 2e-15 * taylor)


@pytest.mark.parametrize("alpha", [0.01, 1.0, THETA18, 1.2, 8.0, 1e3])
def test_squarings_bring_a_normal_matrix_within_theta18(alpha):
    """For a normal matrix every ||A^k||^(1/k) is ||A||: s is the least with ||A|| / 2^s <=
    THETA18."""
    a = np.diag([alpha, -0.5 * alpha, 0.1])
    powers = [np.abs(np.linalg.matrix_power(a, k)).sum(axis=0).max() for k in (1, 2, 3)]
    s = squarings(*powers)
    assert alpha / 2**s <= THETA18 * (1 + 1e-15)
    assert s == 0 or alpha / 2 ** (s - 1) > THETA18


def test_squarings_use_the_powers_norms_for_a_non_normal_matrix():
    """A nilpotent-like block: ||A|| is large but ||A^2|| = ||A^3|| = 0, so alpha is 0 and no
    squaring is needed (the 1-norm rule would ask for 10)."""
    a = np.array([[0.0, 1e3], [0.0, 0.0]])
    assert squarings(1e3, 0.0, 0.0) == 0
    e = BalancedExpm(np.ones((2, 2)))(a)
    assert np.allclose(e, [[1.0, 1e3], [0.0, 1.0]], rtol=0, atol=1e-12)


def _long_double_expm(m: np.ndarray) -> np.ndarray:
    """exp(m) by its Taylor series in 80-bit long double, scaled to 1-norm <= 1/64 and squared."""
    m = m.astype(np.longdouble)
    norm = float(np.abs(m).sum(axis=0).max())
    s = max(0, math.ceil(math.log2(norm * 64))) if norm > 0 else 0
    a = m / np.longdouble(2) ** s
    r = term = np.eye(len(m), dtype=np.longdouble)
    for k in range(1, 30):
        term = term @ a / k
        r = r + term
    for _ in range(s):
        r = r @ r
    return r


@pytest.mark.parametrize("mode", ["torque", "velocity", "cmf"])
def test_the_compiled_exponential_meets_an_80_bit_reference(drives, rng, mode):
    """The plant's tick matrices (`plant_kernels.discretise`) at random inertias, 1 ms, against
    the 80-bit sum of the same balanced block: measured 2.7e-15 (torque), 4.7e-15 (velocity),
    4.9e-15 (cmf) of the largest entry (the degree-12 polynomial before T18: 3.5, 4.8, 7.5e-15;
    scipy's expm is 7e-10 off in cmf mode, whose unbalanced block has a 1-norm of 4e10)."""
    plant = FlexibleArmPlant(drives, PlantConfig(mode=mode))
    plant.reset(POSE)
    k = plant.kernel_constants()
    n = plant.layout.size
    size = n + plant.stack.b_const.shape[1]
    worst = 0.0
    for _ in range(4):
        q = POSE + rng.normal(size=7) / 2
        minv = symmetric(pin.computeMinverse(plant.model, plant.data, q))
        step = np.empty((1, n, size))
        plant_kernels.discretise(minv[None], *k.matrices, k.qd_rows, 1e-3, k.scale, step)
        a_mat, b_mat = plant.stack.matrices(minv)
        block = np.zeros((size, size))
        block[:n] = np.concatenate([a_mat, b_mat], axis=1) * 1e-3
        balanced = _long_double_expm(block * k.expm._outer)
        reference = (balanced * k.expm._unscale.astype(np.longdouble))[:n].astype(float)
        worst = max(worst, np.abs(step[0] - reference).max() / np.abs(reference).max())
    assert worst <= 1e-14
