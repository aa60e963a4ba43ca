"""Sensor, actuator and gust blocks against their definitions: noise statistics, bias, lag,
delay, quantisation, actuator step responses against their transfer functions (python-control),
rate and position limits, the 1-cosine gust shape and the Dryden-like turbulence's variance."""

import math

import control
import numpy as np
import pytest
from numba import njit
from scipy import stats

from fahv.noise import counter_normal, normal_samples
from fahv.vehicle import actuators as act
from fahv.vehicle import disturbances as dist
from fahv.vehicle import sensors as sen


# ------------------------------------------------------------------ counter-based noise
def test_noise_is_standard_normal_and_independent():
    x = normal_samples(11, 3, 1, 0, 100_000)
    assert abs(x.mean()) < 4.5 / math.sqrt(x.size)
    assert x.std() == pytest.approx(1.0, abs=0.01)
    assert stats.kstest(x, "norm").pvalue > 1e-3
    lag1 = np.corrcoef(x[:-1], x[1:])[0, 1]
    other_run = normal_samples(11, 4, 1, 0, 100_000)
    other_channel = normal_samples(11, 3, 2, 0, 100_000)
    for r in (lag1, np.corrcoef(x, other_run)[0, 1], np.corrcoef(x, other_channel)[0, 1]):
        assert abs(r) < 4.5 / math.sqrt(x.size)


def test_noise_is_a_pure_function_of_its_key():
    a = normal_samples(5, 7, 0, 1000, 50)
    b = np.array([counter_normal(5, 7, 0, 1000 + k) for k in range(50)])
    assert np.array_equal(a, b)
    assert not np.array_equal(a, normal_samples(6, 7, 0, 1000, 50))


# ------------------------------------------------------------------ sensors
def _ps(**rows):
    ps = np.zeros((sen.N_SENSORS, sen.N_SENSOR_PARAMETERS))
    for name, values in rows.items():
        ps[sen.SENSOR_NAMES.index(name)] = values
    return ps


def test_sensor_bias_noise_and_quantisation():
    ps = _ps(h=(1.0, 2.0, 0.0, 0.0, 0.0))
    y = np.array([sen.finish_measurement(85000.0, ps, sen.S_H, 1, 0, k) for k in range(20000)])
    assert np.mean(y - 85000.0) == pytest.approx(2.0, abs=4.5 / math.sqrt(y.size))
    assert np.std(y) == pytest.approx(1.0, rel=0.03)
    ps = _ps(V=(0.0, 0.0, 0.0, 0.0, 0.25))
    assert sen.finish_measurement(8000.1, ps, sen.S_V, 1, 0, 0) == 8000.0
    assert sen.finish_measurement(8000.2, ps, sen.S_V, 1, 0, 0) == 8000.25


def test_angle_channels_measure_alpha_and_gamma_in_degrees_at_the_edge():
    from fahv.sim.profiles import AngleSensor, Sensors

    x = np.zeros(11)
    x[0], x[2], x[3] = 7846.4, 0.01, 0.0315
    truth = np.zeros(sen.N_SENSORS)
    sen.true_signals(x, truth)
    assert (truth[sen.S_ALPHA], truth[sen.S_GAMMA]) == (x[3], x[2])
    ps = Sensors().parameter_array(0.005)
    assert sen.finish_measurement(truth[sen.S_ALPHA], ps, sen.S_ALPHA, 1, 0, 0) == x[3]
    ps = Sensors(alpha=AngleSensor(bias_deg=0.5),
                 gamma=AngleSensor(sigma_deg=0.1)).parameter_array(0.005)
    a = sen.finish_measurement(truth[sen.S_ALPHA], ps, sen.S_ALPHA, 1, 0, 0)
    assert a == pytest.approx(x[3] + math.radians(0.5), abs=1e-15)
    g = np.array([sen.finish_measurement(x[2], ps, sen.S_GAMMA, 1, 0, k) for k in range(20000)])
    assert np.std(g) == pytest.approx(math.radians(0.1), rel=0.03)


def test_ideal_sensor_is_exact():
    ps = _ps()
    for v in (7846.4, -1e-9, 1.234567890123):
        assert sen.finish_measurement(v, ps, sen.S_Q, 1, 0, 3) == v


def test_sensor_lag_follows_first_order_response():
    tau, dt = 0.05, 1e-4
    ps = _ps(q=(0.0, 0.0, tau, 0.0, 0.0))
    truth = np.zeros(sen.N_SENSORS)
    truth[sen.S_Q] = 1.0
    x = np.zeros(sen.N_SENSORS)
    dx = np.zeros(sen.N_SENSORS)
    for _ in range(int(round(0.1 / dt))):   # explicit Euler at dt << tau
        sen.sensor_lag_derivatives(truth, x, ps, dx)
        x += dt * dx
    assert x[sen.S_Q] == pytest.approx(1.0 - math.exp(-0.1 / tau), rel=2e-3)


# ------------------------------------------------------------------ actuators
def _pa(de_dynamic=1.0, omega=50.0, zeta=0.7, rate=math.radians(60.0), phi_dynamic=1.0,
        tau=0.1, de_lim=math.radians(20.0)):
    return np.array([de_dynamic, omega, zeta, rate, -de_lim, de_lim, phi_dynamic, tau, 0.05,
                     1.2])


@njit(cache=True)
def _simulate_actuator(pa, phi_cmd, de_cmd, x0, dt, n):
    """RK4 of the actuator block alone: rows (delta_e, delta_e_rate, phi) per step."""
    x = x0.copy()
    out = np.empty((n + 1, 3))
    k1 = np.empty(3)
    k2 = np.empty(3)
    k3 = np.empty(3)
    k4 = np.empty(3)
    out[0] = x
    for i in range(n):
        act.actuator_derivatives(x, phi_cmd, de_cmd, pa, k1)
        act.actuator_derivatives(x + 0.5 * dt * k1, phi_cmd, de_cmd, pa, k2)
        act.actuator_derivatives(x + 0.5 * dt * k2, phi_cmd, de_cmd, pa, k3)
        act.actuator_derivatives(x + dt * k3, phi_cmd, de_cmd, pa, k4)
        x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        out[i + 1] = x
    return out


def test_elevator_step_matches_second_order_transfer_function():
    """A small step (no rate limit reached) is omega^2/(s^2 + 2 zeta omega s + omega^2)."""
    pa = _pa(rate=10.0)
    dt, n = 1e-3, 300
    step = math.radians(0.5)
    out = _simulate_actuator(pa, 0.3, step, np.array([0.0, 0.0, 0.3]), dt, n)
    t = np.arange(n + 1) * dt
    sys = control.tf([50.0 ** 2], [1.0, 2 * 0.7 * 50.0, 50.0 ** 2])
    ref = control.step_response(sys, t).outputs * step
    assert np.max(np.abs(out[:, act.A_DE] - ref)) < 1e-6 * step


def test_fuel_step_matches_first_order_transfer_function():
    pa = _pa()
    dt, n = 1e-3, 500
    out = _simulate_actuator(pa, 0.5, 0.0, np.array([0.0, 0.0, 0.3]), dt, n)
    t = np.arange(n + 1) * dt
    ref = 0.3 + 0.2 * control.step_response(control.tf([1.0], [0.1, 1.0]), t).outputs
    assert np.max(np.abs(out[:, act.A_PHI] - ref)) < 1e-8


def test_elevator_rate_and_position_limits():
    pa = _pa()
    out = _simulate_actuator(pa, 0.3, math.radians(30.0), np.array([0.0, 0.0, 0.3]), 1e-3, 1500)
    rates = np.diff(out[:, act.A_DE]) / 1e-3
    assert np.max(rates) <= math.radians(60.0) * (1 + 1e-9)
    # long enough at the rate limit: 20 deg takes 1/3 s at 60 deg/s
    assert np.max(rates) == pytest.approx(math.radians(60.0), rel=1e-6)
    assert out[-1, act.A_DE] <= math.radians(20.0) + 1e-3
    phi, de = act.actuator_positions(out[-1], 0.3, math.radians(30.0), pa)
    assert de <= math.radians(20.0)


def test_ideal_actuators_apply_the_limited_command_at_once():
    pa = _pa(de_dynamic=0.0, phi_dynamic=0.0)
    phi, de = act.actuator_positions(np.zeros(3), 1.5, -1.0, pa)
    assert phi == 1.2 and de == -math.radians(20.0)
    dx = np.ones(3)
    act.actuator_derivatives(np.zeros(3), 1.5, -1.0, pa, dx)
    assert np.all(dx == 0.0)


# ------------------------------------------------------------------ gusts
def test_one_minus_cosine_gust_shape():
    pg = np.array([1.0, 30.0, 60.0, 2.0, 0.0, 1750.0])
    xg = np.zeros(1)
    assert dist.gust_velocity(59.99, xg, pg) == 0.0
    assert dist.gust_velocity(61.0, xg, pg) == pytest.approx(30.0)
    assert dist.gust_velocity(60.5, xg, pg) == pytest.approx(15.0)
    assert dist.gust_velocity(62.01, xg, pg) == 0.0


@njit(cache=True)
def _dryden(pg, V, dt, n, seed):
    xg = np.zeros(1)
    dx = np.zeros(1)
    out = np.empty(n)
    for k in range(n):
        xi = counter_normal(seed, 0, 4, k) / math.sqrt(dt)
        dist.gust_derivatives(V, xg, pg, xi, dx)   # Euler, a V/L << 1
        xg[0] += dt * dx[0]
        out[k] = xg[0]
    return out


def test_dryden_like_turbulence_has_its_standard_deviation():
    V, L, sigma, dt = 8000.0, 1750.0, 3.0, 0.005
    pg = np.array([2.0, 0.0, 0.0, 1.0, sigma, L])
    w = _dryden(pg, V, dt, 400_000, 1)[2000:]
    assert np.std(w) == pytest.approx(sigma, rel=0.05)
    # correlation time L/V
    lag = int(round(L / V / dt))
    r = np.corrcoef(w[:-lag], w[lag:])[0, 1]
    assert r == pytest.approx(math.exp(-1.0), abs=0.05)
