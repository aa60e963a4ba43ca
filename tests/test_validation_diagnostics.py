"""Diagnostics of stopped runs, the checks of ``prepare``, and Markdown escaping of user names.

A non-finite stop names the quantity that went non-finite (a state derivative, a command); the
message of every stopped run reports the last state inside the envelope (the step before the
stop), not the first state outside it. ``prepare`` refuses, before anything is allocated or
integrated, an initial state or a command outside the envelope, a parameter set without a trim
at the initial state (naming its file), and time histories larger than the memory.
"""

from __future__ import annotations

import math
import re
import time

import numpy as np
import pytest
from numba import njit

from fahv.config import ConfigError
from fahv.control.base import ControllerArrays, ControllerBlock
from fahv.control.settings import controller_preset
from fahv.sim.results import md_code, md_escape
from fahv.sim.run import _state_at, prepare, run_prepared, simulate
from fahv.sim.scenario import paper_scenario
from fahv.vehicle.envelope import envelope_violation
from fahv.vehicle.eom import STATE_NAMES

SHORT = dict(duration=2.0, settle_time=1.0)


@njit(cache=True)
def _nan_step(t, xc, y, r, pc, data, work, u, dxc, diag):
    """Trim commands; from t = pc[3] a NaN in the state derivative (mode 0) or the elevator
    command (mode 1)."""
    u[0] = pc[1]
    u[1] = pc[2]
    dxc[0] = 0.0
    if t >= pc[3]:
        if pc[0] < 0.5:
            dxc[0] = math.nan
        else:
            u[1] = math.nan
    if diag.shape[0] > 0:
        diag[0] = xc[0]


class _NanController(ControllerBlock):
    """Holds the trim inputs and goes non-finite at a given time."""

    name = "nan-probe"
    kernel = _nan_step
    state_names = ("probe_state",)
    diag_names = ("probe_diag",)
    estimates = {}

    def __init__(self, mode: int, t_bad: float = 0.3) -> None:
        self.mode, self.t_bad = mode, t_bad

    def build(self, vehicle, scenario, envelope, y0, r0, u0):
        """Trim inputs and the time of the fault."""
        return ControllerArrays(params=np.array([self.mode, u0[0], u0[1], self.t_bad]),
                                data=(np.zeros(1),), x0=np.zeros(1), n_work=1)


def _last_state(message: str) -> tuple[float, dict]:
    m = re.search(r"last state inside the envelope \(t = ([0-9.]+) s\): (.*)$", message)
    assert m, message
    values = dict(kv.split(" = ") for kv in m.group(2).split(", "))
    return float(m.group(1)), {k: float(v) for k, v in values.items()}


def test_nonfinite_derivative_is_named_with_the_last_state_inside():
    r = simulate(controller=_NanController(0), scenario=paper_scenario(**SHORT))
    assert r.status == "non-finite"
    assert "d/dt probe_state = nan" in r.message, r.message
    t_stop = float(re.search(r"at t = ([0-9.]+) s", r.message).group(1))
    assert 0.29 <= t_stop <= 0.31
    t_last, x = _last_state(r.message)
    assert t_last <= t_stop and list(x) == list(STATE_NAMES)
    assert envelope_violation(np.array(list(x.values()))) is None


def test_nonfinite_command_is_named():
    r = simulate(controller=_NanController(1), scenario=paper_scenario(**SHORT))
    assert r.status == "non-finite"
    assert "delta_e_cmd = nan" in r.message, r.message
    _last_state(r.message)


def test_envelope_stop_reports_the_state_one_step_before_the_stop():
    run = prepare(controller="paper", scenario=paper_scenario(duration=30.0))
    r = run_prepared(run)
    assert r.status == "left envelope"
    stop = float(re.search(r"at t = ([0-9.]+) s", r.message).group(1))
    t_last, x = _last_state(r.message)
    assert t_last == pytest.approx(stop - run.scenario.dt, abs=1e-9)
    assert envelope_violation(np.array(list(x.values())), run.envelope) is None
    assert x["alpha"] < math.radians(10.0) < r["alpha"][-1]   # the last sample is outside
    z = _state_at(run, int(round(t_last / run.scenario.dt)))
    assert z[3] == pytest.approx(x["alpha"], rel=1e-5)


@pytest.mark.parametrize("changes, pattern", [
    (dict(initial_state__V=6000.0), r"initial_state\.V.*outside the flight envelope"),
    (dict(initial_state__alpha=0.3), r"initial_state\.alpha.*outside the flight envelope"),
    (dict(commands__V_step=5000.0), r"commands\.V_step.*V = 12846.4 ft/s, outside the flight"),
    (dict(commands__h_step=60000.0), r"commands\.h_step.*outside the flight envelope"),
])
def test_prepare_refuses_states_and_commands_outside_the_envelope(changes, pattern):
    with pytest.raises(ConfigError, match=pattern):
        prepare(scenario=paper_scenario(**changes))


def test_prepare_refuses_an_untrimmable_set_naming_its_file(tmp_path):
    from fahv.vehicle.parameters import default_parameters, load_parameters

    p = tmp_path / "weak.toml"
    p.write_text(default_parameters().replace(CT_phi_0=0.0, CT_phi_a=0.0, CT_phi_a2=0.0,
                                              CT_phi_a3=0.0).to_toml())
    with pytest.raises(ConfigError, match=r"no level trim at the initial state .*weak\.toml"):
        prepare(vehicle=load_parameters(p))


def test_history_larger_than_memory_is_refused_before_allocating():
    sc = paper_scenario(duration=1e5, output_dt=0.005)
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match=r"key 'duration' = 100000.0 s with output_dt = 0.005 s "
                                          r"stores .* GiB of time histories"):
        prepare(scenario=sc)
    assert time.perf_counter() - t0 < 30.0
    with pytest.raises(ConfigError, match=r"MiB of time histories, more than 50%"):
        paper_scenario().check_history_size(60, available=10 * 1024 ** 2)


@pytest.mark.parametrize("kwargs, pattern", [
    (dict(initial_offset={"V": math.nan}), r"initial_offset\.V"),
    (dict(initial_offset={"Vx": 1.0}), r"unknown initial-state offset 'Vx'"),
    (dict(noise_key=(-1, 0)), r"noise_key"),
    (dict(theta0=(np.zeros(9),)), r"theta0 must be 4 arrays"),
    (dict(theta0=(np.zeros(9), np.zeros(9), np.zeros(9), np.full(27, np.nan))), r"theta0\[3\]"),
    (dict(theta0=(np.zeros(9), np.zeros(9), np.zeros(9), np.zeros(5))),
     r"theta0\[3\] must have shape \(27,\)"),
    (dict(envelope="wide"), r"envelope must be of type Envelope or None, got str"),
    (dict(vehicle=3.0), r"vehicle must be one of"),
])
def test_prepare_argument_checks(kwargs, pattern):
    kwargs.setdefault("scenario", paper_scenario(**SHORT))
    with pytest.raises(ConfigError, match=pattern):
        prepare(**kwargs)


def test_md_escape_and_code_keep_names_on_one_line_without_markup():
    evil = "evil\n# heading | cell ` code * em [link](x) <b>"
    e = md_escape(evil)
    assert "\n" not in e and "\\#" in e and "\\|" in e and "\\`" in e and "\\[" in e
    c = md_code(evil)
    assert c.startswith("`") and c.endswith("`") and c.count("`") == 2
    assert "\n" not in c and "\\|" in c


def test_controller_name_with_newlines_cannot_inject_lines_into_summary(tmp_path):
    from fahv.sim.montecarlo import run_monte_carlo, write_report

    ctrl = controller_preset("default").replace(name="evil\n# Injected heading\n| fake | row |")
    res = run_monte_carlo(2, batch_size=2, seed=1, controller=ctrl,
                          scenario=paper_scenario(duration=12.0), progress=False,
                          out_dir=tmp_path)
    write_report(res, tmp_path, worst_history=False)
    text = (tmp_path / "summary.md").read_text()
    assert not any(ln.startswith(("# Injected", "| fake")) for ln in text.splitlines())
    assert "`evil # Injected heading \\| fake \\| row \\|`" in text
