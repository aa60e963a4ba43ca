"""Atmosphere, thrust, lift, drag, moment and generalized forces (7)-(11) against an independent
implementation (``reference_model.py``) and hand values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fahv.vehicle.forces import (
    aero_forces, density, dynamic_pressure, forces_and_moments, thrust_coefficients,
)

from vehicle_reference import ref_forces


def test_density_and_dynamic_pressure(params):
    p = params.to_array()
    assert density(85000.0, p) == params["rho0"]
    assert density(85000.0 + params["hs"], p) == pytest.approx(params["rho0"] / math.e, rel=1e-15)
    assert dynamic_pressure(7846.4, 85000.0, p) == pytest.approx(
        0.5 * 6.7429e-5 * 7846.4**2, rel=1e-15)


def test_thrust_polynomials(params):
    p = params.to_array()
    a = 0.03
    ct_phi, ct = thrust_coefficients(a, p)
    v = params.values
    assert ct_phi == pytest.approx(v["CT_phi_a3"] * a**3 + v["CT_phi_a2"] * a**2
                                   + v["CT_phi_a"] * a + v["CT_phi_0"], rel=1e-14)
    assert ct == pytest.approx(v["CT_a3"] * a**3 + v["CT_a2"] * a**2 + v["CT_a"] * a + v["CT_0"],
                               rel=1e-14)


def test_forces_by_hand_at_zero_angles(params):
    """alpha = delta = eta = 0 leaves the constant terms only."""
    p = params.to_array()
    qS = dynamic_pressure(8000.0, 90000.0, p) * params["S"]
    T, D, L, M, N1, N2, N3 = forces_and_moments(8000.0, 90000.0, 0.0, 0.5, 0.0, 0.0,
                                                0.0, 0.0, 0.0, p)
    assert T == pytest.approx(qS * (params["CT_phi_0"] * 0.5 + params["CT_0"]), rel=1e-14)
    assert D == pytest.approx(qS * params["CD_0"], rel=1e-14)
    assert L == pytest.approx(qS * params["CL_0"], rel=1e-14)
    assert M == pytest.approx(params["zT"] * T + qS * params["cbar"] * params["CM_0"], rel=1e-14)
    assert (N1, N2, N3) == (0.0, 0.0, 0.0)   # N_0 = 0 in the default set


_finite = dict(allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(V=st.floats(6000, 12000), h=st.floats(60000, 140000), alpha=st.floats(-0.1, 0.2),
       phi=st.floats(0.0, 1.5), de=st.floats(-0.4, 0.4), dc=st.floats(-0.4, 0.4),
       eta=st.lists(st.floats(-2, 2, **_finite), min_size=3, max_size=3))
def test_forces_match_independent_implementation(params, V, h, alpha, phi, de, dc, eta):
    p = params.to_array()
    got = aero_forces(V, h, alpha, phi, de, dc, eta, p)
    T, D, L, M, N = ref_forces(V, h, alpha, phi, de, dc, np.array(eta), params)
    qS = dynamic_pressure(V, h, p) * params["S"]
    # relative 1e-12 with a floor of 1e-12 qbar S (qbar S cbar for M): terms cancel near zero
    for key, ref, floor in (("T", T, qS), ("D", D, qS), ("L", L, qS),
                            ("M", M, qS * params["cbar"])):
        assert abs(got[key] - ref) <= 1e-12 * (abs(ref) + floor), key
    np.testing.assert_allclose(got["N"], N, rtol=1e-12, atol=1e-12 * qS)


def test_ganged_canard_cancels_direct_lift(params):
    """With delta_c = k_ec delta_e and k_ec = -CL_de/CL_dc the elevator's direct lift vanishes."""
    p = params.to_array()
    k = params.k_ec
    lifts = [forces_and_moments(7846.4, 85000.0, 0.02, 0.2, de, k * de, 0.5, -0.1, 0.0, p)[2]
             for de in (-0.2, 0.0, 0.1, 0.3)]
    np.testing.assert_allclose(lifts, lifts[1], rtol=1e-14)


def test_wrapper_returns_named_forces(params):
    out = aero_forces(7846.4, 85000.0, 0.0219, 0.2356, 0.14, -0.14, [0.594, -0.0976, -0.0335],
                      params.to_array())
    assert set(out) == {"T", "D", "L", "M", "N"}
    assert out["N"].shape == (3,)
    assert out["T"] > 0 and out["D"] > 0 and out["L"] > 0
