"""Integration tests: the paper study with the default preset meets every requirement."""

import math

import numpy as np
import pytest

from fahv.sim.requirements import all_met, check_requirements, default_requirements
from fahv.sim.run import simulate
from fahv.sim.scenario import paper_scenario

DEG = math.pi / 180.0


@pytest.mark.parametrize("case", ["nominal", "plus30", "minus30"])
def test_default_preset_tracks_within_bounds(paper_runs, case):
    r = paper_runs[case]
    m = r.metrics
    assert r.status == "completed", r.message
    assert r.t[-1] == pytest.approx(300.0)
    assert m["max_abs_e_h_settled"] <= 3.0
    assert m["max_abs_e_V_settled"] <= 1.5
    assert m["max_abs_e_h"] <= 5.0
    assert m["max_abs_e_V"] <= 2.0


@pytest.mark.parametrize("case, alpha_bound_deg", [("nominal", 0.1), ("plus30", 0.25),
                                                   ("minus30", 0.25)])
def test_default_preset_observer_errors(paper_runs, case, alpha_bound_deg):
    m = paper_runs[case].metrics
    assert m["max_abs_gamma_error_settled"] <= 0.05 * DEG
    assert m["max_abs_alpha_error_settled"] <= alpha_bound_deg * DEG


@pytest.mark.parametrize("case", ["nominal", "plus30", "minus30"])
def test_default_preset_inputs_bending_envelope(paper_runs, case):
    r = paper_runs[case]
    m = r.metrics
    assert m["time_sat_phi_settled"] == 0.0
    assert m["time_sat_delta_e_settled"] == 0.0
    # the recorded inputs after 10 s stay strictly inside the limits
    after = r.t >= 10.0
    assert np.all(r["phi"][after] > 0.05) and np.all(r["phi"][after] < 1.2)
    assert np.all(np.abs(r["delta_e"][after]) < 20 * DEG)
    for k in ("eta1", "eta2", "eta3"):
        assert np.all(np.isfinite(r[k])) and np.max(np.abs(r[k])) < 5.0
    assert m["in_envelope"]
    checked = check_requirements(m, case)
    assert all_met(checked), [c for c in checked if not c["ok"]]
    # every requirement of the shipped file that applies to the case was checked, by name
    assert [c["name"] for c in checked] == [
        q.name for q in default_requirements().items if q.applies(case)]


def test_references_reach_the_commands(paper_runs):
    r = paper_runs["nominal"]
    # the prefilters settle on the +1000 ft/s, +10000 ft commands within 300 s
    assert r["V_d"][-1] == pytest.approx(7846.4 + 1000.0, abs=1.0)
    assert r["h_d"][-1] == pytest.approx(85000.0 + 10000.0, abs=10.0)
    assert r["V"][-1] == pytest.approx(r["V_d"][-1], abs=0.1)
    assert r["h"][-1] == pytest.approx(r["h_d"][-1], abs=1.0)


@pytest.mark.parametrize("preset", ["full-scaled", "paper"])
def test_other_presets_run_and_report(preset):
    r = simulate(controller=preset, scenario=paper_scenario(uncertainty="nominal"))
    assert r.status in ("completed", "left envelope", "non-finite")
    assert len(r.t) > 0 and np.all(np.isfinite(r.final_state))
    if r.status != "completed":
        # a stopped run says which bound, when, and the last finite state, and keeps its data
        assert "t = " in r.message and "last state inside the envelope" in r.message
        assert r.t[-1] < 300.0
        assert r.metrics["in_envelope"] is False


def test_paper_preset_loses_the_vehicle_cleanly():
    """beta_k = 1 and theta(0) ~ U[-1, 1] as printed in the paper cannot fly this model."""
    r = simulate(controller="paper", scenario=paper_scenario())
    assert r.status == "left envelope"
    assert "alpha" in r.message or "V" in r.message or "h" in r.message
    assert r.t[-1] < 10.0
    assert np.all(np.isfinite(r.states))


@pytest.mark.parametrize("case", ["plus30", "minus30"])
def test_adaptation_beats_the_baseline_without_it(paper_runs, case):
    """The IT2 fuzzy adaptation earns its place: with +/-30 % coefficient errors the default preset
    tracks V and estimates alpha better than the same controller with adaptation off."""
    base = simulate(controller="nominal-backstepping", scenario=paper_scenario(uncertainty=case))
    assert base.completed
    assert np.all(base["theta_norm_q"] == 0.0) and np.all(base["fuzzy_V"] == 0.0)
    adaptive = paper_runs[case].metrics
    assert adaptive["max_abs_e_V_settled"] < 0.6 * base.metrics["max_abs_e_V_settled"]
    assert adaptive["max_abs_alpha_error_settled"] < 0.5 * base.metrics["max_abs_alpha_error_settled"]
