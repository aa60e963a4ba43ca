"""The design checker of Theorem 1 (Section VI) against hand-computed conditions."""

import json
import math

import numpy as np
import pytest

from fahv.design_check import (KAPPA_PRIME, check_design, g_gamma_bounds, optimise_epsilons,
                               render_design_check, theorem_conditions)
from fahv.vehicle.parameters import default_parameters

GAINS = {"k_h": 0.4, "k_gamma": 4.0, "k_alpha": 1.0, "k_q": 40.0, "k_V": 2.0}
SIGMA = {"V": 0.01, "gamma": 0.1}
BETA = {"V": 1.0, "gamma": 0.0}


def test_conditions_by_hand():
    conds = {c.name: c for c in theorem_conditions(3.0, 0.1, 0.2, (0.1, 0.01, 0.01), GAINS,
                                                   SIGMA, BETA)}
    # (a) -3 + 0.2/(2 0.1) + 1 = -1; (b) -0.1 + 0.2 0.1/2 + 0.02/2 = -0.08
    assert conds["(a) observer gamma"].value == pytest.approx(-1.0)
    assert conds["(b) observer alpha"].value == pytest.approx(-0.08)
    assert conds["(a) observer gamma"].holds and conds["(b) observer alpha"].holds
    assert not conds["(c) k_h"].holds and conds["(c) k_gamma"].holds
    assert not conds["(e) beta_gamma"].holds and conds["(e) beta_V"].holds
    # eps1 too small breaks (a): -3 + 0.2/(2 0.01) + 1 = 8
    a = {c.name: c for c in theorem_conditions(3.0, 0.1, 0.2, (0.01, 0.01, 0.01), GAINS, SIGMA,
                                               BETA)}["(a) observer gamma"]
    assert a.value == pytest.approx(8.0) and not a.holds


def _view(k_o):
    return {"k_o": k_o, "gains": {"k_h": 2.5, "k_gamma": 4.0, "k_alpha": 1.0, "k_q": 40.0,
                                  "k_V": 2.0},
            "sigma": {"V": 0.01}, "beta": {"V": 1.0}, "theta_dist2": {"V": 9.0},
            "kappas": [1.0], "delta": {"gamma": 0.01, "alpha": 0.01}, "A_bar": 50.0}


def test_epsilon_interval_and_infeasibility():
    # (a), (b) hold for some eps1 iff g_max/(2 (k_o - 1)) < 2 g_min/g_max
    assert optimise_epsilons(_view(1.05), 0.1, 0.2) is None   # 2 > 1: no eps1
    eps = optimise_epsilons(_view(10.0), 0.1, 0.2)
    assert eps is not None
    assert 0.2 / 18.0 < eps[0] < 1.0
    conds = theorem_conditions(10.0, 0.1, 0.2, eps, _view(10.0)["gains"], {"V": 0.01},
                               {"V": 1.0})
    assert all(c.holds for c in conds)


def test_g_gamma_bounds_by_hand():
    par = default_parameters()
    b = g_gamma_bounds(par, scenarios=["paper"])

    def g(V, h):
        rho = par["rho0"] * math.exp(-(h - par["h0"]) / par["hs"])
        return 0.5 * rho * V * V * par["S"] * par["CL_a"] / (par["m"] * V)

    # g = rho V S CL_a/(2 m): smallest at the slowest, highest corner, largest at the fastest, lowest
    assert b["envelope"][0] == pytest.approx(g(7000.0, 135000.0), rel=1e-12)
    assert b["envelope"][1] == pytest.approx(g(11000.0, 70000.0), rel=1e-12)
    # the paper's manoeuvre starts at (7846.4, 85000) and ends near (8846.4, 95000)
    lo, hi = b["manoeuvre"]
    assert lo <= g(8846.4, 95000.0) * 1.0001 and hi >= g(7846.4, 85000.0) * 0.9999
    assert hi == pytest.approx(g(7846.4, 85000.0), rel=1e-3)


@pytest.fixture(scope="module")
def checks():
    return {p: check_design(p, n_truths=20)
            for p in ("default", "nominal-backstepping", "robust", "robust-ins")}


def test_default_preset_satisfies_the_theorem(checks):
    chk = checks["default"]
    assert chk.all_hold
    g_lo, g_hi = chk.g_gamma["manoeuvre"]
    e1, e2, e3 = chk.epsilons
    assert g_hi / (2 * (10.0 - 1.0)) < e1 < 2 * g_lo / g_hi
    # c by hand: the smallest rate of (44) at these eps (sigma_V = 0.01 is the slowest)
    rates = [2 * (10 - g_hi / (2 * e1) - 1), 2 * (g_lo - g_hi * e1 / 2 - (e2 + e3) / 2),
             2 * (2.5 - 0.5), 2 * (4 - 0.5), 2 * (1 - 0.5), 80.0, 4.0, 0.01, 0.1, 0.1, 0.1]
    assert chk.c == pytest.approx(min(rates))
    assert chk.terms["4 kappa'"] == pytest.approx(4 * KAPPA_PRIME * 1.0)
    # lambda is the sum of its terms; the ultimate bounds follow from lambda/c
    lam = sum(v for k, v in chk.terms.items() if isinstance(v, float) and k != "A_bar")
    assert chk.lam == pytest.approx(lam)
    assert chk.bounds["e_V"] == pytest.approx(math.sqrt(2 * chk.lam / chk.c))
    assert chk.bounds["e_h"] == pytest.approx(1e4 * chk.bounds["e_V"])


def test_baseline_without_adaptation_fails_beta(checks):
    chk = checks["nominal-backstepping"]
    failed = {c.name for c in chk.conditions if not c.holds}
    assert failed == {"(e) beta_V", "(e) beta_gamma", "(e) beta_alpha", "(e) beta_q"}
    assert math.isnan(chk.c)


def test_robust_uses_its_observer(checks):
    chk = checks["robust"]
    assert chk.observer.startswith("robust")
    names = [c.name for c in chk.conditions]
    assert names[0] == "(a, b) robust observer" and "(a) observer gamma" not in names
    assert chk.conditions[0].value > 0 and chk.all_hold
    assert any("ours" in n for n in chk.notes)
    text = render_design_check(chk)
    assert "robust" in text and "n/a" in text


def test_robust_checks_its_exact_altitude_observer_too(checks):
    """(R3c): the observer flown with an exact altitude sensor is checked beside the noisy one.
    Its slowest observable mode is the gyro bias's, as for the noisy design, so the two rates
    nearly agree, and the 4 x lower design noise does not make it slower. ``robust-ins`` has
    no such design."""
    from fahv.design_check import robust_observer_rates
    from fahv.control.robust_settings import load_robust

    chk = checks["robust"]
    cond = {c.name: c for c in chk.conditions}
    exact = cond["(a, b) exact-altitude observer (R3c)"]
    noisy = cond["(a, b) robust observer"].value
    assert exact.holds and noisy <= exact.value < 1.01 * noisy
    s = load_robust("robust")
    by_hand = s.replace(observer__altitude_noise=s.exact_altitude.altitude_noise,
                        observer__initial_altitude=s.exact_altitude.initial_altitude,
                        observer__initial_lift_slope=s.exact_altitude.initial_lift_slope)
    g_lo, g_hi = chk.g_gamma["manoeuvre"]
    assert exact.value == pytest.approx(robust_observer_rates(by_hand, g_lo, g_hi)["slowest"],
                                        rel=1e-12)
    assert not any("R3c" in c.name for c in checks["robust-ins"].conditions)


def test_robust_ins_checks_the_observer_with_hdot(checks):
    chk = checks["robust-ins"]
    assert "hdot" in chk.observer and "hdot" not in checks["robust"].observer
    assert chk.conditions[0].name == "(a, b) robust observer" and chk.all_hold


def test_cli_check_design(tmp_path):
    from typer.testing import CliRunner

    from fahv.cli import app

    out = tmp_path / "check.json"
    res = CliRunner().invoke(app, ["check-design", "--controller", "default", "--json", str(out)])
    assert res.exit_code == 0, res.output
    assert "| (a) observer gamma |" in res.output
    data = json.loads(out.read_text())
    assert data[0]["controller"] == "default" and data[0]["all_hold"] is True
    bad = CliRunner().invoke(app, ["check-design", "--controller", "no-such"])
    assert bad.exit_code == 2
    assert np.isfinite(data[0]["c"])
