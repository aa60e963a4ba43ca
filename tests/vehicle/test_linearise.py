"""Linearisation (A, B) and the open-loop poles of docs/vehicle.md."""

from __future__ import annotations

import numpy as np
import pytest

from fahv.vehicle.linearise import (
    DEFAULT_EPS, linearise, open_loop_poles, trim_and_linearise,
)

from vehicle_reference import H_REF, V_REF, V_RIGID
from vehicle_reference import complex_step_jacobian


def _row_relative_error(J, J_ref):
    """max_ij |J - J_ref| / max_j |J_ref[i, :]| (rows that are identically zero: absolute)."""
    scale = np.max(np.abs(J_ref), axis=1, keepdims=True)
    scale[scale == 0.0] = 1.0
    return np.max(np.abs(J - J_ref) / scale)


def test_jacobian_against_complex_step_at_trim(params, trim_ref):
    """Central differences vs the exact (complex-step) Jacobian of an independent implementation."""
    A, B = linearise(trim_ref.x, trim_ref.u, params)
    A_ref, B_ref = complex_step_jacobian(trim_ref.x, trim_ref.u, params)
    assert A.shape == (11, 11) and B.shape == (11, 2)
    assert _row_relative_error(A, A_ref) < 1e-9
    # B: d(gammadot)/d(delta_e) is an exact cancellation of elevator and canard lift (0 in the
    # reference); differences give rounding of the lift, ~4e-9 of that row's scale
    assert _row_relative_error(B, B_ref) < 1e-8
    assert abs(B[2, 1]) < 1e-12


def test_jacobian_against_complex_step_off_trim(params):
    x = np.array([8500.0, 95000.0, 0.02, 0.04, 0.05, 0.3, 2.0, -0.2, -5.0, 0.05, 8.0])
    u = np.array([0.4, -0.05])
    A, B = linearise(x, u, params)
    A_ref, B_ref = complex_step_jacobian(x, u, params)
    assert _row_relative_error(A, A_ref) < 1e-9
    assert _row_relative_error(B, B_ref) < 1e-8


def test_step_options(params, trim_ref):
    A0, B0 = linearise(trim_ref.x, trim_ref.u, params)
    A1, B1 = linearise(trim_ref.x, trim_ref.u, params, eps=1e-5)
    steps = DEFAULT_EPS * np.maximum(np.abs(np.r_[trim_ref.x, trim_ref.u]), 1.0)
    A2, B2 = linearise(trim_ref.x, trim_ref.u, params, eps=steps)
    for A, B in ((A1, B1), (A2, B2)):
        assert _row_relative_error(A, A0) < 1e-8
        assert _row_relative_error(B, B0) < 1e-8
    with pytest.raises(ValueError, match=r"eps must be a number or 13 steps"):
        linearise(trim_ref.x, trim_ref.u, params, eps=np.ones(5))
    with pytest.raises(ValueError, match=r"x must have 11 entries and u 2"):
        linearise(trim_ref.x[:5], trim_ref.u, params)


def test_known_entries(params, trim_ref):
    A, B = linearise(trim_ref.x, trim_ref.u, params)
    assert A[0, 2] == pytest.approx(-params["g"], rel=1e-9)       # dVdot/dgamma at gamma = 0
    assert A[1, 2] == pytest.approx(V_REF, rel=1e-9)              # dhdot/dgamma
    np.testing.assert_allclose(A[3, :4], -A[2, :4], rtol=1e-12)   # alphadot = q - gammadot
    assert A[3, 4] == pytest.approx(1.0, rel=1e-12)
    assert A[5, 6] == pytest.approx(1.0, rel=1e-12)
    assert A[6, 5] == pytest.approx(-params["omega"][0] ** 2, rel=1e-9)   # omega^2, not omega


# Reference eigenvalues of docs/vehicle.md (default set at its trim). Each is matched to a distinct
# computed pole with real and imaginary parts within 1 % -- with an absolute floor of 1e-3 1/s,
# because the altitude pole is 0 and the phugoid sits on the imaginary axis (real part ~ -6e-6),
# where a relative tolerance means nothing.
REFERENCE_POLES = [4.908, -5.128, -0.387 + 21.35j, -0.387 - 21.35j, -1.077 + 53.91j,
                   -1.077 - 53.91j, -2.182 + 109.08j, -2.182 - 109.08j, 0.0392j, -0.0392j, 0.0]
RTOL, FLOOR = 0.01, 1e-3


def _match(poles, reference):
    used = set()
    for ref in reference:
        i = int(np.argmin(np.abs(poles - ref)))
        assert i not in used, (ref, poles)
        used.add(i)
        p = poles[i]
        assert abs(p.real - ref.real) <= RTOL * abs(ref.real) + FLOOR, (p, ref)
        assert abs(p.imag - ref.imag) <= RTOL * abs(ref.imag) + FLOOR, (p, ref)
    assert len(used) == len(poles)


def test_open_loop_poles_default_set(params):
    poles = open_loop_poles(params, V_REF, H_REF)
    assert poles.shape == (11,)
    _match(poles, np.array(REFERENCE_POLES, dtype=complex))
    # the phugoid is lightly damped, within 1e-4 of the imaginary axis
    phugoid = poles[np.abs(np.abs(poles) - 0.0392) < 1e-3]
    assert len(phugoid) == 2 and np.all(np.abs(phugoid.real) < 1e-4)
    # sorted by decreasing real part: the unstable short-period pole first
    assert np.all(np.diff(poles.real) <= 1e-12)
    assert poles[0].real == pytest.approx(4.908, rel=0.01)


def test_open_loop_poles_rigid_variant(rigid):
    """docs/vehicle.md: unstable short-period pole +1.694 1/s, stable -1.764 1/s."""
    poles = open_loop_poles(rigid, V_RIGID, H_REF)
    real = poles[np.abs(poles.imag) < 1e-9]
    assert np.min(np.abs(real - 1.694)) <= 0.01 * 1.694
    assert np.min(np.abs(real + 1.764)) <= 0.01 * 1.764
    # no aero-elastic coupling: the bending poles are the structural ones, -zeta w +/- j w sqrt(1-z^2)
    w = np.array(rigid["omega"])
    z = np.array(rigid["zeta"])
    structural = -z * w + 1j * w * np.sqrt(1 - z**2)
    for s in structural:
        assert np.min(np.abs(poles - s)) < 1e-6 * abs(s)


def test_trim_and_linearise(params, trim_ref):
    tr, A, B = trim_and_linearise(params, V_REF, H_REF)
    np.testing.assert_allclose(tr.x, trim_ref.x, rtol=1e-12)
    A0, B0 = linearise(trim_ref.x, trim_ref.u, params)
    np.testing.assert_allclose(A, A0, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(B, B0, rtol=1e-6, atol=1e-12)
