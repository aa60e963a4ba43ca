"""The robust controller (ours, docs/robust.md): settings, registration, the kernel at a trim, and
closed-loop runs of the paper scenario, a short Monte Carlo and the manoeuvre library."""

import math
from importlib import resources

import numpy as np
import pytest

from fahv.config import ConfigError
from fahv.control.presets import block_preset, block_preset_names
from fahv.control.robust import (C_ALPHA_HAT, DIAG_NAMES, N_PARAMETERS, PARAMETER_NAMES,
                                 STATE_NAMES, RobustController, robust_step)
from fahv.control.robust_settings import RobustSettings, load_robust
from fahv.sim.requirements import check_requirements, failed_names
from fahv.sim.run import prepare, simulate
from fahv.sim.scenario import load_scenario, paper_scenario
from fahv.vehicle.parameters import default_parameters


def test_shipped_preset_is_the_documented_defaults():
    shipped = load_robust("robust")
    assert shipped.replace(description="") == RobustSettings()
    assert "ours" in shipped.description


@pytest.mark.parametrize("preset", ["robust", "robust-ins"])
def test_every_value_of_the_preset_file_has_a_comment(preset):
    ref = resources.files("fahv") / "data" / "presets" / f"{preset}.toml"
    lines = ref.read_text().splitlines()
    values = [ln for ln in lines if "=" in ln and not ln.startswith(("#", "[", "name", "desc"))]
    assert len(values) > 60
    missing = [ln for ln in values if "#" not in ln]
    assert not missing, missing


@pytest.mark.parametrize("change, key", [
    ({"notch__zeta_num": 0.05}, "notch.zeta_num"),
    ({"protection__alpha_min_deg": 7.0}, "protection.alpha_min_deg"),
    ({"observer__initial_altitude": 3.0}, "observer.initial_altitude"),
    ({"gains__k_q": -1.0}, "gains.k_q"),
    ({"gains__altitude_gain_max": 0.5}, "gains.altitude_gain_max"),
    ({"gains__altitude_gain_large": 0.9}, "gains.altitude_gain_large"),
    ({"gains__altitude_error_large": -1.0}, "gains.altitude_error_large"),
    ({"filters__alpha_omega_settled": 10.0}, "filters.alpha_omega_settled"),
    ({"observer__pitch_rate_engagement": 0.5}, "observer.pitch_rate_engagement"),
    ({"observer__velocity_engagement": 0.9}, "observer.velocity_engagement"),
])
def test_invalid_settings_name_the_key(change, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        RobustSettings().replace(**change)


def test_unknown_preset_or_file_is_refused():
    with pytest.raises(ConfigError, match="neither a preset"):
        load_robust("no-such-preset")


def test_preset_registered_and_labelled_ours():
    assert "robust" in block_preset_names()
    block = block_preset("robust")
    assert isinstance(block, RobustController)
    assert "ours" in block.describe()["controller"]
    assert "ours" in (RobustController.__doc__ or "")
    assert len(PARAMETER_NAMES) == N_PARAMETERS
    assert STATE_NAMES[C_ALPHA_HAT] == "alpha_hat"


def _kernel_at_trim(preset: str):
    """The kernel's inputs at the nominal level trim with a constant reference: the prepared run,
    its parameters and data, the sensor vector, the reference and the scratch."""
    from fahv.vehicle.sensors import N_SENSORS, true_signals
    sc = paper_scenario(commands__V_step=0.0, commands__h_step=0.0, duration=20.0)
    run = prepare(None, preset, sc, profile="ideal")
    pc, data = run.ctrl
    y = np.zeros(N_SENSORS)
    true_signals(run.z0[:11], y)
    r = np.array([y[0], 0.0, 0.0, y[1], 0.0, 0.0])
    work = np.zeros(int(run.blocks[4][12]))
    return run, pc, data, y, r, work


def test_controller_is_at_rest_at_a_level_trim():
    """No commands change and no estimate moves at the nominal trim with a constant reference."""
    from fahv.sim.loop import Z_CTRL
    run, pc, data, y, r, work = _kernel_at_trim("robust")
    xc = run.z0[Z_CTRL:].copy()
    u, dxc, diag = np.zeros(2), np.zeros(xc.size), np.zeros(len(DIAG_NAMES))
    robust_step(0.0, xc, y, r, pc, data, work, u, dxc, diag)
    from fahv.vehicle.trim import trim_level
    tr = trim_level(y[0], y[1], run.vehicle)
    assert u[0] == pytest.approx(tr.phi, abs=2e-4)
    assert u[1] == pytest.approx(tr.delta_e, abs=1e-4)   # the control-oriented model (14)-(16)
    # estimates at rest: the model's flight-path rate at the trim is 1e-6 rad/s (it neglects
    # cos(alpha) and the thrust's alpha-dependence), 0.0007 deg of alpha in 10 s
    assert abs(dxc[0]) < 1e-3                            # h_hat, ft/s
    assert abs(dxc[1]) < 5e-6 and abs(dxc[C_ALPHA_HAT]) < 5e-6   # gamma_hat, alpha_hat, rad/s


@pytest.mark.parametrize("axis", ["q", "V"])
def test_predictor_engagement_schedule_in_the_kernel(axis):
    """(R12a) in the kernel: while the lift is being learnt (P_dd above sd_ref^2) the predictor's
    injection is factor x l (l_q, l_V) and its residual learns factor^2 x faster; with the lift
    learnt (P_dd = 0) the factor has no effect. At t = 0 the pitch-rate predictor has the boost
    (R12b) on top: the same difference is ``pitch_rate_boost`` times larger, the velocity
    predictor's is not."""
    from fahv.control.robust import (C_Q_HAT, C_THETA, C_V_HAT, I_P_DD, P_L_Q, P_L_V,
                                     P_Q_BOOST, P_Q_ENGAGE, P_V_ENGAGE)
    from fahv.sim.loop import Z_CTRL
    run, pc, data, y, r, work = _kernel_at_trim("robust")
    # a prediction error beyond the dead-zone: rad/s (q) or ft/s (V)
    c_hat, c_y, p_l, p_k, e = ((C_Q_HAT, 2, P_L_Q, P_Q_ENGAGE, 0.01) if axis == "q" else
                               (C_V_HAT, 0, P_L_V, P_V_ENGAGE, 0.5))
    out = {}
    for t in (0.0, 1.0):                     # with the boost (R12b) and after it
        for P_dd in (1e-5, 0.0):
            for k in (1.0, 2.0):
                xc = run.z0[Z_CTRL:].copy()
                xc[c_hat] = y[c_y] - e
                xc[I_P_DD] = P_dd
                p = pc.copy()
                p[p_k] = k
                u, dxc, diag = np.zeros(2), np.zeros(xc.size), np.zeros(len(DIAG_NAMES))
                robust_step(t, xc, y, r, p, data, work, u, dxc, diag)
                out[t, P_dd, k] = dxc.copy()
    M2 = data[3].shape[0]
    tq = slice(C_THETA + 2 * M2, None) if axis == "q" else slice(C_THETA, C_THETA + M2)
    fast, slow = out[1.0, 1e-5, 2.0], out[1.0, 1e-5, 1.0]
    assert fast[c_hat] - slow[c_hat] == pytest.approx(pc[p_l] * e, rel=1e-9)
    assert np.abs(slow[tq]).max() > 0.0
    assert np.allclose(fast[tq], 4.0 * slow[tq], rtol=1e-9, atol=0.0)
    assert np.array_equal(out[1.0, 0.0, 2.0], out[1.0, 0.0, 1.0])
    boost = pc[P_Q_BOOST] if axis == "q" else 1.0
    assert boost > 1.0 or axis == "V"
    fast0, slow0 = out[0.0, 1e-5, 2.0], out[0.0, 1e-5, 1.0]
    assert fast0[c_hat] - slow0[c_hat] == pytest.approx(boost * pc[p_l] * e, rel=1e-9)


@pytest.mark.parametrize("feedforward", [False, True])
def test_moment_feedforward_in_the_kernel(feedforward):
    """(R12d) in the kernel: with the moment feedforward the elevator law cancels the
    predictor's injection l_q e as well as the learnt moment: at a prediction error e the
    command moves by about -l_q e/g_q; without it the command ignores e (the predictor still
    learns from it)."""
    from fahv.control.robust import C_Q_HAT, D_G_Q, D_MOMENT_FF, I_P_DD, P_L_Q, P_MOMENT_FF
    from fahv.sim.loop import Z_CTRL
    from fahv.vehicle.sensors import S_Q
    run, pc, data, y, r, work = _kernel_at_trim("robust-ins")
    p = pc.copy()
    p[P_MOMENT_FF] = float(feedforward)
    de = {}
    for e in (0.0, 0.002):                 # rad/s: the truth pitches up faster than modelled
        xc = run.z0[Z_CTRL:].copy()
        xc[C_Q_HAT] = y[S_Q] - e
        xc[I_P_DD] = 0.0                   # lift learnt, t = 1 s: l_q without (R12a), (R12b)
        u, dxc, diag = np.zeros(2), np.zeros(xc.size), np.zeros(len(DIAG_NAMES))
        robust_step(1.0, xc, y, r, p, data, work, u, dxc, diag)
        de[e] = u[1]
        w = diag[D_MOMENT_FF]
        assert w == (pytest.approx(pc[P_L_Q] * e, rel=1e-9) if feedforward else 0.0)
    shift = de[0.002] - de[0.0]
    if feedforward:
        assert shift == pytest.approx(-pc[P_L_Q] * 0.002 / diag[D_G_Q], rel=0.05)
    else:
        assert shift == 0.0


def test_eigenvalues_cover_the_fast_filters():
    ev = RobustController().eigenvalues()
    # the fastest: the pitch-rate predictor at t = 0, l_q x engagement x boost (R12b) = 80 1/s
    assert min(e.real for e in ev) == pytest.approx(-80.0)
    # the first innovation gain (0.6 ft / 1 ft)^2 / 10 ms
    assert any(e.real == pytest.approx(-36.0) for e in ev)
    assert any(abs(abs(e) - 21.35) < 1e-6 for e in ev)   # the notch poles


@pytest.mark.parametrize("preset", ["robust", "robust-ins"])
def test_sampled_50_hz_flies(preset):
    """A 50 Hz flight computer (the realism study's element): the observer's covariance (R3) is
    integrated by one RK4 step per 20 ms sample; its first decay 2 x 36 1/s stays inside RK4's
    stability region (it went non-finite within 0.1 s with a 1 ft initial altitude sigma); with
    the vertical velocity (R3b) and the moment feedforward (R12d) too."""
    from fahv.sim.profiles import profile_preset

    prof = profile_preset("ideal").with_overrides(
        {"flight_computer": {"mode": "sampled", "rate": 50.0}})
    r = simulate(controller=preset, scenario=paper_scenario(uncertainty="minus30",
                                                              duration=20.0), profile=prof)
    assert r.completed, r.message
    assert r.metrics["max_abs_e_h"] < 5.0
    assert np.isfinite(r["alpha_hat"]).all()


@pytest.fixture(scope="module")
def paper_runs():
    return {(prof, case): simulate(controller="robust",
                                   scenario=paper_scenario(uncertainty=case), profile=prof)
            for prof in ("ideal", "realistic") for case in ("nominal", "plus30", "minus30")}


@pytest.mark.parametrize("prof", ["ideal", "realistic"])
@pytest.mark.parametrize("case", ["nominal", "plus30", "minus30"])
def test_paper_scenario_meets_every_requirement(paper_runs, prof, case):
    r = paper_runs[(prof, case)]
    assert r.completed, r.message
    assert failed_names(check_requirements(r.metrics, case)) == []


@pytest.mark.parametrize("prof", ["ideal", "realistic"])
@pytest.mark.parametrize("case", ["nominal", "plus30", "minus30"])
def test_ins_preset_meets_every_requirement_of_the_paper_scenario(prof, case):
    r = simulate(controller="robust-ins", scenario=paper_scenario(uncertainty=case), profile=prof)
    assert r.completed, r.message
    assert failed_names(check_requirements(r.metrics, case)) == []


def test_alpha_estimate_converges_without_model_error(paper_runs):
    """With the exact model and ideal sensors the estimate is within 0.01 deg after 10 s (the
    paper's observer, (28) without injection, leaves the lift-model error; here there is none)."""
    m = paper_runs[("ideal", "nominal")].metrics
    assert m["max_abs_alpha_error_settled_deg"] < 0.01


def test_realistic_noise_does_not_shake_the_pitch_loop(paper_runs):
    """1 ft of altitude noise: the oscillation measure stays near half its 0.1 deg/s limit with
    the nominal and the stronger (plus30) vehicle; minus30 (less lift and moment) is closer."""
    osc = {c: paper_runs[("realistic", c)].metrics["rms_q_hp_final_deg"]
           for c in ("nominal", "plus30", "minus30")}
    assert osc["nominal"] < 0.06 and osc["plus30"] < 0.06 and osc["minus30"] < 0.1, osc


def test_short_monte_carlo_realistic():
    """20 random30 draws, 40 s, realistic profile: no vehicle lost (before the fuel protection
    (R4c), draw 11, net direct lift +0.43, whose elevator pegs at 20 deg in the first second, was
    lost); most meet every requirement except the oscillation measure (no settled final window in
    40 s)."""
    from fahv.sim.montecarlo import run_monte_carlo

    res = run_monte_carlo(20, seed=1, controller="robust", scenario=paper_scenario(duration=40.0),
                          profile="realistic", progress=False)
    lost = [r["run"] for r in res.runs if r["status"] != "completed"]
    assert not lost, lost
    ok = [set(r["failed_requirements"]) <= {"no_sustained_oscillation"} for r in res.runs]
    assert np.mean(ok) >= 0.6


@pytest.mark.parametrize("preset", ["robust", "robust-ins"])
@pytest.mark.parametrize("prof", ["ideal", "realistic"])
def test_fastest_prefilters_are_governed_not_lost(prof, preset):
    """0.1 rad/s prefilters: the governor keeps the vehicle; only tracking during the governed
    phase (and what it entails) fails."""
    r = simulate(controller=preset, scenario=load_scenario("paper-prefilters-0.1"), profile=prof)
    assert r.completed, r.message
    failed = set(failed_names(check_requirements(r.metrics, "nominal")))
    assert failed <= {"altitude_tracking_settled", "altitude_tracking_run",
                      "velocity_tracking_settled", "velocity_tracking_run"}
    assert r["governor_h"][: int(5.0 / 0.05)].max() == 1.0   # the bound binds at the start


@pytest.mark.parametrize("lift_walk", [1e-5, 5e-6])
def test_ins_lift_walk_follows_the_governed_climb(lift_walk):
    """``robust-ins``, paper-prefilters-0.1 minus30, realistic loop: while both governors bind
    the flight condition changes fast and the lift error of the new condition goes into
    alpha_hat unless the lift residual follows it. With the preset's lift walk (1e-5) the alpha
    estimate meets its 0.25 deg requirement after 10 s (0.20 deg); with robust's 5e-6 it does
    not (0.26 deg)."""
    import dataclasses

    s = load_robust("robust-ins")
    assert s.observer.lift_walk == 1e-5
    s = dataclasses.replace(s, observer=dataclasses.replace(s.observer, lift_walk=lift_walk))
    sc = load_scenario("paper-prefilters-0.1").replace(uncertainty="minus30")
    r = simulate(controller=RobustController(s), scenario=sc, profile="realistic")
    assert r.completed, r.message
    err = r.metrics["max_abs_alpha_error_settled_deg"]
    failed = failed_names(check_requirements(r.metrics, "minus30"))
    if lift_walk == 1e-5:
        assert err < 0.22 and "angle_of_attack_estimate_perturbed" not in failed, err
    else:
        assert err > 0.25 and "angle_of_attack_estimate_perturbed" in failed, err
    assert r.metrics["rms_q_hp_final_deg"] < 0.1


LIBRARY = ["descent", "climb", "climb-decelerating", "descent-accelerating",
           "paper-prefilters-0.06", "paper-prefilters-0.1"]


@pytest.mark.slow
@pytest.mark.parametrize("prof", ["ideal", "realistic"])
@pytest.mark.parametrize("case", ["nominal", "plus30", "minus30"])
@pytest.mark.parametrize("name", LIBRARY)
@pytest.mark.parametrize("preset", ["robust", "robust-ins"])
def test_library_no_vehicle_lost(name, case, prof, preset):
    r = simulate(controller=preset, scenario=load_scenario(name).replace(uncertainty=case),
                 profile=prof)
    assert r.completed, r.message
    assert math.isfinite(r.metrics["rms_q_hp_final_deg"])


@pytest.mark.slow
@pytest.mark.parametrize("preset, prof, target", [
    ("robust", "ideal", 0.95),
    pytest.param("robust", "realistic", 0.90, marks=pytest.mark.xfail(
        reason="V, h, q only: the realistic target of issue 13 is not reached (docs/robust.md, "
               "section 3: 0 lost, 84.7 %)", strict=True)),
    ("robust-ins", "ideal", 0.95), ("robust-ins", "realistic", 0.90)])
def test_monte_carlo_targets(prof, target, preset):
    """random30, 1000 draws, seed 1: no vehicle lost and the issue's success rate (docs/robust.md,
    sections 3 and 4: `robust` 0 lost, 97.2 % ideal; `robust-ins` 0 lost, 99.0 % and 97.0 %)."""
    from fahv.sim.montecarlo import run_monte_carlo

    res = run_monte_carlo(1000, seed=1, controller=preset, profile=prof, progress=False)
    assert all(r["status"] == "completed" for r in res.runs)
    assert res.success_rate >= target


def test_start_priors_cover_the_uncertainty_class():
    """The lift-residual prior of (R3) against what the vehicle starts with: the truth's
    flight-path rate at the nominal trim over 300 random30 draws (1-sigma about 1e-3 rad/s) and
    in the +/-30 % cases (1.2e-3) lies within 1.5 sigma of the prior, which is not wider than
    three times the class's spread; the lift-slope prior is the class's 30 %."""
    from fahv.sim.montecarlo import MonteCarloStudy, draw_run
    from fahv.vehicle.trim import trim_level
    from fahv.vehicle.uncertainty import apply_perturbation, uncertainty_case

    priors = _example("robust_priors")
    vehicle, sc = default_parameters(), paper_scenario()
    ist = sc.initial_state
    x0, trim = ist.as_array(), trim_level(ist.V, ist.h, vehicle)

    def residual(truth):
        return priors.start_residual(truth, x0, trim)

    draws = np.array([residual(draw_run(MonteCarloStudy(n_runs=i + 1, seed=1), i, vehicle, None,
                                        sc, None)[0]) for i in range(300)])
    corners = [residual(apply_perturbation(vehicle, uncertainty_case(c, 0)))
               for c in ("plus30", "minus30")]
    ob = load_robust("robust").observer
    assert 0.8e-3 < draws.std() < 1.2e-3, draws.std()
    assert np.abs(draws).max() < 1.5 * ob.initial_lift
    assert max(abs(c) for c in corners) < ob.initial_lift < 3.0 * draws.std()
    assert ob.initial_lift_slope == 0.3


#: the observer's start priors before they were matched to the uncertainty class (docs/robust.md)
NARROW_SLOPE_PRIOR = {"initial_lift": 3e-3, "initial_lift_slope": 0.1}


@pytest.mark.parametrize("priors", ["shipped", "narrow slope"])
@pytest.mark.parametrize("walk", [None, 0.0])
def test_innovation_test_keeps_a_drifting_observer(walk, priors):
    """(R3a) in the loop: random30 seed 2 draw 436 (ideal loop, net direct lift +0.33). With the
    lift-slope prior at a third of the 30 % class it drifts without the innovation test (the
    altitude estimate leaves the measurement, alpha_hat follows; the design before (R4b), (R6a),
    (R12c) lost the vehicle at about 23 s); with the test the lift walk opens and the estimates
    stay with the truth. With the shipped priors the slope state takes the error and the
    observer does not drift, test or not. Flown with the observer table's altitude filter (the
    exact-altitude design (R3c) off), the design the drift was found with: with (R3c) this ideal
    draw does not drift even without the test."""
    import dataclasses

    s = load_robust("robust").replace(exact_altitude__enabled=False)
    ob = s.observer
    if priors != "shipped":
        ob = dataclasses.replace(ob, **NARROW_SLOPE_PRIOR)
    if walk is not None:
        ob = dataclasses.replace(ob, inflation_walk=walk)
    r = _draw(2, 436, dataclasses.replace(s, observer=ob), 30.0)
    assert r.completed, r.message
    drift = np.abs(r["innovation_h"][r["t"] > 10.0]).max()
    alpha_error = r.metrics["max_abs_alpha_error_settled_deg"]
    if walk is None and priors != "shipped":
        assert np.abs(r["innovation_mean"]).max() > 0.5     # the test did fire
    if walk is None or priors == "shipped":
        assert drift < 2.0 and alpha_error < 0.25, (drift, alpha_error)
    else:
        assert drift > 5.0 and alpha_error > 0.5, (drift, alpha_error)


#: the elevator effectiveness (R12c) learnt as before the start-up boost was taken off it and
#: the move gate added (``robust-ins``' learning): the design earlier changes were made with
OLD_EFFECTIVENESS_LEARNING = {"adaptation__elevator_boost": True,
                              "adaptation__elevator_move_deg": 0.0}


def _draw(seed: int, index: int, settings, duration: float, profile: str = "ideal"):
    """Draw ``index`` of a random30 study with ``seed``, flown as the study flies it (its truth
    and its noise), for ``duration`` s."""
    from fahv.sim.montecarlo import MonteCarloStudy, draw_run
    from fahv.sim.run import run_prepared

    sc = paper_scenario(duration=duration)
    truth, _, _ = draw_run(MonteCarloStudy(n_runs=index + 1, seed=seed), index,
                           default_parameters(), settings, sc, None)
    return run_prepared(prepare(None, RobustController(settings), sc, truth=truth,
                                profile=profile, noise_key=(seed, index)))


@pytest.mark.parametrize("taper", [True, False])
def test_large_error_taper_stops_the_relay_oscillation(taper):
    """(R10) in the loop: random30 seed 2 draw 315, realistic, lost by `robust` at 262 s before
    the large-error taper. Its start swings the altitude by 13 ft, the alpha command runs between
    its limits, and with the stiff factor (3) at large errors the swing grows (over 100 ft by
    30-60 s); with the correction held beyond 8 ft the loop settles (under 1 ft after 30 s).
    Flown with the elevator effectiveness learnt as when the taper was made (boosted, at any
    deflection (R12c)): with the shipped learning this draw's start swings by 8 ft only and
    settles without the taper too; the taper is what holds a larger swing."""
    import dataclasses

    s = load_robust("robust").replace(**OLD_EFFECTIVENESS_LEARNING)
    if not taper:
        s = dataclasses.replace(s, gains=dataclasses.replace(s.gains, altitude_error_large=0.0))
    r = _draw(2, 315, s, 60.0, "realistic")
    t = np.asarray(r["t"])
    late = np.abs(np.asarray(r["h"]) - np.asarray(r["h_d"]))[t > 30.0].max()
    assert r.completed
    assert (late < 1.0) if taper else (late > 100.0), late


@pytest.mark.parametrize("profile", ["ideal", "realistic"])
@pytest.mark.parametrize("braking", [True, False])
def test_braking_curve_stops_a_long_catch_up(braking, profile):
    """(R6b) in the loop: random30 seed 1 draw 205 (truth trim elevator 17.5 deg) waits in the
    governor (R6a) 18000 ft behind the prefilter, then catches up. With the PD alone the governed
    reference overshoots the prefilter by hundreds of feet (about 700 ft ideal, 300 ft
    realistic) while the vehicle, at its elevator margin, lags it; on the braking curve the
    governed reference never passes the prefilter. With the elevator effectiveness learnt as
    when the curve was made (boosted, at any deflection (R12c)) the PD's overshoot loses the
    vehicle in the ideal loop (at 202 s); with the shipped learning the vehicle is kept either
    way (the overshoot stays)."""
    s = load_robust("robust").replace(governor__braking=braking)
    r = _draw(1, 205, s, 300.0, profile)
    ahead = (np.asarray(r["h_g"]) - np.asarray(r["h_d"])).max()
    assert r.completed, r.status
    if braking:
        assert ahead < 1.0, ahead
    else:
        assert ahead > 200.0, ahead
    if not braking and profile == "ideal":
        old = s.replace(**OLD_EFFECTIVENESS_LEARNING)
        r = _draw(1, 205, old, 300.0, profile)
        ahead = (np.asarray(r["h_g"]) - np.asarray(r["h_d"])).max()
        assert not r.completed and r["t"][-1] > 150.0, r.status
        assert ahead > 300.0, ahead


@pytest.mark.parametrize("boost", [False, True])
def test_elevator_effectiveness_learns_without_the_boost(boost):
    """(R12c) at engagement: random30 seed 1 draw 851, realistic loop (CM_de -29 %, CM_alpha
    +25 %, truth trim 10.8 deg). Learnt with the pitch predictor's boost (R12b), c_q reaches the
    truth's -0.29 within 0.25 s while the surface slews at its 60 deg/s rate limit; the law's
    gain 1/(1 + c_q) rises with it, the rate-limited pitch loop oscillates with growing
    amplitude and alpha leaves the envelope before 2 s. Learnt without the boost, c_q moves
    over about a second and the pitch rate stays within a few deg/s."""
    s = load_robust("robust").replace(adaptation__elevator_boost=boost)
    r = _draw(1, 851, s, 12.0, "realistic")
    t, c_q = np.asarray(r["t"]), np.asarray(r["c_q_hat"])
    early = np.interp(0.25, t, c_q)
    if boost:
        assert not r.completed and t[-1] < 2.5, r.status
        assert early < -0.2, early
    else:
        assert r.completed, r.message
        assert early > -0.15, early
        assert np.degrees(np.abs(np.asarray(r["q"]))).max() < 8.0


@pytest.mark.parametrize("gated", [True, False])
def test_elevator_effectiveness_does_not_drift_while_held(gated):
    """(R12c) learnt in proportion to the deflection's move from its recent average: random30
    seed 1 draw 205, ideal loop (CM_de -24 %, truth trim 17.5 deg). After its start the elevator
    is held at 16-17 deg through a governed climb of 200 s; c_q is at its bound -0.35 at 140 s.
    Learning at any deflection, c_q and the moment residual explain the same moment and c_q
    drifts past the nominal (above 0 at 200 s, against the truth's -0.24), and the vehicle is
    lost at 214 s. Gated, c_q stays within 0.15 of the truth and the run goes on. Flown with the
    observer table's altitude filter (R3c off), the design the loss was found with: with (R3c)
    the ungated run completes too."""
    base = load_robust("robust").replace(exact_altitude__enabled=False)
    s = base.replace(adaptation__elevator_move_deg=base.adaptation.elevator_move_deg if gated
                     else 0.0)
    r = _draw(1, 205, s, 230.0)
    t, c_q = np.asarray(r["t"]), np.asarray(r["c_q_hat"])
    assert np.interp(140.0, t, c_q) < -0.3
    held = np.interp(200.0, t, c_q)
    if gated:
        assert r.completed, r.message
        assert abs(held + 0.24) < 0.15, held
    else:
        assert held > 0.0, held
        assert not r.completed and t[-1] > 200.0, r.status


@pytest.mark.parametrize("margin", [0.0, 1.0])
def test_fuel_cut_starts_before_the_elevator_limit(margin):
    """(R4c) with its margin: random30 seed 12 draw 139, realistic loop (truth trim 13.7 deg,
    a reaction budget of 59 ms). The elevator law asks for more than the nose-down limit within
    0.1 s; with the cut at the limit itself the fuel valve's lag leaves the thrust line's
    nose-up moment on a little longer and alpha runs away at 1.2 s. Cut from 1 deg before the
    limit, alpha turns back and the draw completes (with a large transient: it fails its
    tracking requirements, it is not lost)."""
    s = load_robust("robust").replace(protection__fuel_margin_deg=margin)
    r = _draw(12, 139, s, 12.0, "realistic")
    if margin > 0.0:
        assert r.completed, r.message
    else:
        assert not r.completed and r["t"][-1] < 2.0, r.status


#: weak-elevator draws for (R12c): seed, index, profile, settings changed, lost before (s)
WEAK_ELEVATOR_DRAWS = {
    "shipped, seed 1 draw 47": (1, 47, "realistic", {}, 4.0),
    "boosted without (R4c), seed 2 draw 84": (
        2, 84, "ideal", {**OLD_EFFECTIVENESS_LEARNING, "protection__fuel_protection": False}, 2.0),
}


@pytest.mark.parametrize("adapt", [True, False])
@pytest.mark.parametrize("case", list(WEAK_ELEVATOR_DRAWS))
def test_elevator_effectiveness_keeps_a_weak_elevator(case, adapt):
    """(R12c) in the loop. As shipped: random30 seed 1 draw 47, realistic loop (truth trim
    17.2 deg of the 20); with c_q the estimate ends weaker than nominal and the run goes on, with
    the moment residual alone following the weaker elevator alpha leaves the envelope at about
    2.5 s (the fuel protection (R4c) on in both). Learnt with the boost (R12b), as in
    `robust-ins`: seed 2 draw 84 (ideal loop; CM_de -22 %, trim 17.1 deg) is lost at about 1.2 s
    without c_q and kept with it, flown without the fuel protection (R4c), which keeps this draw
    by itself: the case isolates (R12c)."""
    seed, index, profile, changes, lost_by = WEAK_ELEVATOR_DRAWS[case]
    s = load_robust("robust").replace(adaptation__elevator_effectiveness=adapt, **changes)
    r = _draw(seed, index, s, 12.0, profile)
    if adapt:
        assert r.completed, r.message
        assert r["c_q_hat"][-1] < -0.1
    else:
        assert not r.completed and r["t"][-1] < lost_by, r.message


@pytest.mark.parametrize("bound", [True, False])
def test_trim_bounded_reference_keeps_a_vehicle_that_cannot_climb(bound):
    """(R6a) in the loop: seed 2 draw 84 cannot trim the climb's alpha within the elevator. With
    the trim bound the altitude reference waits (the governor binds, the vehicle is kept and
    misses tracking); without it the compensated errors accumulate and it is lost at ~46 s.
    Flown without the large-error taper of (R10) when the bound is off: the taper since keeps
    this draw by itself (5100 ft behind at 60 s); the test isolates (R6a)."""
    import dataclasses

    s = load_robust("robust")
    s = dataclasses.replace(s, governor=dataclasses.replace(s.governor, trim_bound=bound))
    if not bound:
        s = dataclasses.replace(s, gains=dataclasses.replace(s.gains, altitude_error_large=0.0))
    r = _draw(2, 84, s, 60.0)
    if bound:
        assert r.completed, r.message
        assert r["governor_h"].mean() > 0.5
        assert r.metrics["max_abs_e_h"] > 100.0
    else:
        assert not r.completed and r["t"][-1] > 20.0, r.message


def _example(name: str):
    """The script ``examples/<name>.py`` as a module (registered, so its dataclasses and numba
    cache resolve it)."""
    import importlib.util
    import sys
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_lost_draw_is_recoverable_by_its_physics():
    """The reaction budget of examples/robust_feasibility.py, on the truth's equations of motion
    alone (scipy, no controller): random30 seed 1 draw 47 (truth trim 17.2 deg), lost by
    `robust`, turns back if the nose-down elevator limit is commanded by 0.15 s (ideal elevator)
    or 0.08 s (realistic servo, rate limit and delay), and not if by 0.25 s or 0.11 s
    (docs/robust.md, "Out of reach": budgets 193 and 91 ms)."""
    from fahv.sim.montecarlo import MonteCarloStudy, draw_run
    from fahv.sim.profiles import load_profile
    from fahv.vehicle.trim import trim_level

    feas = _example("robust_feasibility")
    vehicle = default_parameters()
    sc = paper_scenario()
    truth, _, _ = draw_run(MonteCarloStudy(n_runs=48, seed=1), 47, vehicle, RobustController(),
                           sc, None)
    ist = sc.initial_state
    x0 = ist.as_array()
    trim = trim_level(ist.V, ist.h, vehicle)
    for prof, early, late in (("ideal", 0.15, 0.25), ("realistic", 0.08, 0.11)):
        p = load_profile(prof)
        assert feas.recovers(truth, x0, trim.phi, trim.delta_e, early, p), prof
        assert not feas.recovers(truth, x0, trim.phi, trim.delta_e, late, p), prof


def test_altitude_oracle_integrates_the_truth():
    """The oracle of examples/altitude_oracle.py integrates the truth's equations through the
    loop's actuator block (realistic servo, rate limit, delay, fuel lag) as scipy does: its
    elevator commands, replayed by solve_ivp on the same right-hand side, give the same flight
    over 0.6 s (paper-prefilters-0.06 minus30, from robust-ins's own run). The fixed RK4 step is
    first order where the rate limit switches, so the agreement is checked as convergence: the
    difference shrinks with the step and is below 0.01 deg / 0.01 ft at a quarter of the step."""
    from scipy.integrate import solve_ivp

    from fahv.vehicle.actuators import AP_DE_RATE_MAX

    oracle = _example("altitude_oracle")

    def discrepancy(dt):
        problem, run = oracle.build_problem("paper-prefilters-0.06", "minus30", "realistic", 0.6,
                                            dt=dt)
        u = oracle.first_guess(problem, run, 10.0, 1.0)
        X = problem.trajectory(u, 10.0, 1.0)
        t, cmd = problem.t, X[:, oracle.X_CMD]
        phi = np.interp(t, problem.phi_knots, u[len(problem.alpha_knots):])
        dx = np.empty(oracle.N_PLANT)
        dxa, out = np.empty(oracle.X_CMD - oracle.N_PLANT), np.empty(oracle.X_CMD)

        def f(tt, s):
            i = min(int(tt / dt), len(t) - 2)
            # the command held over the step that ends at t[i + 1]
            oracle._derivative(s, cmd[i + 1], phi[i], problem.truth, problem.actuators, dx, dxa,
                               out)
            return out.copy()

        every = int(round(0.1 / dt))
        sol = solve_ivp(f, (0.0, t[-1]), X[0, :oracle.X_CMD], t_eval=t[::every], max_step=dt / 4,
                        rtol=1e-9, atol=1e-11)
        assert sol.success
        rate_max = problem.actuators[AP_DE_RATE_MAX]
        assert (np.abs(X[:, oracle.X_DE_RATE]) >= rate_max).mean() > 0.3   # rides the rate limit
        assert np.abs(np.diff(X[:, oracle.X_DE])).max() <= rate_max * dt * (1 + 1e-9)  # surface
        a, h, de = oracle.X_ALPHA, oracle.X_H, oracle.X_DE
        return (np.abs(np.degrees(sol.y[a] - X[::every, a])).max(),               # alpha, deg
                np.abs(sol.y[h] - X[::every, h]).max(),                           # h, ft
                np.abs(np.degrees(sol.y[de] - X[::every, de])).max())             # servo, deg

    coarse, fine = discrepancy(oracle.DT), discrepancy(oracle.DT / 4)
    assert all(f < c / 2 for f, c in zip(fine, coarse)), (coarse, fine)
    assert max(fine) < 0.01, fine


@pytest.mark.slow
def test_altitude_oracle_meets_the_bound_in_the_ideal_loop():
    """The 5 ft altitude transient of paper-prefilters-0.06 minus30 (docs/robust.md, "Out of
    reach") is within the vehicle's reach in the ideal loop: an elevator and fuel history planned
    with the truth model keeps |e_h| below 2 ft over the first 2.5 s, with the velocity error within
    2 ft/s, where robust-ins has 8.6 ft."""
    oracle = _example("altitude_oracle")
    problem, run = oracle.build_problem("paper-prefilters-0.06", "minus30", "ideal", 2.5)
    u = oracle.optimise(problem, oracle.first_guess(problem, run, 10.0, 1.0), 10.0, 1.0,
                        rounds=1)
    s = oracle.summary(problem, problem.trajectory(u, 10.0, 1.0))
    own = np.abs(run["h"] - run["h_d"])[run["t"] <= 2.5].max()
    assert own > 8.0
    assert s["peak_e_h"] < 2.0 and s["peak_e_V"] < 2.0, s


def test_ins_preset_differs_in_thirteen_keys():
    """``robust-ins`` is ``robust`` with the inertial vertical velocity in its observer (R2b),
    without the exact-altitude design (R3c),
    the moment feedforward (R12d), a faster lift walk, the wider lift and lift-slope priors its
    studies were made with, the two outer-loop gains that measured gamma allows, the
    governor's PD catch-up without the braking curve (R6b), and the elevator effectiveness
    (R12c) and the fuel cut (R4c) of its studies (boosted learning at any deflection, no
    margin)."""
    import dataclasses

    base, ins = load_robust("robust"), load_robust("robust-ins")
    assert "robust-ins" in block_preset_names()
    assert not base.observer.vertical_velocity and ins.observer.vertical_velocity
    assert not base.observer.moment_feedforward and ins.observer.moment_feedforward
    ob, g = base.observer, base.gains
    same_observer = dataclasses.replace(ins.observer, vertical_velocity=False,
                                        moment_feedforward=False,
                                        initial_gamma_deg=ob.initial_gamma_deg,
                                        lift_walk=ob.lift_walk, initial_lift=ob.initial_lift,
                                        initial_lift_slope=ob.initial_lift_slope)
    assert ins.observer.lift_walk == 2.0 * ob.lift_walk
    assert (ins.observer.initial_lift, ins.observer.initial_lift_slope) == (3e-3, 0.1)
    assert same_observer == ob
    assert dataclasses.replace(ins.gains, k_gamma=g.k_gamma,
                               altitude_gain_max=g.altitude_gain_max) == g
    assert base.governor.braking and not ins.governor.braking
    assert not base.adaptation.elevator_boost and ins.adaptation.elevator_boost
    assert base.adaptation.elevator_move_deg > 0.0 and ins.adaptation.elevator_move_deg == 0.0
    assert (base.protection.fuel_margin_deg, ins.protection.fuel_margin_deg) == (1.0, 0.0)
    assert base.exact_altitude.enabled and not ins.exact_altitude.enabled
    assert dataclasses.replace(ins.exact_altitude, enabled=True) == base.exact_altitude
    assert dataclasses.replace(ins, name=base.name, description=base.description,
                               observer=ob, gains=g, governor=base.governor,
                               adaptation=base.adaptation, protection=base.protection,
                               exact_altitude=base.exact_altitude) == base
    move = base.adaptation.elevator_move_deg
    assert dataclasses.replace(ins.adaptation, elevator_boost=False,
                               elevator_move_deg=move) == base.adaptation
    assert dataclasses.replace(ins.protection, fuel_margin_deg=1.0) == base.protection
    # its first vertical-velocity gain is one the 50 Hz flight computer's RK4 integrates
    assert -min(e.real for e in RobustController(ins).eigenvalues()) <= 80.0


def test_vertical_velocity_gain_is_checked():
    with pytest.raises(ConfigError, match=r"observer\.initial_gamma_deg.*vertical_velocity_noise"):
        RobustSettings().replace(observer__vertical_velocity=True, observer__initial_gamma_deg=0.01)


def test_robust_reads_only_V_h_q():
    """``robust`` never reads the hdot channel (a 50 ft/s bias on it changes nothing);
    ``robust-ins`` does."""
    from fahv.sim.profiles import profile_preset

    bad = profile_preset("realistic").with_overrides({"sensors": {"hdot": {"bias": 50.0}}})
    sc = paper_scenario(duration=2.0, settle_time=1.0)
    for name, reads in (("robust", False), ("robust-ins", True)):
        a = simulate(controller=name, scenario=sc, profile="realistic")
        b = simulate(controller=name, scenario=sc, profile=bad)
        assert np.array_equal(a["h"], b["h"]) is not reads, name


@pytest.mark.parametrize("name", ["robust", "robust-ins"])
def test_vertical_velocity_removes_the_noisy_start_transient(name):
    """(R2b)-(R3b) in the loop: random30 seed 1 draw 19, realistic profile. From h alone the lift
    error at engagement is found through 1 ft of altitude noise, and the start transient
    exceeds the 5 ft of the run requirement; with the 0.1 ft/s vertical velocity it is found
    within a fraction of a second and the transient stays under 1 ft."""
    r = _draw(1, 19, load_robust(name), 12.0, "realistic")
    assert r.completed, r.message
    e_h = r.metrics["max_abs_e_h"]
    if name == "robust":
        assert e_h > 5.0, e_h
    else:
        assert e_h < 1.0, e_h


@pytest.mark.parametrize("feedforward", [True, False])
@pytest.mark.parametrize("prof, seed, index", [("ideal", 2, 84), ("realistic", 11, 96)])
def test_moment_feedforward_keeps_an_off_trim_start(prof, seed, index, feedforward):
    """(R12d) in the loop, ``robust-ins``: random30 draws whose truth pitches up at engagement
    (seed 2 draw 84, ideal loop; development seed 11 draw 96, realistic loop, reaction budget
    85 ms) are lost within 1.2 s when the elevator law waits for the moment residual to be
    learnt; cancelling the predictor's injection at once keeps them. Flown without the fuel
    protection (R4c), which since keeps both draws by itself: the test isolates (R12d)."""
    import dataclasses

    s = load_robust("robust-ins")
    s = dataclasses.replace(s, observer=dataclasses.replace(s.observer,
                                                            moment_feedforward=feedforward),
                            protection=dataclasses.replace(s.protection, fuel_protection=False))
    r = _draw(seed, index, s, 12.0, prof)
    if feedforward:
        assert r.completed, r.message
        assert np.abs(r["moment_feedforward"][r["t"] < 0.5]).max() > 0.1   # rad/s^2 at the start
    else:
        assert not r.completed and r["t"][-1] < 1.2, r.message


@pytest.mark.parametrize("protect", [True, False])
def test_fuel_protection_keeps_a_start_pitched_up_by_the_thrust(protect):
    """(R4c) in the loop, ``robust-ins``: random30 seed 2 draw 145, realistic loop (truth trim
    15.9 deg of the 20). The elevator law asks for more than the nose-down limit within 0.1 s
    while the velocity law raises phi from 0.24 towards 1 for the elevator's drag; the thrust
    line's nose-up moment (about 3 deg of elevator per unit phi) then takes the authority the
    recovery needs, and the vehicle is lost at 0.9 s. Cutting the thrust while the demand
    exceeds the limit keeps it."""
    import dataclasses

    s = load_robust("robust-ins")
    s = dataclasses.replace(s, protection=dataclasses.replace(s.protection,
                                                              fuel_protection=protect))
    r = _draw(2, 145, s, 12.0, "realistic")
    if protect:
        assert r.completed, r.message
        early = r["t"] < 1.0
        assert (r["fuel_limit"][early] < r["phi_0"][early]).any()     # the cut did bind
    else:
        assert not r.completed and r["t"][-1] < 1.5, r.message


@pytest.mark.parametrize("bound", [0.35, 0.6])
def test_elevator_effectiveness_bound_keeps_the_pitch_loop_gain(bound):
    """(R12c) with the projection bound, ``robust-ins``: random30 seed 1 draw 205, realistic loop
    (elevator 24 % weaker, trim near the limit for the whole climb). While the elevator holds
    near a constant deflection c_q and the moment residual explain the same moment, and c_q
    drifts; at the 0.6 bound the elevator law's gain is 2.5 x and the pitch loop chatters
    until the vehicle departs (at about 74 s). At 0.35 (the uncertainty plus a margin) it is
    kept."""
    import dataclasses

    s = load_robust("robust-ins")
    s = dataclasses.replace(s, adaptation=dataclasses.replace(s.adaptation,
                                                              bound_elevator=bound))
    r = _draw(1, 205, s, 90.0, "realistic")
    if bound < 0.5:
        assert r.completed, r.message
        assert np.abs(r["c_q_hat"]).max() <= 1.01 * bound    # projection on the derivative
    else:
        assert not r.completed and r["t"][-1] > 40.0, r.message
        assert r["c_q_hat"].min() < -0.5


def test_thrust_moment_is_what_loses_the_unprotected_start():
    """The mechanism (R4c) removes, checked on the truth's equations of motion alone (scipy, no
    controller): the surface deflection ``robust-ins`` without (R4c) flew in seed 2 draw 145
    (realistic loop), replayed with the fuel ratio held at the engagement trim, turns alpha
    back; replayed with the fuel ratio it commanded, alpha runs away as in the run."""
    import dataclasses

    from scipy.integrate import solve_ivp

    from fahv.sim.montecarlo import MonteCarloStudy, draw_run
    from fahv.sim.run import run_prepared
    from fahv.vehicle.eom import STATE_NAMES as PLANT_STATES
    from fahv.vehicle.eom import plant_rhs

    s = load_robust("robust-ins")
    s = dataclasses.replace(s, protection=dataclasses.replace(s.protection,
                                                              fuel_protection=False))
    sc = paper_scenario(duration=1.0, output_dt=0.005, settle_time=0.5)
    truth, _, _ = draw_run(MonteCarloStudy(n_runs=146, seed=2), 145, default_parameters(), s,
                           sc, None)
    r = run_prepared(prepare(None, RobustController(s), sc, truth=truth, profile="realistic",
                             noise_key=(2, 145)))
    t, de, phi = r["t"], r["delta_e"], r["phi"]
    x0 = np.array([r[n][0] for n in PLANT_STATES])
    p = truth.to_array()

    def alpha_at(hold_phi: bool, t_eval):
        def f(tt, x):
            dx = np.empty(11)
            u_phi = phi[0] if hold_phi else np.interp(tt, t, phi)
            plant_rhs(x, u_phi, np.interp(tt, t, de), p, dx)
            return dx
        sol = solve_ivp(f, (0.0, t_eval[-1]), x0, t_eval=t_eval, max_step=0.002, rtol=1e-8,
                        atol=1e-10)
        return np.degrees(sol.y[3])

    t_eval = np.array([0.3, 0.5, 0.7, 0.85])
    held, flown = alpha_at(True, t_eval), alpha_at(False, t_eval)
    start = math.degrees(x0[3])
    assert held.min() < start - 0.5, held          # turned back
    assert flown[-1] > start + 4.0, flown          # ran away, as the run did


# ---------------------------------------------------------------------------------------------
# the exact-altitude design (R3c)


def test_exact_altitude_design_only_for_an_exact_altitude_sensor():
    """The block takes the exact-altitude observer for a sensor specified without noise and
    quantisation, and is itself for any other (the realistic rows keep every bit)."""
    from fahv.sim.profiles import profile_preset

    block = block_preset("robust")
    ex = block.settings.exact_altitude
    ideal, realistic = profile_preset("ideal"), profile_preset("realistic")
    exact = block.for_profile(ideal)
    ob = exact.settings.observer
    assert exact is not block and exact.exact_altitude_design
    assert (ob.altitude_noise, ob.initial_altitude, ob.initial_lift_slope) == (
        ex.altitude_noise, ex.initial_altitude, ex.initial_lift_slope)
    assert _equal_but(ob, block.settings.observer,
                      ("altitude_noise", "initial_altitude", "initial_lift_slope"))
    assert exact.for_profile(ideal) is exact
    assert "exact-altitude design (R3c)" in exact.describe()["altitude_filter"]
    assert block.describe()["altitude_filter"] == "observer table"
    # the first innovation gain of the noisy design is kept
    assert exact.eigenvalues()[-1] == pytest.approx(block.eigenvalues()[-1], rel=1e-12)
    assert block.for_profile(realistic) is block
    for change in ({"h": {"sigma": 0.1}}, {"h": {"quantum": 0.5}}):
        assert block.for_profile(ideal.with_overrides({"sensors": change})) is block, change
    exact_h = realistic.with_overrides({"sensors": {"h": {"sigma": 0.0}}})
    assert block.for_profile(exact_h).exact_altitude_design
    off = RobustController(block.settings.replace(exact_altitude__enabled=False))
    assert off.for_profile(ideal) is off
    ins = block_preset("robust-ins")
    assert ins.for_profile(ideal) is ins


def _equal_but(a, b, names) -> bool:
    import dataclasses

    return dataclasses.replace(a, **{n: getattr(b, n) for n in names}) == b


def test_exact_altitude_design_in_the_loop():
    """Through ``simulate``: the ideal loop runs the exact-altitude observer (its run record says
    so) and differs from the observer table's; the realistic loop is bit-identical with the
    design on and off."""
    sc = paper_scenario(duration=3.0, settle_time=1.5, uncertainty="minus30")
    on = load_robust("robust")
    off = on.replace(exact_altitude__enabled=False)
    runs = {(p, k): simulate(controller=RobustController(s), scenario=sc, profile=p)
            for p in ("ideal", "realistic") for k, s in (("on", on), ("off", off))}
    assert np.array_equal(runs["realistic", "on"]["h"], runs["realistic", "off"]["h"])
    assert not np.array_equal(runs["ideal", "on"]["h"], runs["ideal", "off"]["h"])
    from fahv.sim.results import run_config

    cfg = run_config(prepare(None, RobustController(on), sc, profile="ideal"))
    assert cfg["controller"]["altitude_filter"] == "exact-altitude design (R3c)"
    assert cfg["controller"]["observer"]["altitude_noise"] == on.exact_altitude.altitude_noise
    # the exact design learns the minus30 lift deficit of the start faster
    e = {k: runs["ideal", k].metrics["max_abs_e_h"] for k in ("on", "off")}
    assert e["on"] < e["off"], e


@pytest.mark.parametrize("change, key", [
    ({"exact_altitude__altitude_noise": -0.1}, "exact_altitude.altitude_noise"),
    ({"exact_altitude__initial_lift_slope": 0.0}, "exact_altitude.initial_lift_slope"),
    ({"exact_altitude__initial_altitude": 0.5}, "exact_altitude.initial_altitude"),
])
def test_invalid_exact_altitude_design_names_the_key(change, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        RobustSettings().replace(**change)
