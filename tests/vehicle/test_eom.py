"""The 11-state equations of motion (1)-(6): against an independent implementation, against
``solve_ivp`` at tight tolerance, and a fixed-step RK4 whose observed order of convergence is 4 on
an open-loop trajectory with the bending modes excited."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from fahv.vehicle.eom import INPUT_NAMES, N_STATES, STATE_NAMES, plant_derivatives, plant_rhs

from vehicle_reference import ref_rhs

#: Typical magnitude of each state, to compare trajectories in one dimensionless norm.
SCALE = np.array([1e3, 1e3, 0.1, 0.1, 0.1, 1.0, 10.0, 1.0, 10.0, 1.0, 10.0])


def test_names():
    assert STATE_NAMES == ("V", "h", "gamma", "alpha", "q", "eta1", "eta1dot", "eta2", "eta2dot",
                           "eta3", "eta3dot")
    assert INPUT_NAMES == ("phi", "delta_e")
    assert N_STATES == 11


_state = st.tuples(
    st.floats(6500, 11500), st.floats(65000, 140000), st.floats(-0.1, 0.1), st.floats(-0.1, 0.2),
    st.floats(-0.5, 0.5), st.floats(-2, 2), st.floats(-20, 20), st.floats(-2, 2),
    st.floats(-20, 20), st.floats(-2, 2), st.floats(-20, 20),
)
_input = st.tuples(st.floats(0.0, 1.5), st.floats(-0.4, 0.4))


@settings(max_examples=80, deadline=None)
@given(x=_state, u=_input)
def test_rhs_matches_independent_implementation(params, x, u):
    x = np.array(x)
    got = plant_derivatives(0.0, x, u, params)
    ref = ref_rhs(x, u, params)
    # per-state floor: the size of the largest term in that equation
    floor = np.array([30.0, 1e4, 1e-2, 1e-2, 1.0, 20, 3e4, 20, 3e4, 20, 3e4])
    assert np.all(np.abs(got - ref) <= 1e-12 * (np.abs(ref) + floor))


def test_rhs_structure(params):
    x = np.array([8000.0, 90000.0, 0.03, 0.02, 0.1, 0.5, 1.0, -0.1, 2.0, -0.03, -3.0])
    dx = plant_derivatives(0.0, x, [0.3, 0.1], params)
    assert dx[1] == pytest.approx(8000.0 * np.sin(0.03), rel=1e-15)      # (2)
    assert dx[3] == pytest.approx(0.1 - dx[2], rel=1e-14)                 # (4)
    assert (dx[5], dx[7], dx[9]) == (1.0, 2.0, -3.0)                      # eta_i' = eta_i dot
    # (6) uses omega^2: remove N_i (depends on alpha only) and check the structural part
    x2 = x.copy()
    x2[5] += 0.1
    dx2 = plant_derivatives(0.0, x2, [0.3, 0.1], params)
    w1 = params["omega"][0]
    assert dx2[6] - dx[6] == pytest.approx(-w1**2 * 0.1, rel=1e-9)


def test_wrapper_accepts_parameters_or_array(params):
    x = np.array([8000.0, 90000.0, 0.0, 0.02, 0.0, 0.5, 0.0, -0.1, 0.0, -0.03, 0.0])
    a = plant_derivatives(0.0, x, [0.3, 0.1], params)
    b = plant_derivatives(0.0, x, [0.3, 0.1], params.to_array())
    dx = np.empty(11)
    plant_rhs(x, 0.3, 0.1, params.to_array(), dx)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, dx)


def test_reference_initial_state_is_an_equilibrium(params):
    """The paper's initial state with the reference trim inputs (rounded) is very nearly at rest."""
    x = np.array([7846.4, 85000.0, 0.0, 0.0219, 0.0, 0.594, 0.0, -0.0976, 0.0, -0.0335, 0.0])
    dx = plant_derivatives(0.0, x, [0.235621, 0.140465], params)
    assert np.max(np.abs(dx / np.array([32.17, 1, 4e-3, 4e-3, 1.0, 1, 450, 1, 2900, 1, 11900])))\
        < 1e-5


# ---------------------------------------------------------------------------------------------
# integration


def _rk4(f, x0, T, n):
    """Test-local classical fixed-step RK4 (the production integrator lives in fahv.sim)."""
    x = np.array(x0, dtype=float)
    dt = T / n
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


@pytest.fixture(scope="module")
def excited(params, trim_ref):
    """Open loop from the trim, inputs held, with all three bending modes excited."""
    p = params.to_array()
    phi, de = (float(v) for v in trim_ref.u)
    buf = np.empty(N_STATES)

    def f(x):
        plant_rhs(x, phi, de, p, buf)
        return buf.copy()

    x0 = trim_ref.x.copy()
    x0[5] += 0.05       # eta1
    x0[6] += 2.0        # eta1dot
    x0[8] += 2.0        # eta2dot
    x0[10] += 2.0       # eta3dot
    return f, x0


T_END = 1.0


@pytest.fixture(scope="module")
def reference_solution(excited):
    f, x0 = excited
    sol = solve_ivp(lambda t, x: f(x), (0.0, T_END), x0, method="DOP853", rtol=1e-13,
                    atol=1e-13 * SCALE)
    assert sol.success
    return sol.y[:, -1]


def test_rk4_converges_with_order_four(excited, reference_solution):
    """Errors at dt, dt/2, dt/4, dt/8 (dt = 2 ms, omega_3 dt = 0.22): observed order ~ 4."""
    f, x0 = excited
    steps = [500, 1000, 2000, 4000]
    errors = np.array([np.max(np.abs(_rk4(f, x0, T_END, n) - reference_solution) / SCALE)
                       for n in steps])
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all((orders > 3.7) & (orders < 4.3)), (errors, orders)
    # also without any reference: successive differences shrink by 2^4
    xs = [_rk4(f, x0, T_END, n) for n in (500, 1000, 2000)]
    d1 = np.max(np.abs(xs[0] - xs[1]) / SCALE)
    d2 = np.max(np.abs(xs[1] - xs[2]) / SCALE)
    assert 3.7 < np.log2(d1 / d2) < 4.3
    # the bending modes really were excited (and not damped away) over the run
    assert np.max(np.abs(reference_solution[[6, 8, 10]])) > 0.5


@pytest.mark.parametrize("method", ["DOP853", "Radau"])
def test_solve_ivp_agrees_with_fine_rk4(excited, method):
    f, x0 = excited
    sol = solve_ivp(lambda t, x: f(x), (0.0, T_END), x0, method=method, rtol=1e-11,
                    atol=1e-11 * SCALE)
    assert sol.success
    x_rk4 = _rk4(f, x0, T_END, 4000)
    err = np.abs(sol.y[:, -1] - x_rk4) / SCALE
    assert np.max(err) < 2e-8, err
    # and the trajectory moved well away from the trim (a non-trivial comparison)
    assert np.max(np.abs(x_rk4 - x0) / SCALE) > 0.1
