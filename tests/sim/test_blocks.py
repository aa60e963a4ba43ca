"""The closed loop as blocks: the ideal profile reproduces the pre-block loop, sampled control
converges to continuous control, noise in the loop has its configured statistics, runs are
deterministic across batch sizes and threads, bad step sizes are refused before the run."""

from pathlib import Path

import numpy as np
import pytest

from fahv.config import ConfigError
from fahv.sim.montecarlo import run_monte_carlo
from fahv.sim.profiles import profile_preset
from fahv.sim.run import prepare, simulate
from fahv.sim.scenario import paper_scenario

REFERENCE = Path(__file__).parent / "data" / "ideal_reference_ead8bb3.npz"
IDEAL = profile_preset("ideal")


@pytest.mark.parametrize("case", ["nominal", "plus30", "minus30"])
def test_ideal_profile_reproduces_the_pre_block_loop(paper_runs, case):
    """Histories of the monolithic loop (commit ead8bb3, every 1 s) against today's blocks."""
    ref = np.load(REFERENCE)
    r = paper_runs[case]
    idx = np.arange(0, len(r.t), 20)
    assert np.array_equal(r.t[idx], ref[f"{case}_t"])
    assert np.max(np.abs(r["h"][idx] - ref[f"{case}_h"])) < 1e-6          # ft
    assert np.max(np.abs(r["V"][idx] - ref[f"{case}_V"])) < 1e-7          # ft/s
    for k in ("alpha", "q", "alpha_hat", "phi", "delta_e"):
        assert np.max(np.abs(r[k][idx] - ref[f"{case}_{k}"])) < 1e-10, k


def test_baseline_reproduces_the_pre_block_loop():
    ref = np.load(REFERENCE)
    r = simulate(controller="nominal-backstepping", scenario=paper_scenario(uncertainty="plus30"))
    idx = np.arange(0, len(r.t), 20)
    assert np.max(np.abs(r["h"][idx] - ref["nb_plus30_h"])) < 1e-6
    assert np.max(np.abs(r["V"][idx] - ref["nb_plus30_V"])) < 1e-7


def _sampled(rate):
    return IDEAL.with_overrides({"flight_computer": {"mode": "sampled", "rate": rate}})


def test_sampled_control_converges_to_continuous_control():
    sc = paper_scenario(dt=0.0005, duration=30.0, output_dt=0.05)
    cont = simulate(controller="default", scenario=sc, profile=IDEAL)
    errors = []
    for rate in (250.0, 500.0, 1000.0, 2000.0):
        r = simulate(controller="default", scenario=sc, profile=_sampled(rate))
        assert r.completed
        errors.append(max(np.max(np.abs(r["h"] - cont["h"])), np.max(np.abs(r["V"] - cont["V"]))))
    # at least first order in the sample period, and small at 1 kHz
    for coarse, fine in zip(errors, errors[1:]):
        assert fine < 0.6 * coarse
    assert errors[2] < 2e-3


def test_computation_delay_holds_commands_one_sample_longer():
    """100 Hz on a 5 ms step: each command is held for two steps (zero-order hold); with the
    computation delay the first sample applies the trim input and the second the command
    computed at t = 0."""
    sc = paper_scenario(duration=0.1, output_dt=0.005, settle_time=0.05)
    prof = _sampled(100.0)
    late = prof.with_overrides({"flight_computer": {"computation_delay": True}})
    a = simulate(controller="default", scenario=sc, profile=prof)
    b = simulate(controller="default", scenario=sc, profile=late)
    cmd_a, cmd_b = a["delta_e_cmd"], b["delta_e_cmd"]
    assert np.array_equal(cmd_a[0:20:2], cmd_a[1:21:2])
    assert len(np.unique(cmd_a[0:20:2])) == 10
    trim_delta_e = prepare(scenario=sc).z0[11]      # the elevator actuator starts at the trim
    assert cmd_b[0] == cmd_b[1] == trim_delta_e
    assert cmd_b[2] == cmd_b[3] == cmd_a[0]


def test_altitude_noise_has_the_configured_statistics():
    sigma = 0.01
    prof = IDEAL.with_overrides({"sensors": {"h": {"sigma": sigma, "bias": 0.5}}})
    sc = paper_scenario(duration=20.0, output_dt=0.005, seed=4)
    r = simulate(controller="nominal-backstepping", scenario=sc, profile=prof)
    assert r.completed
    noise = r["y_h"] - r["h"] - 0.5
    n = noise.size
    assert abs(noise.mean()) < 4.5 * sigma / np.sqrt(n)
    assert noise.std() == pytest.approx(sigma, rel=0.05)
    assert abs(np.corrcoef(noise[:-1], noise[1:])[0, 1]) < 4.5 / np.sqrt(n)
    # the other channels are untouched
    assert np.array_equal(r["y_V"], r["V"])


def test_sampled_noise_is_one_draw_per_sample():
    prof = _sampled(100.0).with_overrides({"sensors": {"V": {"sigma": 0.05}}})
    sc = paper_scenario(duration=1.0, output_dt=0.005, settle_time=0.5)
    r = simulate(controller="default", scenario=sc, profile=prof)
    y = r["y_V"]
    assert np.all(y[0::2][:100] == y[1::2][:100])       # held over the two steps of a sample
    assert len(np.unique(y[0::2])) == len(y[0::2])


def test_realistic_runs_are_deterministic_across_batches_and_threads(monkeypatch):
    kw = dict(uncertainty="random30", seed=5,
              scenario=paper_scenario(duration=3.0, settle_time=1.0), profile="realistic",
              progress=False)
    one = run_monte_carlo(4, batch_size=1, **kw)
    four = run_monte_carlo(4, batch_size=4, **kw)
    import fahv.sim.loop as lp

    original = lp.integrate_many
    monkeypatch.setattr(lp, "integrate_many",
                        lambda *a, **k: original(*a, **{**k, "threads": 1}))
    serial = run_monte_carlo(4, batch_size=4, **kw)
    keys = ("max_abs_e_h", "max_abs_e_V", "max_abs_alpha_error", "rms_q_hp_final_deg",
            "simulated_time")
    for a, b, c in zip(one.runs, four.runs, serial.runs):
        for k in keys:
            assert a[k] == b[k] == c[k] or (np.isnan(a[k]) and np.isnan(b[k]) and np.isnan(c[k]))
    # a run re-simulated alone sees the same noise
    again = four.rerun(2)
    assert again.metrics["max_abs_e_h"] == four.runs[2]["max_abs_e_h"]


def test_single_runs_are_bit_identical():
    sc = paper_scenario(duration=5.0, settle_time=1.0, uncertainty="random30", seed=9)
    a = simulate(controller="default", scenario=sc, profile="realistic")
    b = simulate(controller="default", scenario=sc, profile="realistic")
    assert np.array_equal(a.states, b.states, equal_nan=True)
    assert np.array_equal(a.diagnostics, b.diagnostics, equal_nan=True)


def test_unstable_step_size_is_refused_before_the_run():
    with pytest.raises(ConfigError, match=r"RK4 stability limit .* plant mode .*109"):
        simulate(scenario=paper_scenario(dt=0.03, output_dt=0.03, duration=1.0, settle_time=0.5))


def test_unstable_sample_period_of_the_controller_filters_is_refused():
    with pytest.raises(ConfigError, match=r"sample period .* controller filter"):
        simulate(scenario=paper_scenario(duration=1.0, settle_time=0.5), profile=_sampled(20.0))


def test_sample_period_must_land_on_steps():
    with pytest.raises(ConfigError, match="whole multiple"):
        simulate(scenario=paper_scenario(duration=1.0, settle_time=0.5), profile=_sampled(300.0))


def test_scenario_names_its_profile_and_overrides(tmp_path):
    sc = paper_scenario(duration=1.0, settle_time=0.5, profile="realistic",
                        profile_overrides={"sensors": {"h": {"sigma": 0.25}}})
    r = simulate(controller="nominal-backstepping", scenario=sc)
    assert r.config["profile"]["name"] == "realistic"
    assert r.config["profile"]["sensors"]["h"]["sigma"] == 0.25
    assert r.config["profile"]["flight_computer"]["mode"] == "sampled"
    with pytest.raises(ConfigError, match="profile_overrides.sensors.x"):
        simulate(scenario=paper_scenario(duration=1.0, settle_time=0.5,
                                         profile_overrides={"sensors": {"x": {}}}))
    p = tmp_path / "sc.toml"
    p.write_text(sc.to_toml())
    from fahv.sim.scenario import load_scenario

    assert load_scenario(p).profile_overrides == {"sensors": {"h": {"sigma": 0.25}}}


def test_realistic_runs_on_dask_workers_match_the_local_runs():
    """Noise keyed by (seed, run, channel, sample): worker threads elsewhere draw the same noise."""
    distributed = pytest.importorskip("dask.distributed")
    kw = dict(uncertainty="random30", seed=6, scenario=paper_scenario(duration=3.0,
                                                                       settle_time=1.0),
              profile="realistic", progress=False, batch_size=2)
    local = run_monte_carlo(4, **kw)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            remote = run_monte_carlo(4, scheduler=client, **kw)
    for a, b in zip(local.runs, remote.runs):
        for k in ("max_abs_e_h", "max_abs_e_V", "simulated_time", "rms_q_hp_final_deg"):
            assert a[k] == b[k] or (np.isnan(a[k]) and np.isnan(b[k])), k


@pytest.mark.parametrize("name", ["ideal", "realistic"])
def test_actuator_parameters_are_the_runs_block(name):
    """actuator_parameters (used by the examples that fly the actuator block outside the loop) is
    the array prepare gives the loop: the profile's dynamics, the envelope's fuel limits and the
    elevator limits within the canard's through k_ec."""
    import math

    from fahv.sim.run import actuator_parameters
    from fahv.vehicle.actuators import ACTUATOR_PARAMETER_NAMES
    from fahv.vehicle.envelope import Envelope
    from fahv.vehicle.parameters import default_parameters

    prof = profile_preset(name)
    vehicle = default_parameters()
    pa = actuator_parameters(prof, vehicle)
    assert np.array_equal(pa, prepare(vehicle, "robust", paper_scenario(), profile=name).blocks[1])
    p = dict(zip(ACTUATOR_PARAMETER_NAMES, pa))
    env = Envelope()
    assert p["de_dynamic"] == float(name == "realistic")
    assert (p["phi_min"], p["phi_max"]) == (env.phi_act_min, env.phi_act_max)
    canard = sorted((env.delta_c_min / vehicle.k_ec, env.delta_c_max / vehicle.k_ec))
    assert p["de_min"] == max(env.delta_e_min, canard[0])
    assert p["de_max"] == min(env.delta_e_max, canard[1])
    assert math.isclose(p["de_rate_max"], math.radians(prof.actuators.elevator.rate_limit_deg))
