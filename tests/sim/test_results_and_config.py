"""Determinism, result export (atomic), stopped runs, and configuration validation."""

import json
import math

import numpy as np
import pandas as pd
import pytest
import scipy.io

from fahv.config import ConfigError
from fahv.control.settings import ControllerSettings, controller_preset, load_controller
from fahv.sim.results import atomic_write, atomic_write_via
from fahv.sim.run import simulate
from fahv.sim.scenario import Scenario, paper_scenario

SHORT = dict(duration=20.0)


def test_same_seed_gives_bit_identical_results():
    sc = paper_scenario(uncertainty="random30", seed=7, **SHORT)
    a = simulate(scenario=sc)
    b = simulate(scenario=sc)
    assert np.array_equal(a.states, b.states)
    assert np.array_equal(a.diagnostics, b.diagnostics)
    assert np.array_equal(a.final_state, b.final_state)
    c = simulate(scenario=sc.replace(seed=8))
    assert not np.array_equal(a.states, c.states)


def test_theta0_drawn_from_the_seed_with_per_channel_scales():
    ctrl = controller_preset("default")
    th = ctrl.theta0(3, (9, 9, 9, 27))
    assert np.all(np.abs(th[0]) <= 1.0) and np.any(th[0] != 0)
    assert np.all(th[1] == 0) and np.all(th[2] == 0)       # s_gamma = s_alpha = 0
    assert np.all(np.abs(th[3]) <= 0.1)
    again = ctrl.theta0(3, (9, 9, 9, 27))
    assert all(np.array_equal(x, y) for x, y in zip(th, again))


def test_result_export_round_trip(tmp_path):
    r = simulate(scenario=paper_scenario(**SHORT))
    files = r.save(tmp_path, formats=("parquet", "csv", "mat"), stem="nominal")
    df = pd.read_parquet(files["parquet"])
    assert list(df.columns) == ["t", *r.columns]
    np.testing.assert_array_equal(df["h"].to_numpy(), r["h"])
    dfc = pd.read_csv(files["csv"])
    np.testing.assert_allclose(dfc["V"].to_numpy(), r["V"], rtol=1e-12)
    mat = scipy.io.loadmat(files["mat"], simplify_cells=True)
    np.testing.assert_allclose(mat["fahv_run"]["alpha_hat"], r["alpha_hat"])
    summary = json.loads(files["json"].read_text())
    assert summary["status"] == "completed"
    assert summary["config"]["controller"]["name"] == "default"
    assert "SUBSTITUTE" in summary["config"]["substitute_data_note"]
    assert not list(tmp_path.glob("*.part"))
    with pytest.raises(ValueError, match="unknown result format.*allowed"):
        r.save(tmp_path, formats=("xlsx",))


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.csv"
    with pytest.raises(RuntimeError):
        with atomic_write(target, "w") as fh:
            fh.write("half")
            raise RuntimeError("interrupted")
    assert not target.exists() and not list(tmp_path.iterdir())

    def bad_writer(path):
        open(path, "w").write("partial")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write_via(tmp_path / "x.parquet", bad_writer)
    assert not list(tmp_path.iterdir())


def test_stopped_run_keeps_what_it_computed():
    r = simulate(controller="paper", scenario=paper_scenario())
    assert r.status == "left envelope"
    assert r.metrics["in_envelope"] is False
    assert "left the envelope at t = " in r.message and "deg above 10 deg" in r.message
    assert len(r.t) >= 2 and np.all(np.isfinite(r.states))
    assert r["alpha"][-1] > math.radians(9.0)  # the last sample is the violating state


def test_scenario_toml_round_trip(tmp_path):
    sc = paper_scenario(uncertainty="plus30", seed=4)
    p = tmp_path / "sc.toml"
    p.write_text(sc.to_toml())
    assert Scenario.from_toml(p) == sc


def test_controller_toml_round_trip(tmp_path):
    for name in ("default", "full-scaled", "paper", "nominal-backstepping"):
        c = controller_preset(name)
        p = tmp_path / f"{name}.toml"
        p.write_text(c.to_toml())
        assert ControllerSettings.from_toml(p) == c


@pytest.mark.parametrize("text, message", [
    ("durationn = 3.0", r"unknown key 'durationn'; allowed"),
    ("duration = 'long'", r"key 'duration' must be float, got 'long'"),
    ("duration = -1.0", r"key 'duration' = -1.0 s is outside the allowed range"),
    ("uncertainty = 'plus40'", r"key 'uncertainty' = 'plus40'; allowed: \['nominal'"),
    ("dt = 0.005\noutput_dt = 0.0123", r"must be a whole multiple of dt"),
    ("[initial_state]\neta = [0.1, 0.2]", r"key 'initial_state.eta' must be a list of 6"),
    ("[commands]\nV_stepp = 1.0", r"unknown key 'commands.V_stepp'"),
    ("[perturbation]\nm = 0.1", r"key 'perturbation.m': only the T, D, L, M coefficients"),
    ("[perturbation]\nCL_a = 'big'", r"key 'perturbation.CL_a' must be a number or a list"),
])
def test_scenario_validation_messages(tmp_path, text, message):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=message):
        Scenario.from_toml(p)


@pytest.mark.parametrize("text, message", [
    ("mode = 'half'", r"key 'mode' = 'half'; allowed: \['full', 'residual'\]"),
    ("[gains]\nk_q = -1.0", r"key 'gains.k_q' = -1.0 is outside the allowed range \(0, 10000\]"),
    ("[gains]\nk_z = 1.0", r"unknown key 'gains.k_z'; allowed"),
    ("[fuzzy]\ntype_reduction = 'fast'", r"'fuzzy.type_reduction' = 'fast'; allowed: \['exact'"),
    ("[fuzzy]\nV_range = [9000.0, 8000.0]", r"'fuzzy.V_range' = \[9000.0, 8000.0\] must have lower"),
    ("[filters]\nhdot_source = 'gps'", r"'filters.hdot_source' = 'gps'; allowed"),
    ("[adaptation]\nbeta_q = 'x'", r"key 'adaptation.beta_q' must be float"),
])
def test_controller_validation_messages(tmp_path, text, message):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=message):
        ControllerSettings.from_toml(p)


def test_unknown_preset_message():
    from fahv.control.settings import PRESETS

    with pytest.raises(ConfigError, match=r"'fastest' is neither a preset \[") as err:
        load_controller("fastest")
    for name in PRESETS:            # the message lists every allowed preset
        assert repr(name) in str(err.value)


def test_random30_reports_net_direct_lift():
    r = simulate(scenario=paper_scenario(uncertainty="random30", seed=11, duration=1.0,
                                         settle_time=0.5))
    truth = r.config["truth"]
    assert set(truth["perturbation"]) >= {"CL_de", "CL_dc", "CM_a"}
    d = truth["perturbation"]
    expected = 0.76224 * (1 + d["CL_de"]) - 1.0 * 0.76224 * (1 + d["CL_dc"])
    assert truth["net_direct_lift_CL_de_plus_k_ec_CL_dc"] == pytest.approx(expected, rel=1e-12)


def test_explicit_perturbation_in_a_scenario_file(tmp_path):
    p = tmp_path / "sc.toml"
    p.write_text("duration = 1.0\nsettle_time = 0.5\n[perturbation]\nCL_a = 0.2\n"
                 "CM_eta = [0.1, 0.0, -0.1]\n")
    sc = Scenario.from_toml(p)
    r = simulate(scenario=sc)
    assert r.config["truth"]["perturbation"] == {"CL_a": 0.2, "CM_eta": [0.1, 0.0, -0.1]}
