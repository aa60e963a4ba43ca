"""The regressor phi of equation (17): sums to 1, y = theta^T phi, phi = dy/dtheta, type-1 limit."""

import numpy as np
import pytest

from fahv.fuzzy import METHOD_NAMES, grid_system
from fahv.fuzzy import kernels as K
from fuzzy_oracle import firing_reference, random_system

EXACT = ["exact", "km", "ekm", "eiasc"]


@pytest.mark.parametrize("method", METHOD_NAMES)
def test_phi_sums_to_one_including_theta_zero(method):
    fls = grid_system([(-1.0, 1.0), (0.0, 2.0), (5.0, 6.0)], n_sets=3)
    rng = np.random.default_rng(0)
    X = rng.uniform([-2, -1, 4], [2, 3, 7], size=(200, 3))
    for theta in (np.zeros(27), rng.normal(size=27), np.round(rng.normal(size=27))):
        out = fls.evaluate(X, theta=theta, method=method)
        np.testing.assert_allclose(out.phi.sum(axis=1), 1.0, atol=1e-12)
        np.testing.assert_allclose(out.y, out.phi @ theta, atol=1e-12)
        if method in EXACT:
            assert np.all(out.phi >= 0)
            np.testing.assert_allclose(out.y, 0.5 * (out.y_l + out.y_r), atol=1e-12)


@pytest.mark.parametrize("method", EXACT)
def test_phi_is_the_finite_difference_gradient_away_from_switch_changes(method):
    rng = np.random.default_rng(1)
    checked = 0
    for _ in range(60):
        kinds, mf, rules = random_system(rng)
        M, p = rules.shape
        theta = rng.normal(size=M) * 5.0
        x = rng.normal(size=p)
        code = {"exact": 0, "km": 1, "ekm": 2, "eiasc": 3}[method]
        phi = np.empty(M)
        y, yl, yr, kl, kr = K.it2_full(x, kinds, mf, rules, theta, code, phi)
        h = 1e-6
        fd = np.empty(M)
        ok = True
        for i in range(M):
            vals = []
            for s in (h, -h):
                t = theta.copy()
                t[i] += s
                buf = np.empty(M)
                yy, _, _, kl2, kr2 = K.it2_full(x, kinds, mf, rules, t, code, buf)
                # Perturbing theta_i may reorder theta; compare switch sets, not counts.
                ok &= np.isclose(buf, phi, atol=1e-6).all()
                vals.append(yy)
            fd[i] = (vals[0] - vals[1]) / (2 * h)
        if not ok:
            continue                      # a switch point changed within +-h
        checked += 1
        np.testing.assert_allclose(phi, fd, atol=1e-7)
    assert checked > 40


@pytest.mark.parametrize("method", METHOD_NAMES)
def test_lower_equal_upper_sets_give_the_type1_weighted_average(method):
    fls = grid_system([(-1.0, 1.0), (0.0, 2.0)], n_sets=[3, 4], sigma_ratio=1.0)
    rng = np.random.default_rng(2)
    kinds, mf, rules = fls.packed()
    for _ in range(100):
        x = rng.uniform([-1.5, -0.5], [1.5, 2.5])
        theta = rng.normal(size=fls.n_rules) * 4.0
        f, f_hi = firing_reference(x, kinds, mf, rules)
        np.testing.assert_array_equal(f, f_hi)
        out = fls.evaluate(x, theta=theta, method=method)
        assert out.y == pytest.approx(f @ theta / f.sum(), abs=1e-12)
        np.testing.assert_allclose(out.phi, f / f.sum(), atol=1e-13)
        assert out.y_l == pytest.approx(out.y_r, abs=1e-12)
