"""Three systems on shared premises: one firing, three type reductions, each bit-identical to a
separate evaluation, for every type-reduction method."""

import numpy as np
import pytest

from fahv.fuzzy import kernels as K
from fahv.fuzzy.shared import it2_output_shared3
from fahv.fuzzy.system import grid_system


@pytest.mark.parametrize("method", [K.METHOD_EXACT, K.METHOD_KM, K.METHOD_EKM, K.METHOD_EIASC,
                                    K.METHOD_NIE_TAN, K.METHOD_WU_MENDEL])
def test_shared_premises_match_separate_evaluations(method):
    kinds, mf, rules = grid_system([(7600.0, 9100.0), (-0.02, 0.08)], n_sets=3, width=0.6,
                                   sigma_ratio=0.7).packed()
    M = rules.shape[0]
    rng = np.random.default_rng(method)
    work = np.zeros(K.it2_work_size(kinds, rules))
    for trial in range(300):
        x = np.array([rng.uniform(6000.0, 11000.0), rng.uniform(-0.3, 0.4)])
        thetas = [rng.uniform(-1, 1, M) * 10.0 ** rng.integers(-6, 4) for _ in range(3)]
        if trial % 5 == 0:
            thetas[1][:] = 0.0                      # ties: all consequents equal
        phis = [np.full(M, np.nan) for _ in range(3)]
        ys = it2_output_shared3(x, kinds, mf, rules, *thetas, method, *phis, work)
        for k in range(3):
            phi = np.zeros(M)
            y = K.it2_output(x, kinds, mf, rules, thetas[k], method, phi,
                             np.zeros(K.it2_work_size(kinds, rules)))
            assert y == ys[k]
            assert np.array_equal(phi, phis[k])


@pytest.mark.parametrize("method", [K.METHOD_EXACT, K.METHOD_KM, K.METHOD_EKM, K.METHOD_EIASC,
                                    K.METHOD_NIE_TAN, K.METHOD_WU_MENDEL])
def test_fire_then_reduce_equals_the_full_evaluation(method):
    """The public two-stage API (it2_fire, it2_reduce_fired) against it2_full, with flat and 2-D
    scratch, inputs far outside the sets included; a second reduction leaves the firing intact."""
    kinds, mf, rules = grid_system([(-1.0, 1.0), (0.0, 2.0), (-3.0, 3.0)], n_sets=3,
                                   sigma_ratio=0.6).packed()
    M = rules.shape[0]
    rng = np.random.default_rng(10 + method)
    rows = K.it2_work(kinds, rules)
    assert rows.shape == (K.N_WORK_ROWS, M + 1)
    flat = np.zeros(K.it2_work_size(kinds, rules))
    for _ in range(200):
        x = rng.uniform([-15.0, -10.0, -40.0], [15.0, 12.0, 40.0])
        theta = rng.normal(size=M) * 10.0 ** rng.integers(-3, 3)
        phi_ref, phi_flat, phi_rows, phi_other = (np.zeros(M) for _ in range(4))
        ref = K.it2_full(x, kinds, mf, rules, theta, method, phi_ref, flat)
        assert K.it2_full(x, kinds, mf, rules, theta, method, phi_rows, rows) == ref
        assert np.array_equal(phi_rows, phi_ref)
        K.it2_fire(x, kinds, mf, rules, rows)
        K.it2_reduce_fired(kinds, rules, rng.normal(size=M), method, phi_other, rows)
        assert K.it2_reduce_fired(kinds, rules, theta, method, phi_flat, rows) == ref
        assert np.array_equal(phi_flat, phi_ref)


def test_too_small_scratch_is_refused_with_its_size():
    kinds, mf, rules = grid_system([(-1.0, 1.0)] * 2, n_sets=3).packed()
    x, theta, phi = np.zeros(2), np.zeros(9), np.zeros(9)
    with pytest.raises(ValueError, match=r"it2_work\(kinds, rules\) = \(15, max\(M \+ 1"):
        K.it2_output(x, kinds, mf, rules, theta, K.METHOD_EXACT, phi, np.zeros((15, 9)))
    with pytest.raises(ValueError, match=r"it2_work_size\(kinds, rules\)"):
        K.it2_output(x, kinds, mf, rules, theta, K.METHOD_EXACT, phi, np.zeros(15 * 9))
    rows = K.it2_work_rows(kinds, rules, np.zeros(K.it2_work_size(kinds, rules)))
    assert rows.shape == (K.N_WORK_ROWS, 10)


@pytest.mark.parametrize("n_sets", [2, 3, 4])
def test_extended_firing_equals_firing_the_whole_input(n_sets):
    """it2_fire on [V, alpha] then it2_fire_extended by gamma = it2_full on [V, alpha, gamma], bit
    for bit, for every method, inputs far outside the sets included."""
    ranges = [(7600.0, 9100.0), (-0.02, 0.08), (-0.03, 0.03)]
    k2, m2, r2 = grid_system(ranges[:2], n_sets=n_sets, sigma_ratio=0.7).packed()
    k3, m3, r3 = grid_system(ranges, n_sets=n_sets, sigma_ratio=0.7).packed()
    assert K.is_grid_extension(k2, m2, r2, k3, m3, r3)
    M3 = r3.shape[0]
    rows = K.it2_work(k3, r3)
    rng = np.random.default_rng(n_sets)
    for method in range(K.N_METHODS):
        for _ in range(100):
            x = rng.uniform([5000.0, -0.6, -0.6], [12000.0, 0.6, 0.6])
            theta = rng.normal(size=M3)
            phi_ref, phi = np.zeros(M3), np.zeros(M3)
            ref = K.it2_full(x, k3, m3, r3, theta, method, phi_ref, K.it2_work(k3, r3))
            K.it2_fire(x[:2], k2, m2, r2, rows)
            K.it2_fire_extended(x[2], k3, m3, r3, rows)
            assert K.it2_reduce_fired(k3, r3, theta, method, phi, rows) == ref
            assert np.array_equal(phi, phi_ref)


def test_grid_extension_precondition():
    ranges = [(7600.0, 9100.0), (-0.02, 0.08), (-0.03, 0.03)]
    k2, m2, r2 = grid_system(ranges[:2], n_sets=3).packed()
    k3, m3, r3 = grid_system(ranges, n_sets=3).packed()
    other = grid_system([(7000.0, 9100.0), (-0.02, 0.08), (-0.03, 0.03)], n_sets=3).packed()
    assert not K.is_grid_extension(k2, m2, r2, *other)          # different V sets
    assert not K.is_grid_extension(k2, m2, r2, k3, m3, r3[::-1])  # not in C order
    assert not K.is_grid_extension(k3, m3, r3, k2, m2, r2)      # one input fewer
