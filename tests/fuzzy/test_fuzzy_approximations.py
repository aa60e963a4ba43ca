"""Nie–Tan and Wu–Mendel: their known properties against the exact interval."""

import numpy as np
from hypothesis import given, settings, strategies as st

from fahv.fuzzy import kernels as K
from fahv.fuzzy import type_reduce, wu_mendel_bounds
from fuzzy_oracle import brute_force, random_firing


def _cases(n, seed):
    rng = np.random.default_rng(seed)
    for case in range(n):
        M = int(rng.integers(1, 11))
        yield random_firing(rng, M, ties=case % 3 == 0, zeros=case % 4 == 0)


def test_nie_tan_output_inside_exact_interval():
    for theta, f_lo, f_hi in _cases(3000, 1):
        yl, yr = brute_force(theta, f_lo, f_hi)
        out = type_reduce(theta, f_lo, f_hi, "nie-tan")
        tol = 1e-12 * max(1.0, np.abs(theta).max())
        assert yl - tol <= out.y <= yr + tol
        # Nie–Tan is the type-1 weighted average with (f_lo + f_hi)/2: phi is that, exactly.
        f = f_lo + f_hi
        np.testing.assert_allclose(out.phi, f / f.sum(), rtol=1e-13, atol=1e-300)
        assert out.switch_l == out.switch_r == K.SWITCH_NONE


def test_wu_mendel_bounds_bracket_the_endpoints():
    for theta, f_lo, f_hi in _cases(3000, 2):
        yl, yr = brute_force(theta, f_lo, f_hi)
        b = wu_mendel_bounds(theta, f_lo, f_hi)
        tol = 1e-12 * max(1.0, np.abs(theta).max())
        assert b.y_l_lower - tol <= yl <= b.y_l_upper + tol
        assert b.y_r_lower - tol <= yr <= b.y_r_upper + tol
        out = type_reduce(theta, f_lo, f_hi, "wu-mendel")
        # Its endpoints are the midpoints of the bounds, so they lie inside the bounds too.
        assert out.y_l == np.float64(0.5 * (b.y_l_lower + b.y_l_upper)) or \
            abs(out.y_l - 0.5 * (b.y_l_lower + b.y_l_upper)) <= tol
        assert abs(out.y_r - 0.5 * (b.y_r_lower + b.y_r_upper)) <= tol
        assert abs(out.y - 0.5 * (out.y_l + out.y_r)) <= tol


def _wm_y(theta, f_lo, f_hi):
    return type_reduce(theta, f_lo, f_hi, "wu-mendel").y


def test_wu_mendel_phi_is_its_gradient_and_sums_to_one():
    """phi of the Wu–Mendel output is dy/dtheta (Euler: y = theta^T phi, sum phi = 1)."""
    rng = np.random.default_rng(5)
    for _ in range(300):
        M = int(rng.integers(2, 12))
        theta, f_lo, f_hi = random_firing(rng, M)
        out = type_reduce(theta, f_lo, f_hi, "wu-mendel")
        assert abs(out.phi.sum() - 1.0) < 1e-12
        assert abs(theta @ out.phi - out.y) < 1e-10 * max(1, np.abs(theta).max())
        h = 1e-6 * max(1.0, np.abs(theta).max())
        fd = np.empty(M)
        for i in range(M):
            tp = theta.copy()
            tm = theta.copy()
            tp[i] += h
            tm[i] -= h
            fd[i] = (_wm_y(tp, f_lo, f_hi) - _wm_y(tm, f_lo, f_hi)) / (2 * h)
        np.testing.assert_allclose(out.phi, fd, atol=1e-6)


@settings(max_examples=300, deadline=None, database=None)
@given(st.integers(1, 9).flatmap(lambda M: st.tuples(
    st.lists(st.floats(-100, 100) | st.sampled_from([-1.0, 0.0, 2.0]), min_size=M, max_size=M),
    st.lists(st.floats(0.0, 1.0), min_size=M, max_size=M),
    st.lists(st.floats(0.0, 1.0), min_size=M, max_size=M))))
def test_hypothesis_approximation_properties(case):
    theta, a, b = (np.array(v) for v in case)
    f_hi = np.maximum(a, b)
    f_lo = np.minimum(a, b)
    f_hi[f_hi < 1e-290] = 0.0           # subnormal firing: see test_fuzzy_exact.firing_cases
    f_lo[f_lo < 1e-290] = 0.0
    yl, yr = brute_force(theta, f_lo, f_hi)
    tol = 1e-12 * max(1.0, np.abs(theta).max())
    nt = type_reduce(theta, f_lo, f_hi, "nie-tan")
    assert yl - tol <= nt.y <= yr + tol
    bd = wu_mendel_bounds(theta, f_lo, f_hi)
    if not 0.0 < f_lo.sum() <= 1e-250 * f_hi.sum():
        # (Below that ratio Wu–Mendel treats the lower firing as underflowed, documented.)
        assert bd.y_l_lower - tol <= yl <= bd.y_l_upper + tol
        assert bd.y_r_lower - tol <= yr <= bd.y_r_upper + tol
    for method in ("nie-tan", "wu-mendel"):
        phi = type_reduce(theta, f_lo, f_hi, method).phi
        # The Wu–Mendel slopes can be huge (tiny lower firing); their sum is 1 up to rounding.
        assert abs(phi.sum() - 1.0) <= 1e-12 * max(1.0, np.abs(phi).sum())
