"""Requirements as data: the shipped file, its validation, checks by name, and the oscillation
measure (flags the limit cycle of the descend-while-accelerating manoeuvre, passes the paper cases)."""

import math

import numpy as np
import pytest

from fahv.config import ConfigError
from fahv.sim.requirements import (all_met, check_requirements, default_requirements,
                                   failed_names, load_requirements)
from fahv.sim.run import simulate
from fahv.sim.scenario import paper_scenario


def test_shipped_requirements_have_units_reasons_and_unique_names():
    reqs = default_requirements()
    names = reqs.names()
    assert len(set(names)) == len(names) >= 10
    for r in reqs.items:
        assert r.reason.strip() and (r.max is None) != (r.min is None)
    assert "no_sustained_oscillation" in names and "inside_envelope" in names
    # the alpha-estimate requirement differs between the nominal and the perturbed model
    nominal = {r.name for r in reqs.applicable("nominal")}
    perturbed = {r.name for r in reqs.applicable("plus30")}
    assert "angle_of_attack_estimate_nominal" in nominal - perturbed
    assert "angle_of_attack_estimate_perturbed" in perturbed - nominal


def test_a_stopped_run_fails_every_requirement():
    m = {"status": "left envelope", "max_abs_e_h": 0.0, "completed": 0.0}
    assert not any(c["ok"] for c in check_requirements(m, "nominal"))


def test_checks_by_name_with_limits():
    m = {"status": "completed", "max_abs_e_h_settled": 3.5, "max_abs_e_V_settled": 0.1,
         "max_abs_e_h": 4.0, "max_abs_e_V": 0.2, "max_abs_gamma_error_settled_deg": 0.01,
         "max_abs_alpha_error_settled_deg": 0.2, "time_at_limit_settled": 0.0,
         "max_abs_eta": 1.0, "rms_q_hp_final_deg": 0.01, "completed": 1.0}
    checked = check_requirements(m, "nominal")
    assert failed_names(checked) == ["altitude_tracking_settled",
                                     "angle_of_attack_estimate_nominal"]
    assert all_met(check_requirements({**m, "max_abs_e_h_settled": 1.0}, "plus30"))
    m["max_abs_eta"] = math.nan
    assert "bending_bounded" in failed_names(check_requirements(m, "plus30"))


@pytest.mark.parametrize("text, match", [
    ("[[requirement]]\nname='a'\nmeasure='x'\nunit=''\nreason='r'\n", "exactly one of"),
    ("[[requirement]]\nname='a'\nmeasure='x'\nunit=''\nreason=''\nmax=1\n", "reason"),
    ("[[requirement]]\nname='a'\nmeasure='x'\nunit=''\nreason='r'\nmax=1\nwhen='x'\n", "when"),
    ("[[requirement]]\nname='a'\nmeasure='x'\nmax=1\n", "missing"),
    ("[[requirement]]\nname='a'\nmeasure='x'\nunit=''\nreason='r'\nmax=1\nbogus=2\n", "bogus"),
    ("name='x'\n", "no \\[\\[requirement\\]\\]"),
    ("[measures]\nfinal_window=-1\n[[requirement]]\nname='a'\nmeasure='x'\nunit=''\n"
     "reason='r'\nmax=1\n", "final_window"),
])
def test_bad_requirement_files_name_the_problem(tmp_path, text, match):
    p = tmp_path / "req.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_requirements(p)


def test_oscillation_requirement_passes_the_paper_cases(paper_runs):
    for case, r in paper_runs.items():
        assert r.metrics["rms_q_hp_final_deg"] < 1e-3, case


def test_oscillation_requirement_flags_the_limit_cycle():
    """plus30, V +1000 ft/s and h -5000 ft: a 2.5 Hz limit cycle with the elevator and phi
    bang-bang. The run completes, but the requirement fails it."""
    sc = paper_scenario(uncertainty="plus30", commands__h_step=-5000.0)
    r = simulate(controller="default", scenario=sc)
    assert r.status == "completed"
    m = r.metrics
    assert m["rms_q_hp_final_deg"] > 1.0
    assert m["max_abs_delta_e_rate_deg"] > 100.0
    failed = failed_names(check_requirements(m, "plus30"))
    assert "no_sustained_oscillation" in failed
    # the measure sees the oscillation's own signal: q over the last 60 s swings by tens of deg/s
    last = r.t >= 240.0
    assert np.ptp(np.degrees(r["q"][last])) > 20.0
