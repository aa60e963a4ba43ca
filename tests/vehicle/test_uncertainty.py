"""Uncertainty (docs/vehicle.md): the named cases change exactly the T, D, L, M coefficients only."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fahv.vehicle.parameters import AERO_COEFFICIENTS, LAYOUT, PARAMETER_NAMES, ParameterError
from fahv.vehicle.uncertainty import (
    UNCERTAINTY_CASES, apply_perturbation, net_direct_lift, uncertainty_case,
)

NON_AERO = [n for n in PARAMETER_NAMES if n not in AERO_COEFFICIENTS]


def _aero_mask():
    mask = np.zeros(LAYOUT["k_ec"].stop, bool)
    for c in AERO_COEFFICIENTS:
        mask[LAYOUT[c]] = True
    return mask


def test_cases_listed():
    assert UNCERTAINTY_CASES == ("nominal", "plus30", "minus30", "random30")


def test_nominal_changes_nothing(params):
    assert uncertainty_case("nominal") == {}
    truth = apply_perturbation(params, uncertainty_case("nominal"))
    np.testing.assert_array_equal(truth.to_array(), params.to_array())


@pytest.mark.parametrize("case, factor", [("plus30", 1.3), ("minus30", 0.7)])
def test_plus_minus_30_scale_every_aero_coefficient_only(params, case, factor):
    pert = uncertainty_case(case)
    assert set(pert) == set(AERO_COEFFICIENTS)
    truth = apply_perturbation(params, pert)
    p0, p1 = params.to_array(), truth.to_array()
    mask = _aero_mask()
    np.testing.assert_allclose(p1[mask], factor * p0[mask], rtol=1e-15, atol=0)
    # everything else bit-identical: mass, inertia, geometry, atmosphere, structure, N_*, k_ec
    np.testing.assert_array_equal(p1[~mask], p0[~mask])
    for name in NON_AERO:
        assert truth[name] == params[name]
    assert truth.k_ec == params.k_ec == -1.0
    # the eta terms are perturbed too (docs/vehicle.md: "including the eta terms")
    np.testing.assert_allclose(truth["CL_eta"], np.multiply(params["CL_eta"], factor), rtol=1e-15)
    # the record of what was applied
    assert dict(truth.perturbation)["CM_a"] == pytest.approx(factor - 1.0)


def test_random30_is_seeded_and_draws_every_element(params):
    a = uncertainty_case("random30", seed=7)
    b = uncertainty_case("random30", seed=7)
    c = uncertainty_case("random30", seed=8)
    assert a == b                       # bit-identical for the same seed
    assert a != c
    assert set(a) == set(AERO_COEFFICIENTS)
    draws = []
    for name, d in a.items():
        if name.endswith("_eta"):
            assert isinstance(d, tuple) and len(d) == 3
            assert len(set(d)) == 3     # each element its own draw
            draws += list(d)
        else:
            assert isinstance(d, float)
            draws.append(d)
    draws = np.array(draws)
    assert np.all(np.abs(draws) <= 0.3)
    assert len(np.unique(draws)) == draws.size
    truth = apply_perturbation(params, a)
    mask = _aero_mask()
    p0, p1 = params.to_array(), truth.to_array()
    np.testing.assert_array_equal(p1[~mask], p0[~mask])
    expected = np.array(p0)
    for name, d in a.items():
        expected[LAYOUT[name]] = p0[LAYOUT[name]] * (1.0 + np.asarray(d))
    np.testing.assert_allclose(p1, expected, rtol=1e-15, atol=0)


def test_custom_perturbation_changes_only_the_named_coefficient(params):
    truth = apply_perturbation(params, {"CL_a": 0.1, "CD_eta": [0.0, 0.2, -0.2]})
    p0, p1 = params.to_array(), truth.to_array()
    changed = np.flatnonzero(p1 != p0)
    expected = [LAYOUT["CL_a"].start, LAYOUT["CD_eta"].start + 1, LAYOUT["CD_eta"].start + 2]
    assert sorted(changed) == sorted(expected)
    assert truth["CL_a"] == pytest.approx(1.1 * params["CL_a"], rel=1e-15)


def test_k_ec_stays_nominal_and_net_direct_lift(params):
    assert net_direct_lift(params) == 0.0
    truth = apply_perturbation(params, {"CL_de": 0.2})
    assert truth.k_ec == params.k_ec
    assert net_direct_lift(truth) == pytest.approx(0.2 * params["CL_de"], rel=1e-12)
    # uniform scaling keeps the cancellation
    assert net_direct_lift(apply_perturbation(params, uncertainty_case("plus30"))) \
        == pytest.approx(0.0, abs=1e-15)


@settings(max_examples=40, deadline=None)
@given(subset=st.lists(st.sampled_from(AERO_COEFFICIENTS), unique=True, max_size=8),
       d=st.floats(-0.5, 0.5).filter(lambda v: abs(v) > 1e-6))
def test_any_perturbation_touches_exactly_its_coefficients(params, subset, d):
    truth = apply_perturbation(params, {c: d for c in subset})
    p0, p1 = params.to_array(), truth.to_array()
    allowed = np.zeros(p0.size, bool)
    for c in subset:
        allowed[LAYOUT[c]] = True
    allowed &= p0 != 0.0                 # c (1 + d) = c for c = 0
    np.testing.assert_array_equal(p1 != p0, allowed)


# ---------------------------------------------------------------------------------------------
# errors


def test_unknown_case():
    with pytest.raises(ParameterError, match=r"unknown uncertainty case 'plus50'; allowed: "
                                              r"\['nominal', 'plus30', 'minus30', 'random30'\]"):
        uncertainty_case("plus50")


def test_random30_needs_a_seed():
    with pytest.raises(ParameterError, match=r"'random30' needs an explicit integer seed"):
        uncertainty_case("random30")


@pytest.mark.parametrize("name", ["m", "Iyy", "N_a", "omega", "rho0", "k_ec"])
def test_perturbing_a_non_aero_coefficient(params, name):
    with pytest.raises(ParameterError, match=rf"cannot perturb '{name}': only the thrust, drag, "
                                             r"lift and moment coefficients"):
        apply_perturbation(params, {name: 0.1})


def test_perturbation_shape_errors(params):
    with pytest.raises(ParameterError, match=r"perturbation of 'CL_eta' must be a number or 3 "
                                             r"numbers"):
        apply_perturbation(params, {"CL_eta": [0.1, 0.2]})
    with pytest.raises(ParameterError, match=r"perturbation of scalar 'CL_a' must be a number"):
        apply_perturbation(params, {"CL_a": [0.1, 0.2, 0.3]})
