"""The gain-scheduled LQR baseline (``lqr-scheduled``, fahv.control.lqr).

- every grid point's gain is the LQR gain of its design model (checked against scipy's Riccati
  solver, not python-control) and stabilises it (closed-loop eigenvalues in the open left half
  plane);
- the controller as flown (the compiled kernel: differentiator, attitude integral, integrators,
  scheduled trim and feedforward) holds each grid point's trim as an equilibrium, and the closed
  loop with the full flexible plant, linearised there by finite differences of the compiled
  functions, is stable;
- it flies the paper scenario (nominal) meeting the tracking requirements;
- bad settings are refused with the key named.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from fahv.config import ConfigError
from fahv.control.lqr import (LQRGrid, LQRSettings, LQRWeights, ScheduledLQRController, load_lqr,
                              lqr_scheduled_step)
from fahv.control.presets import block_preset
from fahv.sim import simulate
from fahv.sim.requirements import check_requirements
from fahv.sim.scenario import paper_scenario
from fahv.vehicle.envelope import Envelope
from fahv.vehicle.eom import plant_rhs
from fahv.vehicle.linearise import trim_and_linearise
from fahv.vehicle.parameters import default_parameters
from fahv.vehicle.sensors import N_SENSORS, true_signals

ESTIMATE_REQUIREMENTS = ("flight_path_estimate", "angle_of_attack_estimate_nominal",
                         "angle_of_attack_estimate_perturbed")


@pytest.fixture(scope="module")
def design():
    block = block_preset("lqr-scheduled")
    assert isinstance(block, ScheduledLQRController)
    return block, block.design(default_parameters())


def test_gains_are_lqr_optimal_and_stabilise_every_grid_point(design):
    block, d = design
    s = block.settings
    Q, R = np.diag(s.weights.q), np.diag(s.weights.r)
    vehicle = default_parameters()
    for i, V in enumerate(s.grid.V):
        for j, h in enumerate(s.grid.h):
            tr, A, B = trim_and_linearise(vehicle, V, h)
            # the design model built here, independently of the module
            Aa = np.zeros((7, 7))
            Aa[:5, :5] = A[:5, :5]
            Aa[5, 0] = Aa[6, 1] = 1.0
            Ba = np.zeros((7, 2))
            Ba[:5] = B[:5]
            P = scipy.linalg.solve_continuous_are(Aa, Ba, Q, R)
            K_ref = np.linalg.solve(R, Ba.T @ P)
            np.testing.assert_allclose(d.K[i, j], K_ref, rtol=1e-6, atol=1e-9 * np.abs(K_ref).max())
            eig = np.linalg.eigvals(Aa - Ba @ d.K[i, j])
            assert np.all(eig.real < 0), (V, h, eig)
            np.testing.assert_allclose(d.trim[i, j], [tr.phi, tr.delta_e, tr.alpha], rtol=1e-12)


def _closed_loop(block, d, V, h, vehicle):
    """f(z) of plant (11 states) + controller (5 states) at a grid point, and the trim state."""
    sc = paper_scenario(initial_state__V=V, initial_state__h=h)
    tr, _, _ = trim_and_linearise(vehicle, V, h)
    y0 = np.zeros(N_SENSORS)
    true_signals(tr.x, y0)
    r = np.array([V, 0.0, 0.0, h, 0.0, 0.0])
    arrays = block.build(vehicle, sc, Envelope(), y0, r, tr.u)
    p = vehicle.to_array()
    work = np.zeros(arrays.n_work)
    nodiag = np.zeros(0)

    def f(z):
        x, xc = z[:11], z[11:]
        y = np.zeros(N_SENSORS)
        true_signals(x, y)
        u = np.zeros(2)
        dxc = np.zeros(5)
        lqr_scheduled_step(0.0, xc, y, r, arrays.params, arrays.data, work, u, dxc, nodiag)
        dx = np.zeros(11)
        plant_rhs(x, u[0], u[1], p, dx)
        return np.concatenate([dx, dxc])

    return f, np.concatenate([tr.x, arrays.x0])


def test_flown_controller_stabilises_flexible_plant_at_every_grid_point(design):
    """The integrated pitch rate and the plant's pitch attitude alpha + gamma both integrate q, so
    c = theta_int - (alpha + gamma - theta_0) is conserved (a zero eigenvalue of the 16-state
    Jacobian that no controller moves). The loop is linearised on the invariant set c = 0, the one
    it flies on (theta_int(0) = 0 at the trim), with theta_int eliminated."""
    block, d = design
    vehicle = default_parameters()
    scale = np.array([1e3, 1e3, 0.1, 0.1, 0.1, 1, 10, 1, 10, 1, 10, 1e3, 1e3, 0.1, 10, 10])
    keep = [k for k in range(16) if k != 13]          # theta_int is z[13]
    for V in block.settings.grid.V:
        for h in block.settings.grid.h:
            f, z0 = _closed_loop(block, d, V, h, vehicle)
            theta0 = z0[3] + z0[2]

            def g(zr):
                z = np.empty(16)
                z[keep] = zr
                z[13] = z[3] + z[2] - theta0
                return f(z)[keep]

            zr0 = z0[keep]
            assert z0[13] == 0.0
            f0 = f(z0)
            # the trim is an equilibrium of the scheduled law (hdot = 0 in level flight)
            assert np.max(np.abs(f0 / scale)) < 1e-7, (V, h, f0)
            sr = scale[keep]
            J = np.empty((15, 15))
            for k in range(15):
                step = 1e-6 * sr[k]
                zp, zm = zr0.copy(), zr0.copy()
                zp[k] += step
                zm[k] -= step
                J[:, k] = (g(zp) - g(zm)) / (2 * step)
            eig = np.linalg.eigvals(J)
            assert np.all(eig.real < 0), (V, h, eig[eig.real >= 0])
            # the design's slowest closed-loop pole survives the estimator and the bending
            i = list(block.settings.grid.V).index(V)
            j = list(block.settings.grid.h).index(h)
            assert np.max(eig.real) < 0.5 * np.max(d.poles[i, j].real)


def test_flies_paper_scenario_nominal_meeting_tracking_requirements():
    r = simulate(controller="lqr-scheduled", scenario=paper_scenario())
    assert r.completed, r.message
    checks = [c for c in check_requirements(r.metrics, "nominal")
              if c["name"] not in ESTIMATE_REQUIREMENTS]
    assert {c["name"] for c in checks} >= {"altitude_tracking_settled", "velocity_tracking_settled",
                                           "altitude_tracking_run", "velocity_tracking_run"}
    failed = [(c["name"], c["value"], c["limit"]) for c in checks if not c["ok"]]
    assert not failed
    # it measures only V, h, q: no observer estimates for the loop to judge
    assert np.all(np.isnan(r["alpha_error"]))


def test_preset_round_trip_and_bad_settings(tmp_path):
    s = load_lqr("lqr-scheduled")
    p = tmp_path / "lqr.toml"
    p.write_text(s.to_toml())
    assert load_lqr(p) == s
    with pytest.raises(ConfigError, match=r"grid.V.*strictly increasing"):
        LQRGrid(V=(8000.0, 7000.0))
    with pytest.raises(ConfigError, match=r"weights.q' must list 7"):
        LQRWeights(q=(1.0, 1.0))
    with pytest.raises(ConfigError, match=r"weights.r\[1\]"):
        LQRWeights(r=(1.0, 0.0))
    with pytest.raises(ConfigError, match=r"neither a preset"):
        load_lqr("lqr-nope")
    with pytest.raises(ConfigError, match=r"no level trim"):
        ScheduledLQRController(LQRSettings(grid=LQRGrid(V=(500.0, 600.0)))).design(
            default_parameters())
