"""``initial_state.trim``: a run starts at the level trim of the (changed) vehicle or the truth
model; the paper scenario keeps the paper's explicit state."""

import numpy as np
import pytest

from fahv.config import ConfigError
from fahv.sim import paper_scenario, simulate
from fahv.sim import loop as lp
from fahv.sim.run import prepare
from fahv.sim.scenario import InitialState, Scenario
from fahv.vehicle import default_parameters, trim_level
from fahv.vehicle.actuators import A_DE, A_PHI
from fahv.vehicle.trim import RESIDUAL_RTOL, trim_residuals
from fahv.control.fuzzy_backstepping import C_ALPHA_HAT, C_GAMMA_HAT

SHORT = dict(duration=1.0, settle_time=0.5)


def _start_residual(run) -> float:
    """Largest scaled plant derivative at the initial state and the actuators' initial inputs."""
    x0 = run.z0[:lp.N_PLANT]
    u0 = [run.z0[lp.Z_ACT + A_PHI], run.z0[lp.Z_ACT + A_DE]]
    return float(np.max(np.abs(trim_residuals(x0, u0, run.p_truth))))


@pytest.fixture(scope="module")
def heavy():
    p = default_parameters()
    return p.replace(m=1.1 * p["m"])


def test_heavier_vehicle_starts_off_trim_with_the_explicit_state_and_on_trim_with_trim(heavy):
    explicit = prepare(heavy, None, paper_scenario(**SHORT))
    trimmed = prepare(heavy, None, paper_scenario(initial_state="trim", **SHORT))
    # the defect the option fixes: the paper's state is far from the heavy vehicle's trim ...
    assert _start_residual(explicit) > 1e-2
    ctrl = explicit.z0[lp.Z_CTRL:]
    assert ctrl[C_ALPHA_HAT] != explicit.z0[3]          # ... while alpha_hat(0) is its trim
    # a trim start: zero initial derivative to the trim tolerance, estimates = state
    assert _start_residual(trimmed) < RESIDUAL_RTOL
    x0 = trimmed.z0[:lp.N_PLANT]
    tr = trim_level(7846.4, 85000.0, heavy)
    np.testing.assert_array_equal(x0, tr.x)
    ctrl = trimmed.z0[lp.Z_CTRL:]
    assert ctrl[C_ALPHA_HAT] == x0[3]
    assert ctrl[C_GAMMA_HAT] == x0[2] == 0.0
    assert trimmed.z0[lp.Z_ACT + A_PHI] == tr.phi and trimmed.z0[lp.Z_ACT + A_DE] == tr.delta_e


def test_trim_start_has_no_observer_error_at_t0_in_the_loop(heavy):
    r = simulate(heavy, None, paper_scenario(initial_state="trim", **SHORT))
    assert r.completed
    assert r["alpha_error"][0] == 0.0 and r["gamma_error"][0] == 0.0
    off = simulate(heavy, None, paper_scenario(**SHORT))
    assert abs(off["alpha_error"][0]) > 1e-3


def test_truth_trim_under_uncertainty():
    sc = paper_scenario(uncertainty="plus30", initial_state__trim="truth", **SHORT)
    run = prepare(None, None, sc)
    assert _start_residual(run) < RESIDUAL_RTOL
    # the nominal trim is not an equilibrium of the perturbed truth model
    nominal = prepare(None, None, sc.replace(initial_state__trim="vehicle"))
    assert _start_residual(nominal) > 1e-3
    assert nominal.z0[lp.Z_CTRL + C_ALPHA_HAT] == nominal.z0[3]


def test_offsets_perturb_the_trimmed_state(heavy):
    run = prepare(heavy, None, paper_scenario(initial_state="trim", **SHORT),
                  initial_offset={"alpha": 0.001})
    tr = trim_level(7846.4, 85000.0, heavy)
    assert run.z0[3] == tr.alpha + 0.001
    assert run.z0[lp.Z_ACT + A_DE] == tr.delta_e


def test_paper_scenario_keeps_the_papers_explicit_state():
    sc = paper_scenario()
    assert sc.initial_state.trim == "off"
    assert sc.initial_state.alpha == 0.0219
    run = prepare(None, None, paper_scenario(**SHORT))
    # the paper's rounded state is a trim of the shipped set to 5e-7 (docs/simulation.md)
    assert 1e-8 < _start_residual(run) < 1e-6


def test_shorthand_in_files_python_and_replace(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('initial_state = "trim"\nduration = 20.0\n')
    assert Scenario.from_toml(f).initial_state == InitialState(trim="vehicle")
    assert Scenario(initial_state="trim").initial_state.trim == "vehicle"
    assert paper_scenario().replace(initial_state="trim").initial_state.trim == "vehicle"
    sc = paper_scenario(initial_state__trim="truth", initial_state__V=8000.0)
    f2 = tmp_path / "s2.toml"
    f2.write_text(sc.to_toml())
    assert Scenario.from_toml(f2) == sc


@pytest.mark.parametrize("changes, words", [
    (dict(initial_state="trimmed"), ["initial_state", "'trim'"]),
    (dict(initial_state__trim="yes"), ["initial_state.trim", "'off', 'vehicle', 'truth'"]),
    (dict(initial_state__trim="vehicle", initial_state__alpha=0.03),
     ["initial_state.alpha", "computed by the trim"]),
])
def test_bad_trim_settings_are_refused_with_the_key(changes, words):
    with pytest.raises(ConfigError) as exc:
        paper_scenario(**changes)
    for w in words:
        assert w in str(exc.value)


def test_no_trim_is_a_clear_error():
    sc = paper_scenario(initial_state__trim="vehicle", initial_state__V=500.0,
                        commands__V_step=0.0, **SHORT)
    with pytest.raises(ConfigError, match="initial_state.trim"):
        prepare(None, None, sc, envelope=None)
