"""The Python API: construction, validation messages, packing, batches, numba interoperability."""

import dataclasses

import numpy as np
import pytest
from numba import njit

from fahv.fuzzy import (METHOD_NAMES, GaussianUncertainMean, GaussianUncertainStd, IT2FLS,
                        InputVariable, RuleBase, grid_system, method_code, pack_system,
                        type_reduce, wu_mendel_bounds)
from fahv.fuzzy import kernels as K


def test_method_names_and_codes():
    assert METHOD_NAMES == ("exact", "km", "ekm", "eiasc", "nie-tan", "wu-mendel")
    assert [method_code(m) for m in METHOD_NAMES] == [0, 1, 2, 3, 4, 5]
    assert (K.METHOD_EXACT, K.METHOD_KM, K.METHOD_EKM, K.METHOD_EIASC, K.METHOD_NIE_TAN,
            K.METHOD_WU_MENDEL) == (0, 1, 2, 3, 4, 5)
    assert (K.KIND_UNCERTAIN_STD, K.KIND_UNCERTAIN_MEAN) == (0, 1)
    assert method_code("Nie_Tan") == K.METHOD_NIE_TAN
    with pytest.raises(ValueError, match="allowed: exact, km, ekm, eiasc, nie-tan, wu-mendel"):
        method_code("centroid")
    fls = grid_system([(0, 1)], n_sets=2)
    with pytest.raises(ValueError, match="unknown type-reduction method 'kmm'"):
        fls.evaluate([0.5], method="kmm")
    with pytest.raises(ValueError, match="allowed"):
        grid_system([(0, 1)], method="foo")


@pytest.mark.parametrize("kwargs, match", [
    (dict(center=0.0, sigma_lo=2.0, sigma_hi=1.0), "sigma_lo must be <= sigma_hi"),
    (dict(center=0.0, sigma_lo=0.0, sigma_hi=1.0), "sigma_lo must be > 0"),
    (dict(center=float("nan"), sigma_lo=1.0, sigma_hi=1.0), "center must be finite"),
    (dict(center="a", sigma_lo=1.0, sigma_hi=1.0), "center must be a real number"),
])
def test_uncertain_std_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GaussianUncertainStd(**kwargs)


def test_uncertain_mean_validation():
    with pytest.raises(ValueError, match="mean_lo must be <= mean_hi"):
        GaussianUncertainMean(1.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="sigma must be > 0"):
        GaussianUncertainMean(0.0, 1.0, -1.0)


def test_sets_are_frozen_and_evaluate_scalars_and_arrays():
    s = GaussianUncertainStd(1, 0.5, 1, "mid")
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.center = 2.0
    assert isinstance(s.upper(1.3), float)
    lo, hi = s(np.array([0.0, 1.0, 2.0]))
    assert lo.shape == hi.shape == (3,) and hi[1] == 1.0 and np.all(lo <= hi)
    m = GaussianUncertainMean(-1, 1, 0.5)
    assert m.upper(0.3) == 1.0 and m.lower(0.0) == pytest.approx(np.exp(-2.0))
    assert s.params == (1.0, 1.0, 0.5, 1.0) and m.params == (-1.0, 1.0, 0.5, 0.5)


def test_system_validation_messages():
    a = InputVariable("a", (GaussianUncertainStd(0, 1, 1, "lo"), GaussianUncertainStd(1, 1, 1, "hi")))
    with pytest.raises(ValueError, match="rule 1 uses set 2 of input 'a', which has 2 sets"):
        IT2FLS((a,), RuleBase.from_list([(0,), (2,)]))
    with pytest.raises(ValueError, match="rules use 2 inputs but the system has 1"):
        IT2FLS((a,), RuleBase.grid([2, 2]))
    with pytest.raises(ValueError, match=r"theta must have shape \(2,\)"):
        IT2FLS((a,), RuleBase.grid([2]), theta=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="input names must be unique"):
        IT2FLS((a, a), RuleBase.grid([2, 2]))
    with pytest.raises(ValueError, match="set names must be unique"):
        InputVariable("b", (GaussianUncertainStd(0, 1, 1, "x"), GaussianUncertainStd(1, 1, 1, "x")))
    with pytest.raises(ValueError, match="sets must not be empty"):
        InputVariable("b", ())
    with pytest.raises(ValueError, match="no set 'mid'"):
        RuleBase.from_labels((a,), [("mid",)])
    fls = IT2FLS((a,), RuleBase.grid([2]))
    with pytest.raises(ValueError, match="x must be finite"):
        fls.evaluate([np.nan])
    with pytest.raises(ValueError, match=r"x must have shape \(1,\) or \(B, 1\)"):
        fls.evaluate(np.zeros((2, 2)))


def test_grid_system_validation_messages():
    with pytest.raises(ValueError, match=r"ranges\[0\] must be finite with lo < hi"):
        grid_system([(1.0, 0.0)])
    with pytest.raises(ValueError, match=r"sigma_ratio \(sigma_lo/sigma_hi\) must be in \(0, 1\]"):
        grid_system([(0, 1)], sigma_ratio=1.5)
    with pytest.raises(ValueError, match="width"):
        grid_system([(0, 1)], width=0.0)
    with pytest.raises(ValueError, match="unknown set kind 'triangle'; allowed: uncertain-std, "
                                         "uncertain-mean"):
        grid_system([(0, 1)], kind="triangle")
    with pytest.raises(ValueError, match="n_sets has 1 entries for 2 ranges"):
        grid_system([(0, 1), (0, 1)], n_sets=[3])


def test_type_reduce_validation_messages():
    with pytest.raises(ValueError, match="rule 1 has f_lo=0.5 > f_hi=0.2"):
        type_reduce([0.0, 1.0], [0.1, 0.5], [0.3, 0.2])
    with pytest.raises(ValueError, match="f_lo must be >= 0"):
        type_reduce([0.0], [-0.1], [0.3])
    with pytest.raises(ValueError, match="must have the shape of theta"):
        wu_mendel_bounds([0.0, 1.0], [0.1], [0.3])


def test_grid_system_structure_and_packing():
    fls = grid_system([(7600.0, 9100.0), (-0.02, 0.08), (-0.03, 0.03)], n_sets=3,
                      sigma_ratio=0.5, width=0.5, names=["V", "alpha", "gamma"])
    assert fls.n_rules == 27 and fls.input_names == ("V", "alpha", "gamma")
    V = fls.inputs[0]
    assert [s.center for s in V.sets] == [7600.0, 8350.0, 9100.0]
    assert [s.name for s in V.sets] == ["low", "medium", "high"]
    assert V.sets[0].sigma_hi == 375.0 and V.sets[0].sigma_lo == 187.5
    kinds, mf, rules = fls.packed()
    assert kinds.shape == (3, 3) and mf.shape == (3, 3, K.N_MF_PARAMS) and rules.shape == (27, 3)
    assert kinds.dtype == np.int64 and rules.dtype == np.int64 and mf.dtype == np.float64
    np.testing.assert_array_equal(mf[0, 1], [8350.0, 8350.0, 187.5, 375.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(rules[5], [0, 1, 2])       # last input fastest
    assert not rules.flags.writeable
    assert pack_system(fls) is fls.packed()
    p2 = pack_system(fls.inputs, fls.rules)
    for u, v in zip(p2, fls.packed()):
        np.testing.assert_array_equal(u, v)
    assert fls.rule_text(5) == "IF V is low AND alpha is medium AND gamma is high THEN y = 0"
    um = grid_system([(0.0, 1.0)], n_sets=3, kind="uncertain-mean", mean_spread=0.4, width=0.5)
    s = um.inputs[0].sets[1]
    assert (s.mean_lo, s.mean_hi, s.sigma) == pytest.approx((0.4, 0.6, 0.25))
    np.testing.assert_array_equal(um.packed().kinds, [[1, 1, 1]])


def test_mixed_set_counts_are_padded():
    fls = grid_system([(0, 1), (0, 1)], n_sets=[2, 4])
    kinds, mf, rules = fls.packed()
    np.testing.assert_array_equal(kinds, [[0, 0, -1, -1], [0, 0, 0, 0]])
    out = fls.evaluate([0.3, 0.6], theta=np.arange(8.0))
    assert abs(out.phi.sum() - 1) < 1e-12


def test_batch_matches_single_and_kernels():
    fls = grid_system([(-1.0, 1.0), (0.0, 2.0), (5.0, 6.0)], n_sets=3)
    rng = np.random.default_rng(0)
    theta = rng.normal(size=27)
    X = rng.uniform([-1, 0, 5], [1, 2, 6], size=(20, 3))
    kinds, mf, rules = fls.packed()
    for method in METHOD_NAMES:
        batch = fls.evaluate(X, theta=theta, method=method)
        y2 = np.empty(20)
        phi2 = np.empty((20, 27))
        K.it2_output_batch(X, kinds, mf, rules, theta, method_code(method), y2, phi2)
        np.testing.assert_array_equal(batch.y, y2)
        np.testing.assert_array_equal(batch.phi, phi2)
        for b in range(20):
            single = fls.evaluate(X[b], theta=theta, method=method)
            assert single.y == batch.y[b] and single.switch_l == batch.switch_l[b]
            phi = np.empty(27)
            y = K.it2_output(X[b], kinds, mf, rules, theta, method_code(method), phi)
            assert y == single.y
            np.testing.assert_array_equal(phi, single.phi)
    assert fls(X, theta=theta).shape == (20,)
    assert fls.regressor(X[0], theta=theta).shape == (27,)
    assert fls.with_theta(theta)(X[0]) == fls(X[0], theta=theta)


def test_kernel_is_callable_from_user_njit_code():
    """The controller calls it2_output from its own compiled right-hand side."""
    fls = grid_system([(7600.0, 9100.0), (-0.02, 0.08), (-0.03, 0.03)], n_sets=3)
    kinds, mf, rules = fls.packed()

    @njit
    def rhs(x, theta, phi):
        y = 0.0
        for _ in range(4):
            y += K.it2_output(x, kinds, mf, rules, theta, K.METHOD_EXACT, phi)
        return y

    theta = np.linspace(-1, 1, 27)
    phi = np.empty(27)
    x = np.array([8000.0, 0.01, 0.0])
    assert rhs(x, theta, phi) == pytest.approx(4 * fls(x, theta=theta), abs=1e-12)
    assert abs(phi.sum() - 1) < 1e-12


def test_from_labels_and_explicit_rules():
    fls = grid_system([(0, 1), (0, 1)], n_sets=3, names=["u", "v"])
    rb = RuleBase.from_labels(fls.inputs, [("low", "high"), {"u": "high", "v": "medium"}])
    assert rb.antecedents == ((0, 2), (2, 1))
    sub = IT2FLS(fls.inputs, rb, theta=[1.0, -1.0])
    out = sub.evaluate([0.2, 0.8])
    assert out.phi.shape == (2,) and -1.0 <= out.y <= 1.0
    f_lo, f_hi = sub.firing([0.2, 0.8])
    assert np.all(f_lo <= f_hi)
