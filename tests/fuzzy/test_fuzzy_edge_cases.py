"""Edge cases of SPEC section 3: M = 1, underflowing firing, far inputs, ties, explicit rule lists."""

import numpy as np
import pytest

from fahv.fuzzy import (METHOD_NAMES, GaussianUncertainMean, GaussianUncertainStd, IT2FLS,
                        InputVariable, RuleBase, grid_system, type_reduce)
from fahv.fuzzy import kernels as K
from fuzzy_oracle import brute_force, grades_mean, grades_std


@pytest.mark.parametrize("method", METHOD_NAMES)
def test_single_rule(method):
    fls = IT2FLS((InputVariable("x", (GaussianUncertainStd(0.0, 0.5, 1.0, "a"),)),),
                 RuleBase.grid([1]), theta=[-3.5], method=method)
    for x in (0.0, 2.0, -40.0, 1e4):
        out = fls.evaluate([x])
        assert out.y == -3.5 and out.y_l == -3.5 and out.y_r == -3.5
        np.testing.assert_array_equal(out.phi, [1.0])


@pytest.mark.parametrize("method", METHOD_NAMES)
def test_lower_firing_zero_everywhere_falls_back_to_upper(method):
    rng = np.random.default_rng(0)
    for _ in range(50):
        M = int(rng.integers(1, 9))
        theta = rng.normal(size=M) * 3
        f_hi = rng.random(M)
        out = type_reduce(theta, np.zeros(M), f_hi, method)
        assert np.isfinite(out.y)
        assert out.y == pytest.approx(f_hi @ theta / f_hi.sum(), abs=1e-12)
        np.testing.assert_allclose(out.phi, f_hi / f_hi.sum(), atol=1e-14)


@pytest.mark.parametrize("method", METHOD_NAMES)
def test_no_rule_fires_gives_uniform_phi(method):
    theta = np.array([1.0, 2.0, 6.0])
    out = type_reduce(theta, np.zeros(3), np.zeros(3), method)
    np.testing.assert_allclose(out.phi, 1 / 3)
    assert out.y == pytest.approx(3.0)


@pytest.mark.parametrize("method", METHOD_NAMES)
def test_tiny_and_subnormal_firing(method):
    """Tiny firing is exact; subnormal firing at least stays finite with phi summing to 1."""
    theta = np.array([-2.0, 0.0, 5.0])
    for scale in (1e-300, 5e-324 / 1e-300):
        f_lo = np.array([0.2, 0.1, 0.3]) * scale
        f_hi = np.array([0.5, 0.9, 0.4]) * scale
        ref = type_reduce(theta, f_lo / scale, f_hi / scale, method)
        out = type_reduce(theta, f_lo, f_hi, method)
        assert np.isfinite(out.y) and abs(out.phi.sum() - 1) < 1e-12
        if scale > 1e-310:
            assert out.y == pytest.approx(ref.y, abs=1e-12)


@pytest.mark.parametrize("method", METHOD_NAMES)
def test_inputs_far_outside_the_sets(method):
    """Every textbook firing underflows; the scaled firing still picks the nearest rule."""
    fls = grid_system([(7600.0, 9100.0), (-0.02, 0.08), (-0.03, 0.03)], n_sets=3,
                      names=["V", "alpha", "gamma"], method=method)
    theta = np.arange(27.0) - 13.0
    f_lo, f_hi = fls.firing([1e7, 50.0, -50.0])
    assert f_hi.max() == 0.0
    out = fls.evaluate([1e7, 50.0, -50.0], theta=theta)
    nearest = 2 * 9 + 2 * 3 + 0                 # V high, alpha high, gamma low
    assert out.y == pytest.approx(theta[nearest], abs=1e-12)
    np.testing.assert_allclose(out.phi, np.eye(27)[nearest], atol=1e-12)
    # Moderately outside: lower firing underflows only relative to upper; still finite, exact.
    out2 = fls.evaluate([9100.0 + 8 * 750.0, 0.08, 0.0], theta=theta)
    assert np.isfinite(out2.y) and abs(out2.phi.sum() - 1.0) < 1e-12


def test_explicit_rule_list_far_outside_uses_log_domain():
    """The rule with every input's nearest set is missing: scaled products underflow too."""
    sets = tuple(GaussianUncertainStd(c, 0.3, 0.5, n) for c, n in ((0, "a"), (1, "b"), (2, "c")))
    inputs = (InputVariable("u", sets), InputVariable("v", sets))
    rules = RuleBase.from_list([(0, 0), (0, 1), (1, 0), (1, 2)])   # no (2, 2)
    theta = np.array([1.0, -2.0, 3.0, 7.0])
    fls = IT2FLS(inputs, rules, theta=theta)
    x = np.array([60.0, 60.0])
    out = fls.evaluate(x)
    assert np.isfinite(out.y) and abs(out.phi.sum() - 1) < 1e-12
    # Reference in the log domain: rule (1, 2) is by far the closest.
    assert out.y == pytest.approx(7.0, abs=1e-9)
    # Nearer, where textbook firing is representable, it matches brute force exactly.
    x = np.array([4.0, 4.5])
    f_lo, f_hi = fls.firing(x)
    yl, yr = brute_force(theta, f_lo, f_hi)
    out = fls.evaluate(x)
    assert out.y_l == pytest.approx(yl, abs=1e-12) and out.y_r == pytest.approx(yr, abs=1e-12)


def test_negative_consequents_and_ties():
    theta = np.array([-5.0, -5.0, -1.0, -1.0, -1.0, 0.0])
    f_hi = np.array([0.3, 0.9, 0.5, 0.2, 0.8, 0.6])
    f_lo = f_hi * np.array([0.5, 0.1, 0.9, 0.0, 0.3, 0.4])
    yl, yr = brute_force(theta, f_lo, f_hi)
    for method in ("exact", "km", "ekm", "eiasc"):
        out = type_reduce(theta, f_lo, f_hi, method)
        assert out.y_l == pytest.approx(yl, abs=1e-13)
        assert out.y_r == pytest.approx(yr, abs=1e-13)


def test_membership_functions_match_definitions():
    x = np.linspace(-4, 5, 301)
    s = GaussianUncertainStd(0.7, 0.4, 0.9)
    np.testing.assert_allclose(s.lower(x), grades_std(x, 0.7, 0.4, 0.9)[0], rtol=1e-12)
    np.testing.assert_allclose(s.upper(x), grades_std(x, 0.7, 0.4, 0.9)[1], rtol=1e-12)
    m = GaussianUncertainMean(-0.5, 1.0, 0.6)
    lo, hi = grades_mean(x, -0.5, 1.0, 0.6)
    np.testing.assert_allclose(m.lower(x), lo, rtol=1e-12)
    np.testing.assert_allclose(m.upper(x), hi, rtol=1e-12)
    assert np.all(m.lower(x) <= m.upper(x)) and np.all(s.lower(x) <= s.upper(x))
    # The kernel's grades agree with the dataclasses.
    fls = IT2FLS((InputVariable("x", (s, m)),), RuleBase.grid([2]))
    kinds, mf, _ = fls.packed()
    g_lo = np.empty((1, 2))
    g_hi = np.empty((1, 2))
    for xi in x[::10]:
        K.membership_grades(np.array([xi]), kinds, mf, g_lo, g_hi)
        np.testing.assert_allclose(g_lo[0], [s.lower(xi), m.lower(xi)], rtol=1e-13)
        np.testing.assert_allclose(g_hi[0], [s.upper(xi), m.upper(xi)], rtol=1e-13)


def test_invalid_method_code_in_kernel_raises():
    with pytest.raises(ValueError, match="METHOD_EXACT"):
        K.type_reduce(np.array([0.0, 1.0]), np.array([0.1, 0.2]), np.array([0.5, 0.6]), 17,
                      np.empty(2))


def test_large_systems_and_caller_owned_work():
    """Any size works through the single-input kernel; its scratch is the caller's."""
    fls = grid_system([(0.0, 1.0), (0.0, 1.0)], n_sets=[60, 60])          # 3600 rules
    kinds, mf, rules = fls.packed()
    theta = np.linspace(-1.0, 1.0, fls.n_rules)
    x = np.array([0.3, 0.7])
    n = K.it2_work_size(kinds, rules)
    assert n == K.N_WORK_ROWS * max(fls.n_rules + 1, 2 * 60)
    phi = np.empty(fls.n_rules)
    work = np.full(n, np.nan)
    y = K.it2_output(x, kinds, mf, rules, theta, K.METHOD_EXACT, phi, work)
    out = fls.evaluate(x, theta=theta)
    assert y == out.y and np.array_equal(phi, out.phi)
    assert K.it2_output(x, kinds, mf, rules, theta, K.METHOD_EXACT, phi) == y     # allocates
    with pytest.raises(ValueError, match="it2_work_size"):
        K.it2_output(x, kinds, mf, rules, theta, K.METHOD_EXACT, phi, np.empty(n - 1))
