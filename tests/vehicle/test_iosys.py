"""The plant as a python-control NonlinearIOSystem: same derivatives, same trim (found with
``control.find_operating_point``) and same linearisation (``control.linearize``) as the kernels."""

from __future__ import annotations

import control
import numpy as np
import pytest

from fahv.vehicle.eom import INPUT_NAMES, STATE_NAMES, plant_derivatives
from fahv.vehicle.iosys import PARAMS_KEY, plant_iosys
from fahv.vehicle.linearise import linearise

from vehicle_reference import H_REF, V_REF, V_RIGID


@pytest.fixture(scope="module")
def sys(params):
    return plant_iosys(params)


def test_names_and_sizes(sys):
    assert isinstance(sys, control.NonlinearIOSystem)
    assert sys.name == "fahv"
    assert sys.state_labels == list(STATE_NAMES)
    assert sys.input_labels == list(INPUT_NAMES)
    assert sys.output_labels == list(STATE_NAMES)
    assert (sys.nstates, sys.ninputs, sys.noutputs) == (11, 2, 11)
    assert plant_iosys(name="truth").name == "truth"


def test_same_derivatives_as_the_kernel(sys, params, rigid):
    rng = np.random.default_rng(0)
    for _ in range(5):
        x = np.array([8000, 90000, 0, 0.02, 0, 0.5, 0, -0.1, 0, -0.03, 0]) \
            + rng.normal(size=11) * [300, 5000, 0.02, 0.02, 0.05, 0.1, 1, 0.05, 1, 0.02, 1]
        u = np.array([0.3, 0.1]) + rng.normal(size=2) * 0.05
        np.testing.assert_array_equal(sys.dynamics(0.0, x, u), plant_derivatives(0, x, u, params))
        np.testing.assert_array_equal(sys.output(0.0, x, u), x)
        # another parameter set per call, as object or flat array
        for other in (rigid, rigid.to_array()):
            np.testing.assert_array_equal(sys.dynamics(0.0, x, u, params={PARAMS_KEY: other}),
                                          plant_derivatives(0, x, u, rigid))


@pytest.mark.parametrize("which", ["default", "rigid"])
def test_find_operating_point_gives_our_trim(which, params, rigid, trim_ref, trim_rigid):
    """Fix the outputs V, h, gamma, q; require every derivative except hdot and alphadot (implied)
    to vanish; free alpha, the modal states and both inputs: 13 equations, 13 unknowns."""
    p, tr = (params, trim_ref) if which == "default" else (rigid, trim_rigid)
    V = V_REF if which == "default" else V_RIGID
    sys = plant_iosys(p)
    x0 = np.zeros(11)
    x0[[0, 1, 3]] = V, H_REF, 0.02          # a rough guess: no bending, alpha ~ 1 deg
    y0 = np.zeros(11)
    y0[[0, 1]] = V, H_REF
    op = control.find_operating_point(
        sys, x0, [0.2, 0.1], y0, iy=[0, 1, 2, 4], idx=[0, 2, 4, 5, 6, 7, 8, 9, 10],
        return_result=True)
    assert op.result.success, op.result.message
    np.testing.assert_allclose(op.states, tr.x, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(op.inputs, tr.u, rtol=1e-9, atol=1e-10)


def test_linearize_gives_our_A_B(sys, params, trim_ref):
    """control.linearize uses forward differences with one absolute step (here 1e-7), so agreement
    is at its truncation error, ~5e-6 of each row's scale."""
    lin = control.linearize(sys, trim_ref.x, trim_ref.u, eps=1e-7, copy_names=True)
    A, B = linearise(trim_ref.x, trim_ref.u, params)
    row_A = np.max(np.abs(A), axis=1, keepdims=True)
    row_B = np.max(np.abs(B), axis=1, keepdims=True)
    assert np.all(np.abs(lin.A - A) <= 1e-5 * row_A + 1e-12)
    assert np.all(np.abs(lin.B - B) <= 1e-5 * row_B + 1e-12)
    np.testing.assert_allclose(lin.C, np.eye(11), atol=1e-4)   # (V + 1e-7) - V rounds
    assert lin.state_labels == list(STATE_NAMES)
    assert lin.input_labels == list(INPUT_NAMES)
    p_ctrl = np.sort_complex(np.linalg.eigvals(lin.A))
    p_ours = np.sort_complex(np.linalg.eigvals(A))
    np.testing.assert_allclose(p_ctrl, p_ours, rtol=1e-4, atol=1e-5)


def test_simulate_with_python_control(sys, params, trim_ref):
    """Held at the trim input, the trim state stays put (over 0.5 s, with the unstable short
    period); a small elevator pulse moves it, identically to solve_ivp on the kernel."""
    from scipy.integrate import solve_ivp

    T = np.linspace(0.0, 0.5, 51)
    U = np.tile(trim_ref.u[:, None], (1, T.size))
    resp = control.input_output_response(sys, T, U, trim_ref.x, solve_ivp_method="DOP853",
                                         solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-10})
    assert resp.states.shape == (11, T.size)
    np.testing.assert_allclose(resp.states[:, -1], trim_ref.x, rtol=1e-9, atol=1e-8)

    U2 = U.copy()
    U2[1] += 0.01
    resp2 = control.input_output_response(sys, T, U2, trim_ref.x, solve_ivp_method="DOP853",
                                          solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-10})
    ref = solve_ivp(lambda t, x: plant_derivatives(t, x, trim_ref.u + [0.0, 0.01], params),
                    (0.0, 0.5), trim_ref.x, method="DOP853", rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(resp2.states[:, -1], ref.y[:, -1], rtol=1e-7, atol=1e-7)
    assert abs(resp2.outputs[3, -1] - trim_ref.alpha) > 1e-4       # alpha moved
