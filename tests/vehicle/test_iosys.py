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


# ---------------------------------------------------------------------------------------------
# parameter overrides, output selection, actuator limits

from fahv.vehicle.envelope import Envelope  # noqa: E402
from fahv.vehicle.iosys import MEASURED_OUTPUTS, saturation_limits  # noqa: E402
from fahv.vehicle.parameters import ParameterError  # noqa: E402


def _x_u(trim_ref):
    return trim_ref.x.copy(), trim_ref.u.copy()


def test_named_override_at_construction(params, trim_ref):
    x, u = _x_u(trim_ref)
    heavy = plant_iosys({"m": 160.0})
    assert heavy.params[PARAMS_KEY]["m"] == 160.0
    ref = plant_derivatives(0, x, u, params.replace(m=160.0))
    np.testing.assert_array_equal(heavy.dynamics(0.0, x, u), ref)
    # the override matters: at the default trim the lift no longer carries the heavier vehicle
    assert ref[2] < -2e-4 and abs(plant_derivatives(0, x, u, params)[2]) < 1e-12
    # several overrides on another base set, including a vector and k_ec
    other = plant_iosys({"vehicle": params, "CL_eta": [0.0, 0.0, 0.0], "k_ec": -0.5})
    np.testing.assert_array_equal(
        other.dynamics(0.0, x, u),
        plant_derivatives(0, x, u, params.replace(CL_eta=(0.0, 0.0, 0.0), k_ec=-0.5)))


def test_override_on_a_flat_array_recomputes_k_ec(params, trim_ref):
    x, u = _x_u(trim_ref)
    sys = plant_iosys({"vehicle": params.to_array(), "CL_dc": 2 * params["CL_dc"]})
    np.testing.assert_array_equal(
        sys.dynamics(0.0, x, u),
        plant_derivatives(0, x, u, params.replace(CL_dc=2 * params["CL_dc"])))


def test_unknown_override_is_rejected_with_the_allowed_names():
    with pytest.raises(ParameterError, match=r"unknown parameter name\(s\) \['mass'\]; allowed: "
                                             r"'vehicle' .*'m', 'Iyy'"):
        plant_iosys({"mass": 160.0})
    with pytest.raises(ParameterError, match=r"key 'vehicle\.m' must be > 0"):
        plant_iosys({"m": -1.0})
    with pytest.raises(ParameterError, match=r"must have shape"):
        plant_iosys(np.zeros(3))


def test_override_per_call(sys, params, trim_ref):
    x, u = _x_u(trim_ref)
    np.testing.assert_array_equal(sys.dynamics(0.0, x, u, params={"m": 160.0}),
                                  plant_derivatives(0, x, u, params.replace(m=160.0)))
    # and the system's own set is unchanged afterwards
    np.testing.assert_array_equal(sys.dynamics(0.0, x, u), plant_derivatives(0, x, u, params))
    with pytest.raises(ParameterError, match=r"unknown parameter name\(s\) \['mass'\].*"
                                             r"other_params='ignore'"):
        sys.dynamics(0.0, x, u, params={"mass": 160.0})
    T = np.linspace(0.0, 0.2, 5)
    U = np.tile(u[:, None], (1, T.size))
    r0 = control.input_output_response(sys, T, U, x)
    r1 = control.input_output_response(sys, T, U, x, params={"m": 160.0})
    # heavier at the same lift: the flight path bends down, by ~ -3e-4 rad/s
    assert r1.states[2, -1] - r0.states[2, -1] < -3e-5


def test_interconnection_with_blocks_that_have_parameters(params, trim_ref):
    """python-control hands every block's parameters to every block: 'ignore' allows that."""
    x, u = _x_u(trim_ref)
    hold = control.nlsys(None, lambda t, x_, u_, p: p["level"] * np.asarray(u_),
                         inputs=["r0", "r1"], outputs=["phi", "delta_e"], name="hold", params={"level": 1.0})
    strict = control.interconnect([hold, plant_iosys(params, outputs=["V"])], inputs=["r0", "r1"],
                                  outputs=["V"])
    with pytest.raises(ParameterError, match=r"\['level'\]"):
        strict.dynamics(0.0, x, u)
    loose = control.interconnect([hold, plant_iosys(params, outputs=["V"],
                                                       other_params="ignore")],
                                 inputs=["r0", "r1"], outputs=["V"])
    np.testing.assert_array_equal(loose.dynamics(0.0, x, u), plant_derivatives(0, x, u, params))
    with pytest.raises(ParameterError, match=r"other_params = 'maybe'; allowed"):
        plant_iosys(other_params="maybe")


def test_measured_and_selected_outputs(params, trim_ref):
    x, u = _x_u(trim_ref)
    meas = plant_iosys(params, outputs="measured")
    assert meas.output_labels == list(MEASURED_OUTPUTS) == ["V", "h", "q"]
    assert (meas.nstates, meas.noutputs) == (11, 3)
    x[4] = 0.01
    np.testing.assert_array_equal(meas.output(0.0, x, u), x[[0, 1, 4]])
    sel = plant_iosys(params, outputs=["alpha", "eta1"])
    np.testing.assert_array_equal(sel.output(0.0, x, u), x[[3, 5]])
    assert sel.output_labels == ["alpha", "eta1"]
    lin = control.linearize(meas, trim_ref.x, trim_ref.u)
    np.testing.assert_allclose(lin.C, np.eye(11)[[0, 1, 4]], atol=1e-4)
    with pytest.raises(ParameterError, match=r"outputs = 'all'; allowed: \['state', 'measured'\]"):
        plant_iosys(outputs="all")
    with pytest.raises(ParameterError, match=r"outputs = \['V', 'theta'\]; each must be one state"):
        plant_iosys(outputs=["V", "theta"])


def test_actuator_limits(params, trim_ref):
    x, u = _x_u(trim_ref)
    free = plant_iosys(params)
    sat = plant_iosys(params, actuator_limits=True)
    env = Envelope()
    # inside the limits nothing changes
    np.testing.assert_array_equal(sat.dynamics(0.0, x, u), free.dynamics(0.0, x, u))
    # beyond them the inputs are clipped to the envelope's actuator limits
    big = np.array([3.0, np.radians(40.0)])
    np.testing.assert_array_equal(
        sat.dynamics(0.0, x, big),
        free.dynamics(0.0, x, [env.phi_act_max, env.delta_e_max]))
    small = np.array([-1.0, -np.radians(40.0)])
    np.testing.assert_array_equal(
        sat.dynamics(0.0, x, small),
        free.dynamics(0.0, x, [env.phi_act_min, env.delta_e_min]))
    assert not np.array_equal(sat.dynamics(0.0, x, big), free.dynamics(0.0, x, big))
    # a tighter canard limit narrows the elevator range through the gearing (k_ec = -1 here)
    env2 = Envelope(delta_c_min=np.radians(-5.0), delta_c_max=np.radians(10.0))
    assert saturation_limits(env2, -1.0)[2:] == pytest.approx((np.radians(-10.0),
                                                              np.radians(5.0)))
    assert saturation_limits(env2, 0.0)[2:] == (env2.delta_e_min, env2.delta_e_max)
    sat2 = plant_iosys(params, actuator_limits=env2)
    np.testing.assert_array_equal(sat2.dynamics(0.0, x, [0.3, 0.2]),
                                  free.dynamics(0.0, x, [0.3, np.radians(5.0)]))
    with pytest.raises(ParameterError, match=r"actuator_limits = 'yes'; allowed"):
        plant_iosys(actuator_limits="yes")
