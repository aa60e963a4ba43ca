"""Sensor block: what the flight computer measures of V, h, q, the inertial vertical velocity and
(for state-feedback designs only) alpha and gamma.

Each channel turns its true signal into a measurement by, in this order: a first-order lag
(time constant ``tau``), a transport delay (``delay``), a constant bias, white noise of standard
deviation ``sigma`` per sample, and quantisation to a multiple of ``quantum``. All entries zero is an
ideal sensor: the measurement is the true signal, exactly.

The lag is a continuous state of the closed loop; the delay is a buffer of the lagged signal at the
integration steps; the noise is :func:`fahv.noise.counter_normal` keyed by
(seed, run, channel, sample), one sample per flight-computer sample (per integration step for a
continuous flight computer).
"""

from __future__ import annotations

import math

from numba import njit

from fahv.noise import counter_normal

__all__ = ["SENSOR_NAMES", "N_SENSORS", "S_V", "S_H", "S_Q", "S_HDOT", "S_ALPHA", "S_GAMMA", "SENSOR_PARAMETER_NAMES", "true_signals",
           "sensor_lag_derivatives", "lagged_signals", "finish_measurement"]

#: Measured signals, in channel order (units ft/s, ft, rad/s, ft/s, rad, rad). ``alpha`` and
#: ``gamma`` serve state-feedback designs only; output-feedback controllers read V, h, q (and hdot).
SENSOR_NAMES = ("V", "h", "q", "hdot", "alpha", "gamma")
S_V, S_H, S_Q, S_HDOT, S_ALPHA, S_GAMMA = 0, 1, 2, 3, 4, 5
N_SENSORS = 6

#: Per-channel parameters (rows of the sensor parameter array, one row per channel).
SENSOR_PARAMETER_NAMES = ("sigma", "bias", "tau", "delay_steps", "quantum")
SP_SIGMA, SP_BIAS, SP_TAU, SP_DELAY_STEPS, SP_QUANTUM = 0, 1, 2, 3, 4
N_SENSOR_PARAMETERS = 5


@njit(cache=True)
def true_signals(x, out):
    """True values of the measured signals from the plant state: V, h, q, hdot = V sin(gamma),
    alpha and gamma."""
    out[S_V] = x[0]
    out[S_H] = x[1]
    out[S_Q] = x[4]
    out[S_HDOT] = x[0] * math.sin(x[2])
    out[S_ALPHA] = x[3]
    out[S_GAMMA] = x[2]


@njit(cache=True)
def sensor_lag_derivatives(truth, x_lag, ps, dx_lag):
    """First-order lags tau x' = truth - x of the channels that have one (tau > 0)."""
    for c in range(N_SENSORS):
        tau = ps[c, SP_TAU]
        dx_lag[c] = (truth[c] - x_lag[c]) / tau if tau > 0.0 else 0.0


@njit(cache=True)
def lagged_signals(truth, x_lag, ps, out):
    """The signals after the lag stage: the lag state where tau > 0, else the true signal."""
    for c in range(N_SENSORS):
        out[c] = x_lag[c] if ps[c, SP_TAU] > 0.0 else truth[c]


@njit(cache=True)
def finish_measurement(value, ps, c, seed, run, sample):
    """Bias, noise (sample ``sample`` of channel ``c``) and quantisation of one channel."""
    y = value + ps[c, SP_BIAS]
    sigma = ps[c, SP_SIGMA]
    if sigma > 0.0:
        y += sigma * counter_normal(seed, run, c, sample)
    quantum = ps[c, SP_QUANTUM]
    if quantum > 0.0:
        y = quantum * math.floor(y / quantum + 0.5)
    return y
