"""The exact type-reduction methods against brute-force enumeration of the firing box's vertices."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fahv.fuzzy import kernels as K
from fuzzy_oracle import brute_force, firing_reference, random_firing, random_system, switch_scan

EXACT = [K.METHOD_EXACT, K.METHOD_KM, K.METHOD_EKM, K.METHOD_EIASC]
NAMES = {K.METHOD_EXACT: "exact", K.METHOD_KM: "km", K.METHOD_EKM: "ekm", K.METHOD_EIASC: "eiasc"}


def _tol(theta):
    return 1e-12 * max(1.0, float(np.abs(theta).max()))


def _check_exact(theta, f_lo, f_hi, method):
    yl_ref, yr_ref = brute_force(theta, f_lo, f_hi)
    phi = np.empty(theta.size)
    y, yl, yr, kl, kr = K.type_reduce(theta, f_lo, f_hi, method, phi)
    tol = _tol(theta)
    assert abs(yl - yl_ref) <= tol, (NAMES[method], theta, f_lo, f_hi)
    assert abs(yr - yr_ref) <= tol, (NAMES[method], theta, f_lo, f_hi)
    assert abs(y - 0.5 * (yl_ref + yr_ref)) <= tol
    assert abs(y - theta @ phi) <= tol
    assert abs(phi.sum() - 1.0) <= 1e-12
    assert np.all(phi >= 0.0)
    assert 0 <= kl <= theta.size and 0 <= kr <= theta.size


def test_thousands_of_random_rule_bases_against_brute_force():
    """4000 seeded cases, M = 1..10, with ties, negative consequents and zero lower firing."""
    rng = np.random.default_rng(20260101)
    for case in range(4000):
        M = int(rng.integers(1, 11))
        theta, f_lo, f_hi = random_firing(rng, M, ties=case % 3 == 0, zeros=case % 4 == 0)
        if case % 50 == 0:
            f_lo[:] = 0.0                      # lower firing underflowed everywhere
        for method in EXACT:
            _check_exact(theta, f_lo, f_hi, method)


def test_random_systems_end_to_end_against_brute_force():
    """Whole systems (both set kinds, grids and explicit lists): firing and type reduction."""
    rng = np.random.default_rng(7)
    for _ in range(300):
        kinds, mf, rules = random_system(rng)
        M, p = rules.shape
        if M > 12:
            continue
        theta = rng.normal(size=M) * 3.0
        x = rng.normal(size=p) * 1.5
        f_lo, f_hi = firing_reference(x, kinds, mf, rules)
        fk_lo = np.empty(M)
        fk_hi = np.empty(M)
        K.firing_interval(x, kinds, mf, rules, fk_lo, fk_hi)
        np.testing.assert_allclose(fk_lo, f_lo, rtol=1e-12, atol=0)
        np.testing.assert_allclose(fk_hi, f_hi, rtol=1e-12, atol=0)
        yl_ref, yr_ref = brute_force(theta, f_lo, f_hi)
        for method in EXACT:
            phi = np.empty(M)
            y, yl, yr, kl, kr = K.it2_full(x, kinds, mf, rules, theta, method, phi)
            assert abs(yl - yl_ref) <= _tol(theta)
            assert abs(yr - yr_ref) <= _tol(theta)
            assert abs(K.it2_output(x, kinds, mf, rules, theta, method, np.empty(M)) - y) == 0.0


def test_large_rule_bases_against_switch_scan():
    """M above the insertion-sort limit (merge sort path) against a NumPy scan of all switches."""
    rng = np.random.default_rng(3)
    for M in (47, 48, 49, 96, 97, 343, 700):
        for ties in (False, True):
            theta, f_lo, f_hi = random_firing(rng, M, ties=ties)
            yl_ref, yr_ref = switch_scan(theta, f_lo, f_hi)
            for method in EXACT:
                phi = np.empty(M)
                y, yl, yr, kl, kr = K.type_reduce(theta, f_lo, f_hi, method, phi)
                assert abs(yl - yl_ref) <= 1e-11 * max(1, np.abs(theta).max())
                assert abs(yr - yr_ref) <= 1e-11 * max(1, np.abs(theta).max())
                assert abs(phi.sum() - 1.0) < 1e-12


_tie_values = st.sampled_from([-2.0, -1.0, 0.0, 0.5, 1.0, 3.0])
_any_value = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


@st.composite
def firing_cases(draw):
    M = draw(st.integers(1, 9))
    theta = np.array(draw(st.lists(st.one_of(_tie_values, _any_value), min_size=M, max_size=M)))
    f_hi = np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=M, max_size=M)))
    frac = np.array(draw(st.lists(st.sampled_from([0.0, 0.25, 0.5, 1.0]) | st.floats(0.0, 1.0),
                                  min_size=M, max_size=M)))
    f_lo = f_hi * frac
    # Subnormal firing (below 2.2e-308) carries too few bits for any floating-point reduction to
    # be exact; the kernels document it. Flush it, keeping tiny normal values.
    f_hi[f_hi < 1e-290] = 0.0
    f_lo[f_lo < 1e-290] = 0.0
    return theta, f_lo, f_hi


@settings(max_examples=400, deadline=None, database=None)
@given(firing_cases())
def test_hypothesis_exact_methods_match_brute_force(case):
    theta, f_lo, f_hi = case
    for method in EXACT:
        _check_exact(theta, f_lo, f_hi, method)


@settings(max_examples=150, deadline=None, database=None)
@given(st.integers(0, 2**32 - 1))
def test_hypothesis_systems_methods_agree(seed):
    """All exact methods give the same interval and (for distinct theta) the same phi."""
    rng = np.random.default_rng(seed)
    kinds, mf, rules = random_system(rng)
    M, p = rules.shape
    theta = rng.normal(size=M) * 10.0
    x = rng.normal(size=p) * 2.0
    ref = np.empty(M)
    y0, yl0, yr0, kl0, kr0 = K.it2_full(x, kinds, mf, rules, theta, K.METHOD_EXACT, ref)
    for method in EXACT[1:]:
        phi = np.empty(M)
        y, yl, yr, kl, kr = K.it2_full(x, kinds, mf, rules, theta, method, phi)
        assert abs(yl - yl0) <= _tol(theta) and abs(yr - yr0) <= _tol(theta)
        assert abs(y - theta @ phi) <= _tol(theta)
        # Where the optimum is attained at two switch points (rules whose firing interval has
        # zero width), either is right; phi then differs. Otherwise phi must agree.
        if (kl, kr) == (kl0, kr0):
            np.testing.assert_allclose(phi, ref, rtol=0, atol=1e-12)


def test_switch_points_and_phi_agree_across_methods_for_generic_data():
    rng = np.random.default_rng(99)
    same = 0
    n = 2000
    for _ in range(n):
        M = int(rng.integers(2, 30))
        theta, f_lo, f_hi = random_firing(rng, M)
        out = {}
        for method in EXACT:
            phi = np.empty(M)
            y, yl, yr, kl, kr = K.type_reduce(theta, f_lo, f_hi, method, phi)
            out[method] = (kl, kr, phi)
        ref = out[K.METHOD_EXACT]
        if all(o[:2] == ref[:2] and np.allclose(o[2], ref[2], rtol=0, atol=1e-12)
               for o in out.values()):
            same += 1
    assert same == n


@pytest.mark.parametrize("method", EXACT)
def test_ties_and_all_zero_theta_give_canonical_phi(method):
    """theta all equal (theta = 0 at start-up): phi = (f_lo/sum f_lo + f_hi/sum f_hi)/2."""
    rng = np.random.default_rng(11)
    for c in (0.0, -4.2, 1e5):
        for M in (1, 2, 5, 27, 64):
            theta = np.full(M, c)
            f_hi = rng.random(M) + 0.01
            f_lo = f_hi * rng.random(M)
            phi = np.empty(M)
            y, yl, yr, kl, kr = K.type_reduce(theta, f_lo, f_hi, method, phi)
            assert (kl, kr) == (0, 0)
            np.testing.assert_allclose(phi, 0.5 * (f_lo / f_lo.sum() + f_hi / f_hi.sum()),
                                       rtol=1e-13)
            assert y == pytest.approx(c, abs=1e-12 * max(1, abs(c)))
            assert phi.sum() == pytest.approx(1.0, abs=1e-13)
