"""The closed loop linearised about a point of a run (``fahv.sim.linear``)."""

import control
import numpy as np
import pytest

from fahv.config import ConfigError
from fahv.sim import loop as lp
from fahv.sim import paper_scenario, simulate
from fahv.sim.linear import closed_loop_jacobians, linearise_closed_loop
from fahv.sim.run import prepare
from fahv.vehicle import default_parameters, linearise
from fahv.vehicle.actuators import A_DE, A_PHI
from fahv.vehicle.eom import STATE_NAMES

TRIM_START = paper_scenario(initial_state="trim", duration=5.0, settle_time=1.0)
SERVOS = {"actuators": {"elevator": {"model": "second-order"}, "fuel": {"model": "first-order"}}}


def test_plant_part_agrees_with_the_open_loop_linearisation_at_trim():
    """With servo dynamics the plant reads the actuator states, so its rows of the closed-loop
    Jacobian are the open-loop (A, B) of fahv.vehicle.linearise at the trim."""
    run = prepare(None, None, TRIM_START.replace(profile_overrides=SERVOS))
    pt = closed_loop_jacobians(run, 0.0)
    x0 = run.z0[:lp.N_PLANT]
    u0 = [run.z0[lp.Z_ACT + A_PHI], run.z0[lp.Z_ACT + A_DE]]
    A, B = linearise(x0, u0, default_parameters())
    P = slice(0, lp.N_PLANT)
    scale = np.abs(A).max(axis=1, keepdims=True) + 1e-300
    assert np.max(np.abs(pt.A[P, P] - A) / scale) < 1e-6
    np.testing.assert_allclose(pt.A[P, lp.Z_ACT + A_PHI], B[:, 0], rtol=1e-6,
                               atol=1e-9 * np.abs(B[:, 0]).max())
    np.testing.assert_allclose(pt.A[P, lp.Z_ACT + A_DE], B[:, 1], rtol=1e-6,
                               atol=1e-9 * np.abs(B[:, 1]).max())
    # the commands reach the plant only through the controller: no direct B entry
    assert np.all(pt.B[P] == 0.0)
    assert pt.state_names[:lp.N_PLANT] == tuple(STATE_NAMES)


def test_linear_step_matches_a_small_nonlinear_step():
    run = prepare(None, None, TRIM_START)
    base = simulate(None, None, TRIM_START)
    n = int(np.searchsorted(base.t, 3.0)) + 1
    T = base.t[:n]
    for name, key, d, out in (("V_cmd", "V_step", 1.0, "V"), ("h_cmd", "h_step", 10.0, "h")):
        sc = TRIM_START.replace(**{f"commands__{key}": getattr(TRIM_START.commands, key) + d})
        nl = (simulate(None, None, sc)[out] - base[out])[:n]
        sys = linearise_closed_loop(run, 0.0, inputs=[name], outputs=[out])
        lin = d * np.squeeze(control.step_response(sys, T).outputs)
        assert np.abs(nl).max() > 1e-3 * d      # the step moved the vehicle
        assert np.max(np.abs(nl - lin)) < 1e-2 * np.abs(nl).max(), name


def test_nominal_paper_trajectory_is_locally_stable_at_100_s():
    """Every eigenvalue in the left half plane; the slowest is the leakage -sigma_V of the
    velocity weights (sigma_V = 0.01 1/s in the default preset)."""
    sys = linearise_closed_loop(prepare(None, None, paper_scenario()), 100.0)
    ev = sys.poles()
    assert np.all(ev.real < 0.0)
    assert ev.real.max() == pytest.approx(-0.01, abs=1e-6)
    # ideal hardware: actuator, sensor-lag and gust states dropped, weights kept and named
    assert "phi_act" not in sys.state_labels and "theta_q[0]" in sys.state_labels
    assert sys.input_labels == ["V_cmd", "h_cmd"] and sys.output_labels == ["V", "h"]


def test_a_result_linearises_like_its_prepared_run():
    r = simulate(None, None, TRIM_START)
    a = closed_loop_jacobians(r, 2.0)
    b = closed_loop_jacobians(prepare(None, None, TRIM_START), 2.0)
    np.testing.assert_array_equal(a.A, b.A)
    np.testing.assert_array_equal(a.z[:lp.N_PLANT], b.z[:lp.N_PLANT])
    i = int(round(2.0 / TRIM_START.output_dt))
    assert a.z[0] == r["V"][i]          # the point is the run's state at t


@pytest.mark.parametrize("kwargs, words", [
    (dict(t=6.0), "must lie in the run"),
    (dict(t=1.0, inputs=["gust"]), "V_cmd"),
    (dict(t=1.0, outputs=["speed"]), "closed-loop state name"),
])
def test_bad_requests_are_clear_errors(kwargs, words):
    with pytest.raises(ConfigError, match=words):
        linearise_closed_loop(prepare(None, None, TRIM_START), **kwargs)


def test_sampled_flight_computer_is_refused():
    with pytest.raises(ConfigError, match="sampled flight computer"):
        closed_loop_jacobians(prepare(None, None, TRIM_START, profile="realistic"), 0.0)
