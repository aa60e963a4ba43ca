"""The observer converges on the plant when F is exact, and the adaptive laws learn a constant F."""

import math

import numpy as np
import pytest

from fahv.control.adaptive import adaptive_law
from fahv.control.model import control_gains
from fahv.control.observer import observer_derivatives
from fahv.fuzzy.kernels import METHOD_EXACT, it2_output
from fahv.fuzzy.system import grid_system
from fahv.vehicle.eom import plant_rhs
from fahv.vehicle.parameters import default_parameters
from fahv.vehicle.trim import trim_level


def test_observer_converges_with_exact_F():
    """With F_gamma, F_alpha exact (zero approximation error), (29)-(30) hold: alpha_tilde decays
    as exp(-int g_gamma dt) and gamma_tilde follows it through k_o."""
    par = default_parameters()
    p = par.to_array()
    tr = trim_level(7846.4, 85000.0, par)
    x = tr.x.copy()
    k_o = 10.0
    obs = np.array([x[2] + 2e-3, x[3] - 0.01])  # wrong initial estimates
    dt = 0.005
    dx = np.empty(11)

    def inputs(x):
        # a stabilising pitch loop on the truth (the observer is what is tested, not this loop)
        de = tr.delta_e + 5.0 * (x[3] - tr.alpha) + 2.0 * x[4]
        return tr.phi, de

    def f(x, o):
        phi, de = inputs(x)
        plant_rhs(x, phi, de, p, dx)
        _, g_gamma, _ = control_gains(x[0], x[1], o[1], p)
        # exact unknown dynamics: gammadot = F_gamma + g_gamma alpha, alphadot = F_alpha - g_gamma alpha + q
        F_gamma = dx[2] - g_gamma * x[3]
        F_alpha = dx[3] + g_gamma * x[3] - x[4]
        hdot = dx[1]
        # measurement: the observer sees hdot/V = sin(gamma); use gamma itself for an exact (29)
        gd, ad = observer_derivatives(o[0], o[1], x[0], x[0] * x[2], x[4], F_gamma, F_alpha,
                                      g_gamma, k_o)
        del hdot
        return dx.copy(), np.array([gd, ad]), g_gamma

    T = 20.0
    n = int(T / dt)
    int_g = 0.0
    err0 = x[3] - obs[1]
    for _ in range(n):
        k1x, k1o, g1 = f(x, obs)
        k2x, k2o, g2 = f(x + 0.5 * dt * k1x, obs + 0.5 * dt * k1o)
        k3x, k3o, g3 = f(x + 0.5 * dt * k2x, obs + 0.5 * dt * k2o)
        k4x, k4o, g4 = f(x + dt * k3x, obs + dt * k3o)
        x = x + dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        obs = obs + dt / 6 * (k1o + 2 * k2o + 2 * k3o + k4o)
        int_g += dt / 6 * (g1 + 2 * g2 + 2 * g3 + g4)
    err = x[3] - obs[1]
    assert abs(err) < 0.1 * abs(err0)                          # converging
    assert err / err0 == pytest.approx(math.exp(-int_g), rel=1e-3)  # at the rate g_gamma (30)
    assert abs(x[2] - obs[0]) < 0.1 * abs(err)                   # gamma_tilde slaved through k_o


def test_adaptive_law_learns_a_constant_F_from_a_wrong_theta0():
    """x' = F + u, u = -k e - theta^T phi(x) + xdot_d, theta' = beta e phi - sigma theta (eq. 37 form):
    the fuzzy estimate theta^T phi converges to the constant F."""
    F = 2.0
    sys_ = grid_system([(-1.5, 1.5)], n_sets=3, width=0.6, sigma_ratio=0.7)
    kinds, mf, rules = sys_.packed()
    M = rules.shape[0]
    theta = np.random.default_rng(1).uniform(-1, 1, M) - 1.0   # wrong theta(0)
    k, beta, sigma = 2.0, 50.0, 0.001
    x = 0.5
    dt = 0.002
    phi = np.empty(M)
    dth = np.empty(M)
    xin = np.empty(1)

    def approx_error(x, theta):
        xin[0] = x
        return F - it2_output(xin, kinds, mf, rules, theta, METHOD_EXACT, phi)

    err0 = abs(approx_error(x, theta))
    T = 100.0
    late = []
    for i in range(int(T / dt)):
        t = i * dt
        xd, xdd = math.sin(0.5 * t), 0.5 * math.cos(0.5 * t)
        xin[0] = x
        F_hat = it2_output(xin, kinds, mf, rules, theta, METHOD_EXACT, phi)
        if t > T - 20.0:
            late.append(abs(F - F_hat))
        e = x - xd
        u = -k * e - F_hat + xdd
        adaptive_law(theta, phi, e, beta, sigma, 0.0, dth)
        x = x + dt * (F + u)
        theta = theta + dt * dth
    assert err0 > 1.0
    # along the trajectory (the region the regressor is excited on): reduced 20-fold at worst
    # (phi jumps where the switch points change) and 100-fold on average
    assert max(late) < 0.05 * err0
    assert np.mean(late) < 0.01 * err0
