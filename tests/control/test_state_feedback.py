"""The ``state-feedback`` preset: the default design fed the measured alpha and gamma.

- its settings are the default preset's (only the name and description differ);
- its kernel equals the paper kernel evaluated with the observer's alpha_hat, gamma_hat replaced
  by the measured alpha, gamma (bit for bit), with the observer states frozen;
- in flight it reads the alpha and gamma sensor channels (a bias there changes its run and not the
  default preset's) and flies the paper scenario.
"""

from __future__ import annotations

import numpy as np

from fahv.control.fuzzy_backstepping import (C_ALPHA_HAT, C_GAMMA_HAT, DIAG_NAMES,
                                             fuzzy_backstepping_step)
from fahv.control.presets import block_preset
from fahv.control.settings import controller_preset
from fahv.control.state_feedback import (StateFeedbackController, state_feedback_settings,
                                         state_feedback_step)
from fahv.sim import prepare, simulate
from fahv.sim.scenario import paper_scenario
from fahv.vehicle.sensors import N_SENSORS, S_ALPHA, S_GAMMA


def test_settings_are_the_default_presets():
    sf = state_feedback_settings()
    d = controller_preset("default")
    assert sf.replace(name="default", description=d.description) == d
    assert isinstance(block_preset("state-feedback"), StateFeedbackController)


def test_kernel_is_paper_kernel_with_measured_angles():
    run = prepare(controller="state-feedback", scenario=paper_scenario(uncertainty="plus30"))
    pc, data = run.ctrl
    from fahv.sim import loop as lp

    xc = run.z0[lp.Z_CTRL:].copy()
    rng = np.random.default_rng(3)
    n_work = int(run.blocks[4][lp.LP_N_WORK])
    for _ in range(5):
        x = xc + 1e-3 * rng.normal(size=xc.size) * np.maximum(np.abs(xc), 1.0)
        y = np.zeros(N_SENSORS)
        y[:3] = (7900.0 + rng.normal(), 85100.0 + rng.normal(), 0.01 * rng.normal())
        y[3] = rng.normal()
        y[S_ALPHA] = 0.022 + 1e-3 * rng.normal()
        y[S_GAMMA] = 1e-3 * rng.normal()
        r = np.array([7850.0, 0.3, 0.0, 85050.0, 2.0, 0.0])
        u1, d1 = np.zeros(2), np.zeros(xc.size)
        g1 = np.zeros(len(DIAG_NAMES))
        state_feedback_step(1.0, x, y, r, pc, data, np.zeros(n_work), u1, d1, g1)
        xs = x.copy()
        xs[C_ALPHA_HAT], xs[C_GAMMA_HAT] = y[S_ALPHA], y[S_GAMMA]
        u2, d2 = np.zeros(2), np.zeros(xc.size)
        g2 = np.zeros(len(DIAG_NAMES))
        fuzzy_backstepping_step(1.0, xs, y, r, pc, data, np.zeros(n_work), u2, d2, g2)
        np.testing.assert_array_equal(u1, u2)
        np.testing.assert_array_equal(g1, g2)
        d2[C_ALPHA_HAT] = d2[C_GAMMA_HAT] = 0.0
        np.testing.assert_array_equal(d1, d2)
        # the observer's own state does not enter
        x[C_ALPHA_HAT] += 0.01
        u3 = np.zeros(2)
        state_feedback_step(1.0, x, y, r, pc, data, np.zeros(n_work), u3, np.zeros(xc.size),
                            np.zeros(0))
        np.testing.assert_array_equal(u1, u3)


def test_reads_the_alpha_and_gamma_channels_and_flies_the_paper_scenario():
    sc = paper_scenario(duration=20.0)
    biased = sc.replace(profile_overrides={"sensors": {"alpha": {"bias_deg": 0.05}}})
    sf, sf_b = (simulate(controller="state-feedback", scenario=s) for s in (sc, biased))
    d, d_b = (simulate(controller="default", scenario=s) for s in (sc, biased))
    assert sf.completed and sf_b.completed
    assert not np.array_equal(sf["delta_e"], sf_b["delta_e"])
    np.testing.assert_array_equal(d["delta_e"], d_b["delta_e"])
    # no observer: its states stay at their initial values, no estimate errors are defined
    assert np.ptp(sf["alpha_hat_unused"]) == 0.0
    assert np.all(np.isnan(sf["alpha_error"]))
    full = simulate(controller="state-feedback", scenario=paper_scenario())
    assert full.completed
    assert full.metrics["max_abs_e_h_settled"] < 3.0
    assert full.metrics["max_abs_e_V_settled"] < 1.5
