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
