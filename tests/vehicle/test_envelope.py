"""The envelope of docs/vehicle.md as data, its messages and its compiled check."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from fahv.vehicle.envelope import (
    BOUND_NAMES, CODE_NONFINITE, Envelope, actuator_check, actuator_violation, envelope_check,
    envelope_message, envelope_violation, input_check, load_envelope,
)
from fahv.vehicle.parameters import ParameterError
from fahv.vehicle.trim import trim_level


def _state(V=8000.0, h=90000.0, alpha_deg=2.0):
    x = np.zeros(11)
    x[0], x[1], x[3] = V, h, math.radians(alpha_deg)
    return x


def test_defaults_are_spec_2_4():
    env = Envelope()
    assert (env.V_min, env.V_max, env.h_min, env.h_max) == (7000.0, 11000.0, 70000.0, 135000.0)
    assert env.alpha_min == math.radians(-5.0) and env.alpha_max == math.radians(10.0)
    assert (env.phi_min, env.phi_max) == (0.0, 1.2)
    assert (env.phi_act_min, env.phi_act_max) == (0.05, 1.2)
    assert env.delta_e_max == env.delta_c_max == math.radians(20.0)
    assert env.delta_e_min == env.delta_c_min == math.radians(-20.0)
    arr = env.to_array()
    assert arr.shape == (len(BOUND_NAMES),)
    for i, name in enumerate(BOUND_NAMES):
        assert arr[i] == getattr(env, name)


@pytest.mark.parametrize("x, message", [
    (_state(alpha_deg=11.2), "alpha = 11.2 deg above 10 deg"),
    (_state(alpha_deg=-6.0), "alpha = -6 deg below -5 deg"),
    (_state(V=6900.0), "V = 6900 ft/s below 7000 ft/s"),
    (_state(V=11000.5), "V = 11000.5 ft/s above 11000 ft/s"),
    (_state(h=69000.0), "h = 69000 ft below 70000 ft"),
    (_state(h=140000.0), "h = 140000 ft above 135000 ft"),
])
def test_violation_messages(x, message):
    assert envelope_violation(x) == message
    code = envelope_check(x, Envelope().to_array())
    assert code > 0 and BOUND_NAMES[code - 1].split("_")[0] == message.split(" ")[0]


def test_inside_and_boundaries():
    assert envelope_violation(_state()) is None
    assert envelope_check(_state(), Envelope().to_array()) == 0
    for x in (_state(V=7000.0), _state(V=11000.0), _state(h=70000.0), _state(h=135000.0),
              _state(alpha_deg=10.0), _state(alpha_deg=-5.0)):
        assert envelope_violation(x) is None            # bounds are inclusive


def test_phi_bounds_via_input():
    env = Envelope()
    x = _state()
    assert envelope_violation(x, env, u=[0.3, 0.1]) is None
    assert envelope_violation(x, env, u=[1.2, 0.1]) is None
    assert envelope_violation(x, env, u=[0.0, 0.1]) == "phi = 0 at or below 0"   # 0 < phi
    assert envelope_violation(x, env, u=[1.3, 0.1]) == "phi = 1.3 above 1.2"
    assert input_check(0.0, env.to_array()) == BOUND_NAMES.index("phi_min") + 1
    assert input_check(float("nan"), env.to_array()) == CODE_NONFINITE


def test_non_finite_state():
    x = _state()
    x[3] = np.nan
    assert envelope_violation(x) == "non-finite state: alpha = nan"
    assert envelope_check(x, Envelope().to_array()) == CODE_NONFINITE
    x[6] = np.inf
    assert envelope_violation(x) == "non-finite state: alpha = nan, eta1dot = inf"


def test_actuator_limits():
    env = Envelope()
    de = math.radians(21.0)
    assert actuator_violation(0.3, 0.1, -0.1) is None
    assert actuator_violation(0.3, de, -de) == "delta_e = 21 deg above actuator limit 20 deg"
    assert actuator_violation(0.01, 0.1, -0.1) == "phi = 0.01 below actuator limit 0.05"
    assert actuator_violation(0.3, 0.1, -de) == "delta_c = -21 deg below actuator limit -20 deg"
    assert actuator_check(0.3, de, -de, env.to_array()) == BOUND_NAMES.index("delta_e_max") + 1


def test_code_to_message():
    assert envelope_message(0) is None
    assert envelope_message(BOUND_NAMES.index("alpha_max") + 1) == "alpha above 10 deg"
    assert envelope_message(BOUND_NAMES.index("V_min") + 1, 6500.0) == \
        "V = 6500 ft/s below 7000 ft/s"
    assert envelope_message(CODE_NONFINITE) == "non-finite value"
    for code in range(1, len(BOUND_NAMES) + 1):
        assert envelope_message(code)                  # every code has a message
    with pytest.raises(ValueError, match=r"unknown envelope code 99"):
        envelope_message(99)


def test_configured_envelope_changes_messages():
    env = Envelope(alpha_max=math.radians(8.0))
    assert envelope_violation(_state(alpha_deg=9.0), env) == "alpha = 9 deg above 8 deg"
    assert envelope_violation(_state(alpha_deg=9.0)) is None
    assert env.replace(V_max=12000.0).V_max == 12000.0


def test_compiled_check_callable_from_a_compiled_loop():
    """The simulation loop is compiled: envelope_check must be callable from njit code."""

    @njit
    def first_exit(xs, env):
        for k in range(xs.shape[0]):
            c = envelope_check(xs[k], env)
            if c != 0:
                return k, c
        return -1, 0

    xs = np.array([_state(alpha_deg=a) for a in np.linspace(0.0, 12.0, 13)])
    k, code = first_exit(xs, Envelope().to_array())
    assert k == 11 and BOUND_NAMES[code - 1] == "alpha_max"       # 11 deg is the first outside


_x = st.tuples(st.floats(5000, 13000), st.floats(50000, 150000), st.floats(-10, 15))


@settings(max_examples=100, deadline=None)
@given(v=_x)
def test_compiled_and_python_checks_agree(v):
    env = Envelope()
    x = _state(*v)
    inside = (env.V_min <= x[0] <= env.V_max and env.h_min <= x[1] <= env.h_max
              and env.alpha_min <= x[3] <= env.alpha_max)
    code = envelope_check(x, env.to_array())
    assert (code == 0) == inside
    assert (envelope_violation(x, env) is None) == inside


def test_trim_outside_the_envelope_is_flagged_not_refused(params):
    """A trim is a solution of the equations even where the curve fit is not meaningful."""
    tr = trim_level(7500.0, 130000.0, params)
    assert envelope_violation(tr.x, u=tr.u).startswith("alpha = 11.7")


# ---------------------------------------------------------------------------------------------
# loading and validation


def test_load_from_toml(tmp_path):
    path = tmp_path / "env.toml"
    path.write_text("[envelope]\nV_max = 12000.0\nalpha_max_deg = 8\ndelta_e_min = -0.3\n"
                    "[other]\nx = 1\n")
    env = load_envelope(path)
    assert env.V_max == 12000.0
    assert env.alpha_max == pytest.approx(math.radians(8.0))
    assert env.delta_e_min == -0.3
    assert env.h_min == 70000.0                 # unspecified bounds keep their defaults
    path.write_text("[sim.envelope]\nh_max = 1.4e5\n")
    assert Envelope.from_toml(path, table="sim.envelope").h_max == 140000.0


def test_load_errors(tmp_path):
    path = tmp_path / "env.toml"
    path.write_text("[envelope]\nV_top = 1.0\n")
    with pytest.raises(ParameterError, match=r"unknown envelope key 'V_top'; allowed:"):
        load_envelope(path)
    path.write_text("[envelope]\nV_max_deg = 1.0\n")
    with pytest.raises(ParameterError, match=r"unknown envelope key 'V_max_deg'"):
        load_envelope(path)
    path.write_text('[envelope]\nV_max = "fast"\n')
    with pytest.raises(ParameterError, match=r"envelope key 'V_max' must be a number, got str"):
        load_envelope(path)
    path.write_text("[envelope]\nV_min = 12000.0\n")
    with pytest.raises(ParameterError, match=r"'V_min' must be smaller than 'V_max'"):
        load_envelope(path)
    path.write_text("[envelope]\nalpha_max = 0.1\nalpha_max_deg = 8.0\n")
    with pytest.raises(ParameterError, match=r"bound 'alpha_max' given twice"):
        load_envelope(path)
    path.write_text("[other]\nx = 1\n")
    with pytest.raises(ParameterError, match=r"missing table '\[envelope\]'"):
        load_envelope(path)
    with pytest.raises(ParameterError, match=r"envelope file not found"):
        load_envelope(tmp_path / "none.toml")
    with pytest.raises(ParameterError, match=r"'h_max' must be a finite number"):
        Envelope(h_max=float("inf"))
