"""Level-flight trim: the reference figures of docs/vehicle.md and clear failure."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from fahv.vehicle.eom import plant_derivatives
from fahv.vehicle.forces import aero_forces, dynamic_pressure
from fahv.vehicle.trim import (
    RESIDUAL_RTOL, TrimError, TrimResult, static_bending, trim_level, trim_residuals,
)
from fahv.vehicle.uncertainty import apply_perturbation, uncertainty_case

from vehicle_reference import H_REF, V_REF, V_RIGID


def test_default_trim_reference_figures(trim_ref):
    """Reference: alpha 0.0219000 rad, phi 0.235621, delta_e 0.140465 rad to every printed digit
    (within half a unit of the last), eta to better than 4 significant digits."""
    tr = trim_ref
    assert tr.success
    assert abs(tr.alpha - 0.0219000) <= 5e-8
    assert abs(tr.phi - 0.235621) <= 5e-7
    assert abs(tr.delta_e - 0.140465) <= 5e-7
    np.testing.assert_allclose(tr.eta, [0.594, -0.0976, -0.0335], rtol=5e-5)
    assert tr.delta_c == -tr.delta_e          # ganged canard, k_ec = -1


def test_trim_result_layout(trim_ref):
    tr = trim_ref
    assert isinstance(tr, TrimResult)
    assert tr.x.shape == (11,) and tr.u.shape == (2,) and tr.eta.shape == (3,)
    np.testing.assert_array_equal(tr.x[[0, 1, 2, 3]], [V_REF, H_REF, 0.0, tr.alpha])
    np.testing.assert_array_equal(tr.x[[5, 7, 9]], tr.eta)
    np.testing.assert_array_equal(tr.x[[4, 6, 8, 10]], 0.0)    # rates zero
    np.testing.assert_array_equal(tr.u, [tr.phi, tr.delta_e])
    assert (tr.V, tr.h, tr.gamma) == (V_REF, H_REF, 0.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        tr.alpha = 0.0
    d = tr.as_dict()
    assert d["alpha_deg"] == pytest.approx(math.degrees(tr.alpha))
    assert len(d["x"]) == 11


def test_trim_is_verified_by_the_kernel(params, trim_ref):
    dx = plant_derivatives(0.0, trim_ref.x, trim_ref.u, params)
    assert np.max(np.abs(dx)) == pytest.approx(trim_ref.residual, abs=1e-15)
    assert trim_ref.residual < 1e-10                      # ft/s^2, rad/s, ...
    assert trim_ref.scaled_residual < RESIDUAL_RTOL
    assert np.max(np.abs(trim_residuals(trim_ref.x, trim_ref.u, params))) < 1e-12


def test_static_bending_solves_the_modal_equations(params, trim_ref):
    """omega_i^2 eta_i = N_i(alpha, delta_e, delta_c, eta)."""
    tr = trim_ref
    eta = static_bending(tr.V, tr.h, tr.alpha, tr.delta_e, params)
    np.testing.assert_allclose(eta, tr.eta, rtol=1e-14)
    N = aero_forces(tr.V, tr.h, tr.alpha, tr.phi, tr.delta_e, tr.delta_c, eta,
                    params.to_array())["N"]
    np.testing.assert_allclose(np.square(params["omega"]) * eta, N, rtol=1e-12)


def test_static_bending_with_elastic_coupling(params):
    """A non-zero N_eta makes the static problem a genuine 3x3 solve."""
    n_eta = 1e-3 * np.array([[1.0, 0.5, 0.0], [0.2, -1.0, 0.3], [0.0, 0.1, 2.0]])
    p = params.replace(N_eta=n_eta, N_0=(1e-3, 0.0, -1e-3))
    tr = trim_level(V_REF, H_REF, p)
    N = aero_forces(tr.V, tr.h, tr.alpha, tr.phi, tr.delta_e, tr.delta_c, tr.eta,
                    p.to_array())["N"]
    np.testing.assert_allclose(np.square(p["omega"]) * tr.eta, N, rtol=1e-12)
    assert tr.residual < 1e-9


def test_rigid_variant_trim(trim_rigid):
    """Reference rigid variant: alpha 1.6443 deg, phi 0.2681, delta_e 12.5392 deg (printed digits)."""
    tr = trim_rigid
    assert abs(math.degrees(tr.alpha) - 1.6443) <= 5e-5
    assert abs(tr.phi - 0.2681) <= 5e-5
    assert abs(math.degrees(tr.delta_e) - 12.5392) <= 5e-5
    assert tr.delta_c == 0.0
    np.testing.assert_array_equal(tr.eta, 0.0)
    assert tr.V == V_RIGID


def test_steady_climb(params):
    gamma = 0.02
    tr = trim_level(V_REF, H_REF, params, gamma=gamma)
    dx = plant_derivatives(0.0, tr.x, tr.u, params)
    assert dx[1] == pytest.approx(V_REF * math.sin(gamma), rel=1e-14)   # climbing
    dx[1] = 0.0
    assert np.max(np.abs(dx)) < 1e-9
    assert tr.gamma == gamma and tr.x[2] == gamma


@pytest.mark.parametrize("V, h", [(7000.0, 70000.0), (9000.0, 100000.0), (10000.0, 120000.0),
                                  (8846.4, 95000.0), (11000.0, 70000.0),
                                  (10500.0, 130000.0)])
def test_trim_across_the_envelope(params, V, h):
    tr = trim_level(V, h, params)
    assert tr.success and tr.scaled_residual < RESIDUAL_RTOL
    assert -0.09 < tr.alpha < 0.18


@pytest.mark.parametrize("case", ["plus30", "minus30", "random30"])
def test_trim_of_the_perturbed_truth_model(params, case):
    truth = apply_perturbation(params, uncertainty_case(case, seed=1))
    tr = trim_level(V_REF, H_REF, truth)
    assert tr.success
    assert np.max(np.abs(plant_derivatives(0.0, tr.x, tr.u, truth))) < 1e-9
    assert tr.delta_c == pytest.approx(params.k_ec * tr.delta_e)    # gearing stays nominal


def test_user_initial_guess(params, trim_ref):
    tr = trim_level(V_REF, H_REF, params, x0=[0.05, 0.5, 0.0])
    assert tr.alpha == pytest.approx(trim_ref.alpha, rel=1e-9)


# ---------------------------------------------------------------------------------------------
# failure is reported, never a wrong answer


def test_trim_error_is_a_runtime_error():
    assert issubclass(TrimError, RuntimeError)


def test_no_trim_raises_with_V_h_and_residual(params):
    """At 3000 ft/s, 200000 ft there is not enough lift for level flight at any sensible alpha."""
    with pytest.raises(TrimError, match=r"no trim found at V = 3000\.0 ft/s, h = 200000\.0 ft, "
                                        r"gamma = 0\.0 rad: residual [0-9.e+-]+ \(scaled"):
        trim_level(3000.0, 200000.0, params)


@pytest.mark.parametrize("V", [0.0, -10.0, float("nan")])
def test_non_positive_velocity(params, V):
    with pytest.raises(TrimError, match=r"cannot trim at V = .* V must be a positive finite"):
        trim_level(V, H_REF, params)


def test_aeroelastic_divergence_is_reported(params):
    qS = dynamic_pressure(V_REF, H_REF, params.to_array()) * params["S"]
    n_eta = np.zeros((3, 3))
    n_eta[0, 0] = params["omega"][0] ** 2 / qS          # omega_1^2 - qbar S N_eta_11 = 0
    p = params.replace(N_eta=n_eta)
    with pytest.raises(TrimError, match=r"static bending at V = 7846\.4 ft/s, h = 85000\.0 ft is "
                                        r"singular.*aeroelastic divergence"):
        trim_level(V_REF, H_REF, p)


def test_non_physical_solution_is_refused(params):
    """With the sign of the thrust-per-phi polynomial flipped the equations balance only at a
    negative fuel equivalence ratio: reported, not returned."""
    flipped = params.replace(**{k: -params[k] for k in
                                ("CT_phi_a3", "CT_phi_a2", "CT_phi_a", "CT_phi_0")})
    with pytest.raises(TrimError, match=r"no physical trim found at V = 7846\.4 ft/s, h = 85000\.0 "
                                        r"ft.*phi = -0\.235621, .*outside phi >= 0"):
        trim_level(V_REF, H_REF, flipped)
